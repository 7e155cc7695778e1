// Catalogue benchmark: ingest N simulated subjects (8 captures each with 48 landmarks, a
// level-4 corresponded mesh of 9,648 vertices and a 9,648 x 3 displacement matrix; raw scan files
// for the first 10 subjects only), reporting time and catalogue size; then the load of one
// subject's matrices (target <= 5 ms); then a naive baseline that commits every record on its own
// (no write_batch), reported as a ratio to the batched ingest per subject (both without raw files).
//   storage_bench [--subjects=N] [--dir=PATH] [benchmark flags]      (default N = 1000)
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "facestation/storage/catalogue.h"

namespace {

namespace st = facestation::storage;
namespace fs = std::filesystem;

constexpr int kCapturesPerSubject = 8;
constexpr int kSubjectsWithRawFiles = 10;
constexpr std::size_t kRawScanBytes = 2 << 20;  // a raw scan PLY of ~60k points
constexpr int kGridRows = 72, kGridCols = 134;  // 72 x 134 = 9,648 vertices, as the correspondence mesh

int g_subjects = 1000;
fs::path g_root;
double g_batched_seconds_per_subject = 0;  // over the subjects without raw files, like the baseline
std::vector<st::SubjectId> g_ingested;

// The shared triangles of the correspondence mesh (a grid stands in for the subdivided base face).
const facestation::Triangles& topology() {
    static const facestation::Triangles F = [] {
        facestation::Triangles T(2 * (kGridRows - 1) * (kGridCols - 1), 3);
        int f = 0;
        for (int i = 0; i + 1 < kGridRows; ++i)
            for (int j = 0; j + 1 < kGridCols; ++j) {
                const int a = i * kGridCols + j, b = a + 1, c = a + kGridCols, d = c + 1;
                T.row(f++) << a, b, d;
                T.row(f++) << a, d, c;
            }
        return T;
    }();
    return F;
}

struct SubjectData {
    std::vector<facestation::Mesh> meshes;
    std::vector<st::Displacements> matrices;
    std::vector<facestation::Positions> landmarks;
    std::vector<std::string> raw;
};

SubjectData make_subject(std::uint64_t seed, bool raw_files) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-100, 100);
    SubjectData d;
    for (int k = 0; k < kCapturesPerSubject; ++k) {
        facestation::Mesh m;
        m.V.resize(kGridRows * kGridCols, 3);
        for (Eigen::Index i = 0; i < m.V.size(); ++i) m.V.data()[i] = u(rng);
        m.F = topology();
        d.meshes.push_back(std::move(m));
        st::Displacements D(kGridRows * kGridCols, 3);
        for (Eigen::Index i = 0; i < D.size(); ++i) D.data()[i] = static_cast<float>(u(rng) * 0.05);
        d.matrices.push_back(std::move(D));
        facestation::Positions L(48, 3);
        for (Eigen::Index i = 0; i < L.size(); ++i) L.data()[i] = u(rng);
        d.landmarks.push_back(std::move(L));
        if (raw_files) {
            std::string bytes(kRawScanBytes, '\0');
            for (std::size_t i = 0; i < bytes.size(); i += 8) {
                const std::uint64_t r = rng();
                std::memcpy(bytes.data() + i, &r, 8);
            }
            d.raw.push_back(std::move(bytes));
        }
    }
    return d;
}

const std::vector<std::string>& landmark_names() {
    static const std::vector<std::string> names = [] {
        std::vector<std::string> n;
        for (int i = 0; i < 48; ++i) n.push_back("landmark_" + std::to_string(i));
        return n;
    }();
    return names;
}

// Writes one subject: with batch, in one transaction; without, every record commits on its own.
st::SubjectId ingest_subject(st::Catalogue& cat, int index, const SubjectData& d, bool batch) {
    st::SubjectId id;
    auto body = [&] {
        id =
            cat.registry().add_subject({"S-BENCH" + std::to_string(index), std::string("Bench Subject ") + std::to_string(index)});
        cat.registry().record_consent(id, {"capture", "research"}, "op-bench");
        const st::SessionId session = cat.records().open_session({id, "station-1", "op-bench", st::SessionMode::kOperator, {}});
        for (int k = 0; k < kCapturesPerSubject; ++k) {
            st::NewCapture c;
            c.session = session;
            c.pose = "pose" + std::to_string(k);
            c.device_serials = {{"scanner", "SCN-0001"}, {"camera", "CAM-0001"}};
            c.settings_json = R"({"exposure_ms":12})";
            c.quality = {{"coverage", 0.97}};
            c.verdict = st::CaptureVerdict::kAccepted;
            if (!d.raw.empty()) c.files.push_back({"scan", "ply", d.raw[static_cast<std::size_t>(k)]});
            const st::CaptureId cid = cat.records().add_capture(c);
            cat.records().add_landmarks({{},
                               cid,
                               st::LandmarkSource::kSimulated,
                               "sim",
                               0,
                               landmark_names(),
                               d.landmarks[static_cast<std::size_t>(k)]});
            cat.records().put_mesh(cid, 4, d.meshes[static_cast<std::size_t>(k)]);
            cat.records().put_displacements({id, c.pose, cid, st::Provenance::kOwn, "", d.matrices[static_cast<std::size_t>(k)]});
        }
    };
    if (batch)
        cat.write_batch(body);
    else
        body();
    return id;
}

