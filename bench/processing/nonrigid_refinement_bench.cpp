// Non-rigid refinement of one expression scan (joy) against its corresponded neutral, beside the bare
// correspondence of the same scan (BVH + four levels) in the same run, with each sparse backend:
// conjugate gradients (the default), Eigen's SimplicialLDLT and CHOLMOD's supernodal LLT; and the
// photometric refinement (DIS optical flow, photometric_refinement.h) of the same pair.
// Run: taskset -c 0 build/bench/processing/processing_bench --benchmark_filter='Refine|BareCorrespondence|Flow|Misregistration'
#include <benchmark/benchmark.h>

#include "facestation/processing/correspondence.h"
#include "facestation/processing/face_model.h"
#include "facestation/processing/nonrigid_refinement.h"
#include "facestation/processing/photometric_refinement.h"
#include "facestation/sim/person_scan.h"

using namespace facestation;
using namespace facestation::processing;

namespace {

struct Pair {
    sim::PersonScan neutral, joy;
    CorrespondenceResult neutral_corr, joy_corr;
};

const Pair& pair() {
    static const Pair p = [] {
        const auto& model = default_face_model();
        const sim::Person person = sim::make_person(model, 2);
        const sim::AlbedoTexture albedo = sim::paint_albedo(model, person);
        Pair out{sim::scan_person(model, person, albedo, Pose::kNeutral, 0), sim::scan_person(model, person, albedo, Pose::kJoy, 0),
                 {}, {}};
        CorrespondenceOptions o;
        o.max_landmark_distance_mm = 15.0;  // the true jaw landmarks can lie just off the scan
        out.neutral_corr = correspond(out.neutral.scan.scan.raw, out.neutral.truth.landmarks, o);
        out.joy_corr = correspond(out.joy.scan.scan.raw, out.joy.truth.landmarks, o);
        return out;
    }();
    return p;
}

void BM_BareCorrespondence(benchmark::State& state) {
    const Pair& p = pair();
    CorrespondenceOptions o;
    o.max_landmark_distance_mm = 15.0;
    for (auto _ : state) {
        const SurfaceQuery scan(p.joy.scan.scan.raw.V, p.joy.scan.scan.raw.F);
        benchmark::DoNotOptimize(correspond(scan, p.joy.truth.landmarks, o));
    }
}
BENCHMARK(BM_BareCorrespondence)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime();

void BM_Refine(benchmark::State& state) {
    const Pair& p = pair();
    NonrigidOptions o;
    o.solver = static_cast<SparseSolver>(state.range(0));
    const SurfaceQuery scan(p.joy.scan.scan.raw.V, p.joy.scan.scan.raw.F);
    double factorise = 0.0;
    for (auto _ : state) {
        const NonrigidResult r = refine_nonrigid(p.neutral_corr.mesh.V, p.neutral_corr.mesh.F, p.joy_corr, scan, o);
        factorise = r.factorise_ms;
        benchmark::DoNotOptimize(r.V.data());
    }
    state.counters["solve_ms"] = factorise;
    state.SetLabel(state.range(0) == static_cast<int>(SparseSolver::kConjugateGradient) ? "conjugate gradients"
                   : state.range(0) == static_cast<int>(SparseSolver::kSimplicialLdlt) ? "SimplicialLDLT"
                                                                                         : "CHOLMOD supernodal");
}
// The whole photometric refinement (both scans' misregistration estimates, two BVHs, two passes of
// resampling and forward + backward DIS on the face's box of the 640 x 480 image, smoothing,
// back-projection, fold guard); DIS alone as a counter. CPU time is the process's (OpenCV's threads
// included): run under `taskset -c 0` for one core. The second case reuses the neutral's estimate
// (FlowScan::misregistration), as the expressions of one subject can.

void BM_FlowRefine(benchmark::State& state) {
    const Pair& p = pair();
    double flow_ms = 0.0;
    for (auto _ : state) {
        const PhotometricResult r = refine_photometric(p.neutral_corr.mesh.V, p.neutral_corr.mesh.F, {&p.neutral.scan.scan.raw, &p.neutral.scan.scan.colour},
                                                       p.joy_corr, {&p.joy.scan.scan.raw, &p.joy.scan.scan.colour});
        flow_ms = r.flow_ms;
        benchmark::DoNotOptimize(r.V.data());
    }
    state.counters["dis_ms"] = flow_ms;
}
BENCHMARK(BM_FlowRefine)->Unit(benchmark::kMillisecond)->Iterations(3)->MeasureProcessCPUTime();

void BM_FlowRefineNeutralReused(benchmark::State& state) {
    const Pair& p = pair();
    const Misregistration neutral = estimate_misregistration(p.neutral.scan.scan.raw, p.neutral.scan.scan.colour);
    double flow_ms = 0.0;
    for (auto _ : state) {
        const PhotometricResult r =
            refine_photometric(p.neutral_corr.mesh.V, p.neutral_corr.mesh.F, {&p.neutral.scan.scan.raw, &p.neutral.scan.scan.colour, &neutral},
                               p.joy_corr, {&p.joy.scan.scan.raw, &p.joy.scan.scan.colour});
        flow_ms = r.flow_ms;
        benchmark::DoNotOptimize(r.V.data());
    }
    state.counters["dis_ms"] = flow_ms;
}
BENCHMARK(BM_FlowRefineNeutralReused)->Unit(benchmark::kMillisecond)->Iterations(3)->MeasureProcessCPUTime();

// The misregistration estimate of one scan alone.
void BM_Misregistration(benchmark::State& state) {
    const Pair& p = pair();
    for (auto _ : state) benchmark::DoNotOptimize(estimate_misregistration(p.joy.scan.scan.raw, p.joy.scan.scan.colour).mean_px);
}
BENCHMARK(BM_Misregistration)->Unit(benchmark::kMillisecond)->Iterations(5)->MeasureProcessCPUTime();

BENCHMARK(BM_Refine)
    ->Arg(static_cast<int>(SparseSolver::kConjugateGradient))
    ->Arg(static_cast<int>(SparseSolver::kSimplicialLdlt))
    ->Arg(static_cast<int>(SparseSolver::kCholmodSupernodal))
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2);

}  // namespace
