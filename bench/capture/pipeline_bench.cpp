// Processing one person as the station's job does: 8 organized range images
// (neutral, six expressions, eyes closed) with their landmarks -> 8 cleaned meshes -> 8 corresponded
// meshes -> 7 alignments -> 7 displacement matrices, with per-stage counters (ms per person). The
// baseline in the same run is the per-expression design the subject job replaces: every expression
// processed as its own job, re-meshing and re-corresponding the neutral each time.
// Run: build/bench/capture/capture_bench  (ratio: baseline time / subject-job time; target <= 1 s).
#include <benchmark/benchmark.h>

#include "facestation/processing/face_model.h"
#include "facestation/processing/pipeline.h"
#include "facestation/processing/scan_mesh.h"
#include "facestation/sim/person_scan.h"
#include "facestation/sim/simulated_operator.h"

using namespace facestation;

namespace {

const std::vector<processing::PoseScan>& person_scans() {
    static const std::vector<processing::PoseScan> scans = [] {
        const auto& model = processing::default_face_model();
        const sim::Person person = sim::make_person(model, 77);
        const sim::AlbedoTexture albedo = sim::paint_albedo(model, person);
        std::vector<processing::PoseScan> out;
        for (const Pose pose : sim::kAllPoses) {
            sim::ScannerOptions o;
            o.drift_speed_mm_s = 0.3;
            o.drift_rotation_deg_s = 0.06;
            const auto s = sim::scan_person(model, person, albedo, pose, 0, o);
            const auto raw = processing::mesh_from_range_image(s.scan.scan.range);
            out.push_back({std::string(pose_name(pose)), s.scan.scan.range, std::nullopt,
                           sim::place_landmarks(raw.mesh, s.truth.landmarks).landmarks});
        }
        return out;
    }();
    return scans;
}

void BM_ProcessPerson_SubjectJob(benchmark::State& state) {
    const auto& scans = person_scans();
    processing::StageTimes sum;
    for (auto _ : state) {
        const auto r = processing::process_subject(scans);
        benchmark::DoNotOptimize(r.poses.back().displacement.data());
        sum += r.times;
    }
    const double n = static_cast<double>(state.iterations());
    state.counters["mesh_ms"] = sum.mesh_ms / n;
    state.counters["correspondence_ms"] = sum.correspondence_ms / n;
    state.counters["alignment_ms"] = sum.alignment_ms / n;
    state.counters["displacement_ms"] = sum.displacement_ms / n;
    state.counters["matrices"] = 7;
}
BENCHMARK(BM_ProcessPerson_SubjectJob)->Unit(benchmark::kMillisecond)->MinTime(3.0);

void BM_ProcessPerson_PerExpressionJobsBaseline(benchmark::State& state) {
    const auto& scans = person_scans();
    for (auto _ : state) {
        for (std::size_t i = 1; i < scans.size(); ++i) {
            const auto neutral = processing::correspond_scan(scans[0]);
            const auto expression = processing::correspond_scan(scans[i]);
            const auto r = processing::relate_to_neutral(expression, neutral);
            benchmark::DoNotOptimize(r.displacement.data());
        }
    }
}
BENCHMARK(BM_ProcessPerson_PerExpressionJobsBaseline)->Unit(benchmark::kMillisecond)->MinTime(3.0);

}  // namespace

BENCHMARK_MAIN();