std::int64_t folder_bytes(const fs::path& p) {
    std::int64_t n = 0;
    for (const auto& e : fs::recursive_directory_iterator(p))
        if (e.is_regular_file()) n += static_cast<std::int64_t>(e.file_size());
    return n;
}

void ingest(benchmark::State& state) {
    const fs::path dir = g_root / "batched";
    for (auto _ : state) {
        state.PauseTiming();
        fs::remove_all(dir);
        st::CatalogueOptions options;
        options.create = true;
        st::Catalogue cat(dir, options);
        // Synthetic data is made outside the timed region: only the catalogue's work counts.
        double seconds = 0, seconds_without_raw = 0;
        g_ingested.clear();
        state.ResumeTiming();
        for (int i = 0; i < g_subjects; ++i) {
            state.PauseTiming();
            const SubjectData d = make_subject(static_cast<std::uint64_t>(i), i < kSubjectsWithRawFiles);
            state.ResumeTiming();
            const auto t0 = std::chrono::steady_clock::now();
            g_ingested.push_back(ingest_subject(cat, i, d, true));
            const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            seconds += dt;
            if (i >= kSubjectsWithRawFiles) seconds_without_raw += dt;
        }
        state.PauseTiming();
        const auto info = cat.info();
        g_batched_seconds_per_subject = g_subjects > kSubjectsWithRawFiles
                                            ? seconds_without_raw / (g_subjects - kSubjectsWithRawFiles)
                                            : seconds / g_subjects;
        state.counters["subjects"] = g_subjects;
        state.counters["ingest_s"] = seconds;
        state.counters["ms_per_subject"] = 1e3 * seconds / g_subjects;
        state.counters["ms_per_subject_without_raw"] = 1e3 * g_batched_seconds_per_subject;
        state.counters["database_MB"] = static_cast<double>(info.database_bytes) / 1e6;
        state.counters["file_store_MB"] = static_cast<double>(info.file_store_bytes) / 1e6;
        state.counters["data_dir_MB"] = static_cast<double>(folder_bytes(dir)) / 1e6;
        state.ResumeTiming();
    }
}

void load_subject_matrices(benchmark::State& state) {
    st::Catalogue cat(g_root / "batched");
    std::mt19937 rng(7);
    std::uniform_int_distribution<std::size_t> pick(0, g_ingested.size() - 1);
    std::size_t rows = 0;
    for (auto _ : state) {
        const auto m = cat.records().displacements(g_ingested[pick(rng)]);
        rows += static_cast<std::size_t>(m.size() * m.front().D.rows());
        benchmark::DoNotOptimize(m.data());
    }
    state.counters["matrices_per_subject"] = kCapturesPerSubject;
    state.counters["rows_loaded"] = static_cast<double>(rows);
}

void ingest_naive(benchmark::State& state) {
    const fs::path dir = g_root / "naive";
    const int n = std::max(1, std::min(g_subjects, 20));
    for (auto _ : state) {
        fs::remove_all(dir);
        st::CatalogueOptions options;
        options.create = true;
        st::Catalogue cat(dir, options);
        double seconds = 0;
        for (int i = 0; i < n; ++i) {
            state.PauseTiming();
            const SubjectData d = make_subject(static_cast<std::uint64_t>(i), false);
            state.ResumeTiming();
            const auto t0 = std::chrono::steady_clock::now();
            ingest_subject(cat, i, d, false);
            seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        }
        state.counters["subjects"] = n;
        state.counters["ms_per_subject"] = 1e3 * seconds / n;
        if (g_batched_seconds_per_subject > 0)
            state.counters["ratio_vs_batched"] = (seconds / n) / g_batched_seconds_per_subject;
    }
}

}  // namespace

int main(int argc, char** argv) {
    std::vector<char*> args;
    g_root = fs::temp_directory_path() / ("facestation-storage-bench-" + std::to_string(::getpid()));
    for (int i = 0; i < argc; ++i) {
        if (std::strncmp(argv[i], "--subjects=", 11) == 0)
            g_subjects = std::max(1, std::atoi(argv[i] + 11));
        else if (std::strncmp(argv[i], "--dir=", 6) == 0)
            g_root = argv[i] + 6;
        else
            args.push_back(argv[i]);
    }
    int n = static_cast<int>(args.size());
    benchmark::RegisterBenchmark("catalogue/ingest", ingest)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();
    benchmark::RegisterBenchmark("catalogue/load_subject_matrices", load_subject_matrices)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark("catalogue/ingest_naive_per_record_commits", ingest_naive)
        ->Iterations(1)
        ->Unit(benchmark::kSecond)
        ->UseRealTime();
    benchmark::Initialize(&n, args.data());
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    std::error_code ec;
    fs::remove_all(g_root, ec);
    return 0;
}
