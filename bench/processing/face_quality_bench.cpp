// Deformation transfer of 7 poses onto a new neutral beside bounding-box transfer (the target: rigid fit,
// factorisation and 7 solves <= 100 ms on one core), with Eigen's SimplicialLDLT and CHOLMOD; and the
// fill of one displacement matrix (<= 10 ms) beside counting its folds. Inputs: two exact simulated
// people in the 9,648-vertex correspondence (tests/processing/animation_truth.h), the fill's matrix a
// true joy with 31 projection jumps of 6 mm injected. Compare CPU times: the wall time includes other load.
#include <benchmark/benchmark.h>

#include "animation_truth.h"
#include "facestation/processing/displacement_fill.h"
#include "facestation/processing/face_regions.h"
#include "facestation/processing/mesh_quality.h"
#include "facestation/processing/transfer.h"

using namespace facestation;
using namespace facestation::processing;

namespace {

struct Pair {
    testing::SimSubject base, target;
    Positions jumpy;  // the base's joy with jumps
    VertexReliability reliability;
};

const Pair& pair() {
    static const Pair p = [] {
        const FaceModel& model = default_face_model();
        Pair out;
        out.base = testing::make_subject(model, 901);
        out.target = testing::make_subject(model, 902);
        const Positions& N = out.base.basis.neutral;
        out.jumpy = out.base.basis.displacements[0];
        const Positions normals = vertex_normals(N, corresponded_triangles());
        for (int v = 200; v < 9648; v += 311) out.jumpy.row(v) += 6.0 * normals.row(v);
        out.reliability = vertex_reliability(corresponded_triangles(), out.jumpy, {}, {});
        return out;
    }();
    return p;
}

void BM_TransferBoundingBox7Poses(benchmark::State& state) {
    const Pair& p = pair();
    for (auto _ : state) {
        const TransferResult r = transfer_poses(p.base.basis, p.target.basis.neutral);
        benchmark::DoNotOptimize(r.target.displacements.back().data());
    }
    state.counters["poses"] = static_cast<double>(p.base.basis.names.size());
}
BENCHMARK(BM_TransferBoundingBox7Poses)->Unit(benchmark::kMillisecond);

// Arg 0: SimplicialLDLT, 1: CHOLMOD supernodal.
void BM_TransferDeformation7Poses(benchmark::State& state) {
    const Pair& p = pair();
    TransferOptions o;
    o.method = TransferMethod::kDeformation;
    o.deformation.solver = state.range(0) == 0 ? SparseSolver::kSimplicialLdlt : SparseSolver::kCholmodSupernodal;
    for (auto _ : state) {
        const TransferResult r = transfer_poses(p.base.basis, p.target.basis.neutral, o);
        benchmark::DoNotOptimize(r.target.displacements.back().data());
    }
    state.SetLabel(state.range(0) == 0 ? "SimplicialLDLT" : "CHOLMOD");
    state.counters["poses"] = static_cast<double>(p.base.basis.names.size());
}
BENCHMARK(BM_TransferDeformation7Poses)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_FillOneMatrix(benchmark::State& state) {
    const Pair& p = pair();
    for (auto _ : state) {
        const FilledDisplacements f = fill_displacements(p.base.basis.neutral, corresponded_triangles(), p.jumpy, p.reliability);
        benchmark::DoNotOptimize(f.D.data());
    }
    state.counters["filled"] = static_cast<double>(p.reliability.untrusted + p.reliability.partly);
}
BENCHMARK(BM_FillOneMatrix)->Unit(benchmark::kMillisecond);

// The reliability of the same matrix from the displacement alone (no scans: the hole and grazing tests
// need the raw scans' BVHs, which the pipeline has built already).
void BM_ReliabilityOneMatrix(benchmark::State& state) {
    const Pair& p = pair();
    for (auto _ : state) {
        const VertexReliability r = vertex_reliability(corresponded_triangles(), p.jumpy, {}, {});
        benchmark::DoNotOptimize(r.confidence.data());
    }
}
BENCHMARK(BM_ReliabilityOneMatrix)->Unit(benchmark::kMillisecond);

// The baseline of the fill: counting the folds of the same posed mesh once.
void BM_MeshQualityOneMatrix(benchmark::State& state) {
    const Pair& p = pair();
    const Positions posed = p.base.basis.neutral + p.jumpy;
    for (auto _ : state) {
        const MeshQuality q = measure_mesh_quality(p.base.basis.neutral, posed, corresponded_triangles());
        benchmark::DoNotOptimize(q.folded);
    }
}
BENCHMARK(BM_MeshQualityOneMatrix)->Unit(benchmark::kMillisecond);

}  // namespace
