// Object store benchmark: the upload of one subject's worth of data to the S3 gateway (8 FINE scans
// with their colour images and results, at the sizes of a `facestation enrol --sim` enrolment:
// range image 3,993,616 B, colour image ~350 KB two per capture, results ~430 KB per capture from the
// catalogue's 3.4 MB of meshes and matrices), target <= 2 s; the same upload again when every object
// is already there (what a resumed upload costs: one listing request each, since "present" is decided
// by the bucket index), beside the HEAD per object it replaced; and the naive baseline, the same
// bytes into the station's local file store (fsync per file). Needs a running cluster:
//   bash tests/fleet/cluster up build
//   FACESTATION_FLEET_ENV=build/fleet-cluster.env build/bench/fleet/object_store_bench
//   bash tests/fleet/cluster down build
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "facestation/core/error.h"
#include "facestation/fleet/fleet_sync.h"
#include "facestation/fleet/object_store.h"
#include "facestation/storage/file_store.h"

namespace {

namespace st = facestation::storage;
namespace fleet = facestation::fleet;
namespace fs = std::filesystem;

constexpr int kScans = 8;
constexpr std::size_t kRangeBytes = 3'993'616;
constexpr std::size_t kColourBytes = 350'000;
constexpr std::size_t kResultBytes = 430'000;

// The cluster's KEY=VALUE settings; none when the file cannot be read (the benchmark then says why).
std::map<std::string, std::string> read_env_file(const std::string& path) {
    try {
        return fleet::read_key_value_file(path);
    } catch (const facestation::Error&) {
        return {};
    }
}

// The object store of the running cluster, or nullopt (the benchmark then reports why).
std::optional<fleet::ObjectStore> cluster_store() {
    const char* env = std::getenv("FACESTATION_FLEET_ENV");
    if (!env) return std::nullopt;
    const auto cluster = read_env_file(env);
    const auto s3_env = cluster.count("FACESTATION_S3_ENV") ? cluster.at("FACESTATION_S3_ENV") : "";
    const auto s3 = read_env_file(s3_env);
    if (!s3.count("FACESTATION_S3_URL")) return std::nullopt;
    fleet::ObjectStoreConfig config;
    config.endpoint = s3.at("FACESTATION_S3_URL");
    config.bucket = "bench";
    config.credentials = fleet::s3_credentials_from(s3_env);
    fleet::ObjectStore store(config);
    store.ensure_bucket();
    return store;
}

// One subject's blobs; `round` changes each blob's first bytes so that every round is new content.
std::vector<std::string> subject_blobs(std::uint64_t round) {
    static const std::vector<std::string> base = [] {
        std::mt19937_64 rng(42);
        auto bytes = [&](std::size_t n) {
            std::string s(n, '\0');
            for (std::size_t i = 0; i < n; i += 8) {
                const auto v = rng();
                std::memcpy(&s[i], &v, std::min<std::size_t>(8, n - i));
            }
            return s;
        };
        std::vector<std::string> blobs;
        for (int k = 0; k < kScans; ++k) {
            blobs.push_back(bytes(kRangeBytes));
            blobs.push_back(bytes(kColourBytes));
            blobs.push_back(bytes(kColourBytes));
            blobs.push_back(bytes(kResultBytes));
        }
        return blobs;
    }();
    auto blobs = base;
    for (std::size_t i = 0; i < blobs.size(); ++i) {
        const std::uint64_t tag[2] = {round, i};
        std::memcpy(blobs[i].data(), tag, sizeof tag);
    }
    return blobs;
}

std::size_t total_bytes(const std::vector<std::string>& blobs) {
    std::size_t n = 0;
    for (const auto& b : blobs) n += b.size();
    return n;
}

std::uint64_t g_round = static_cast<std::uint64_t>(std::random_device{}()) << 20;

void BM_UploadSubject_ObjectStore(benchmark::State& state) {
    auto store = cluster_store();
    if (!store) {
        state.SkipWithError("no cluster: set FACESTATION_FLEET_ENV (tests/fleet/cluster up BUILD)");
        return;
    }
    std::size_t bytes = 0;
    for (auto _ : state) {
        state.PauseTiming();
        const auto blobs = subject_blobs(++g_round);
        state.ResumeTiming();
        std::vector<std::string> keys;
        for (const auto& blob : blobs) keys.push_back(store->put(blob));
        state.PauseTiming();
        bytes += total_bytes(blobs);
        for (const auto& key : keys) store->remove(key);  // keep the memstore OSD small
        state.ResumeTiming();
    }
    state.SetBytesProcessed(static_cast<std::int64_t>(bytes));
    state.counters["objects"] = static_cast<double>(kScans * 4);
}
BENCHMARK(BM_UploadSubject_ObjectStore)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(5);

// A resumed upload of a subject whose objects all arrived: one listing request per object, no body
// sent (put()'s check). Baseline (by_head): what the check cost before it read the bucket index, one
// HEAD per object, which misses an object the index lacks. The same 32 objects.
void resend_subject(benchmark::State& state, bool by_head) {
    auto store = cluster_store();
    if (!store) {
        state.SkipWithError("no cluster: set FACESTATION_FLEET_ENV (tests/fleet/cluster up BUILD)");
        return;
    }
    const auto blobs = subject_blobs(++g_round);
    std::vector<std::string> keys;
    for (const auto& blob : blobs) keys.push_back(store->put(blob));
    for (auto _ : state)
        for (std::size_t i = 0; i < blobs.size(); ++i) {
            if (by_head) benchmark::DoNotOptimize(store->contains(keys[i]));
            else benchmark::DoNotOptimize(store->put(blobs[i]));
        }
    for (const auto& key : keys) store->remove(key);
}
void BM_ResendSubject_ObjectStore(benchmark::State& state) { resend_subject(state, false); }
void BM_ResendSubject_HeadOnly(benchmark::State& state) { resend_subject(state, true); }
BENCHMARK(BM_ResendSubject_ObjectStore)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(5);
BENCHMARK(BM_ResendSubject_HeadOnly)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(5);

// Baseline: the same bytes into the station's own file store (atomic, fsync'd files).
void BM_UploadSubject_LocalFileStore(benchmark::State& state) {
    const auto root = fs::temp_directory_path() / "facestation-object-store-bench";
    fs::remove_all(root);
    const st::FileStore files(root);
    std::size_t bytes = 0;
    for (auto _ : state) {
        state.PauseTiming();
        const auto blobs = subject_blobs(++g_round);
        state.ResumeTiming();
        for (const auto& blob : blobs) benchmark::DoNotOptimize(files.put(blob));
        state.PauseTiming();
        bytes += total_bytes(blobs);
        fs::remove_all(root);
        state.ResumeTiming();
    }
    state.SetBytesProcessed(static_cast<std::int64_t>(bytes));
    fs::remove_all(root);
}
BENCHMARK(BM_UploadSubject_LocalFileStore)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(5);

}  // namespace

BENCHMARK_MAIN();
