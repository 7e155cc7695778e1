// The simulator's one source of randomness: a seeded std::mt19937_64 with our own uniform and normal
// transforms. std::mt19937_64 is specified bit-for-bit by the standard; the standard distributions are
// not, so using them would make "same seed, same bytes" depend on the library build.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

namespace facestation::sim {

// Mixes a seed with a stream tag (SplitMix64 finaliser), so that independent streams (a person's
// albedo, scan 3's noise, row 117 of that scan) get unrelated seeds from one user seed.
inline std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t tag) {
    std::uint64_t z = seed + 0x9E3779B97F4A7C15ull * (tag + 1);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

class Random {
public:
    explicit Random(std::uint64_t seed) : rng_(seed) {}

    // Uniform in (0, 1), never exactly 0 or 1 (safe for log()).
    double uniform() { return (static_cast<double>(rng_() >> 11) + 0.5) * (1.0 / 9007199254740992.0); }
    double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
    // Uniform integer in [0, n).
    int index(int n) { return static_cast<int>(uniform() * n) % n; }
    // Standard normal by Box-Muller (one value per call; the second is dropped for simplicity).
    double normal() {
        const double u1 = uniform(), u2 = uniform();
        return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * 3.14159265358979323846 * u2);
    }
    double normal(double mean, double sigma) { return mean + sigma * normal(); }
    std::uint64_t bits() { return rng_(); }

private:
    std::mt19937_64 rng_;
};

}  // namespace facestation::sim
