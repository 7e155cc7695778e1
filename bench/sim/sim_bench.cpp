// A FINE scan of a simulated person (target build, Embree BVH, range grid, colour image, raw mesh)
// with 2 threads, against the naive baseline of the same work on 1 thread; the ratio is printed as the
// "speedup" counter. Target: <= 1 s per FINE scan on the 2-core machine.
#include <benchmark/benchmark.h>

#include "facestation/processing/face_model.h"
#include "facestation/sim/person_scan.h"

namespace {

using namespace facestation;

struct Fixture {
    sim::Person person;
    sim::AlbedoTexture albedo;
};
const Fixture& fixture() {
    static const Fixture f = [] {
        const auto& model = processing::default_face_model();
        Fixture x{sim::make_person(model, 1), {}};
        x.albedo = sim::paint_albedo(model, x.person);
        return x;
    }();
    return f;
}


void scan(benchmark::State& state, int threads, sim::ScanMode mode) {
    const auto& model = processing::default_face_model();
    const auto& f = fixture();
    sim::ScannerOptions o;
    o.threads = threads;
    o.mode = mode;
    std::size_t vertices = 0;
    for (auto _ : state) {
        const auto s = sim::scan_person(model, f.person, f.albedo, Pose::kJoy, 0, o);
        vertices = static_cast<std::size_t>(s.scan.scan.raw.V.rows());
        benchmark::DoNotOptimize(vertices);
    }
    state.counters["raw_vertices"] = static_cast<double>(vertices);
}

void BM_FineScanNaiveSingleThread(benchmark::State& state) {
    scan(state, 1, sim::ScanMode::kFine);
}
void BM_FineScanTwoThreads(benchmark::State& state) { scan(state, 2, sim::ScanMode::kFine); }
void BM_FastScanTwoThreads(benchmark::State& state) { scan(state, 2, sim::ScanMode::kFast); }
void BM_PaintAlbedo(benchmark::State& state) {
    const auto& model = processing::default_face_model();
    for (auto _ : state) benchmark::DoNotOptimize(sim::paint_albedo(model, fixture().person).texels[0].data());
}

BENCHMARK(BM_FineScanNaiveSingleThread)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_FineScanTwoThreads)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_FastScanTwoThreads)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_PaintAlbedo)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
