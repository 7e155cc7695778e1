// Shared helpers of the storage tests: a temporary data directory per test, deterministic synthetic
// captures (random matrices and landmarks from a seed), and a byte scanner for the erasure tests.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "facestation/core/error.h"
#include "facestation/storage/catalogue.h"

namespace facestation::storage::testing {

// Prints the Error's code with its message (STYLE.md section 7).
#define EXPECT_ERROR_CODE(statement, expected_code)                                                            \
    do {                                                                                                       \
        try {                                                                                                  \
            statement;                                                                                         \
            ADD_FAILURE() << #statement " did not throw";                                                      \
        } catch (const ::facestation::Error& e) {                                                              \
            EXPECT_EQ(::facestation::error_code_name(e.code()), ::facestation::error_code_name(expected_code)) \
                << e.what();                                                                                   \
        }                                                                                                      \
    } while (0)

// A fresh folder under the system temp dir, removed at the end of the test.
class TempDir {
public:
    TempDir() {
        std::random_device rd;
        path_ = std::filesystem::temp_directory_path() /
                ("facestation-storage-test-" + std::to_string(::getpid()) + "-" + std::to_string(rd()));
        std::filesystem::create_directories(path_);
    }
    ~TempDir() {
        std::error_code ec;
        std::filesystem::remove_all(path_, ec);
    }
    const std::filesystem::path& path() const { return path_; }
    std::filesystem::path operator/(const std::string& s) const { return path_ / s; }

private:
    std::filesystem::path path_;
};

inline CatalogueOptions create_options() {
    CatalogueOptions o;
    o.create = true;
    o.actor = "test";
    return o;
}

inline Displacements random_displacements(std::uint64_t seed, Eigen::Index rows = 9648) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<float> u(-5.0f, 5.0f);
    Displacements D(rows, 3);
    for (Eigen::Index i = 0; i < D.size(); ++i) D.data()[i] = u(rng);
    return D;
}

inline Positions random_landmarks(std::uint64_t seed, Eigen::Index rows = 48) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-80.0, 80.0);
    Positions P(rows, 3);
    for (Eigen::Index i = 0; i < P.size(); ++i) P.data()[i] = u(rng);
    return P;
}

inline std::vector<std::string> landmark_names(std::size_t n = 48) {
    std::vector<std::string> out;
    for (std::size_t i = 0; i < n; ++i) out.push_back("landmark_" + std::to_string(i));
    return out;
}

inline std::string random_bytes(std::uint64_t seed, std::size_t n) {
    std::mt19937_64 rng(seed);
    std::string out(n, '\0');
    for (auto& c : out) c = static_cast<char>(rng() & 0xff);
    return out;
}

// A small closed mesh (a grid folded into a tube is enough for storage: topology and positions).
inline Mesh grid_mesh(std::uint64_t seed, int n = 20) {
    Mesh m;
    m.V.resize(n * n, 3);
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-0.01, 0.01);
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) m.V.row(i * n + j) << i + u(rng), j + u(rng), 0.1 * i * j + u(rng);
    m.F.resize(2 * (n - 1) * (n - 1), 3);
    int f = 0;
    for (int i = 0; i + 1 < n; ++i)
        for (int j = 0; j + 1 < n; ++j) {
            const int a = i * n + j, b = a + 1, c = a + n, d = c + 1;
            m.F.row(f++) << a, b, d;
            m.F.row(f++) << a, d, c;
        }
    return m;
}

inline NewCapture synthetic_capture(SessionId session, const std::string& pose, int attempt, std::uint64_t seed,
                                    std::size_t raw_bytes = 4096) {
    NewCapture c;
    c.session = session;
    c.pose = pose;
    c.attempt = attempt;
    c.device_serials = {{"scanner", "SCN-" + std::to_string(seed)}, {"camera", "CAM-1"}};
    c.settings_json = R"({"exposure_ms":12,"gain":1.5})";
    c.quality = {{"coverage", 0.97}, {"noise_mm", 0.05}};
    c.verdict = CaptureVerdict::kAccepted;
    if (raw_bytes) c.files.push_back({"scan", "ply", random_bytes(seed, raw_bytes)});
    return c;
}

inline std::string slurp(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

// Every regular file below `root` whose bytes contain `needle`.
inline std::vector<std::string> files_containing(const std::filesystem::path& root, const std::string& needle) {
    std::vector<std::string> hits;
    for (const auto& e : std::filesystem::recursive_directory_iterator(root)) {
        if (!e.is_regular_file()) continue;
        if (slurp(e.path()).find(needle) != std::string::npos) hits.push_back(e.path().string());
    }
    return hits;
}

}  // namespace facestation::storage::testing
