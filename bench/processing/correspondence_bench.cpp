// Correspondence of a ~60,000-vertex scan: BVH build + the four levels, the projection alone, and a
// brute-force baseline (every projection line tested against every scan triangle) in the same run.
// Run: build/bench/processing/processing_bench  (the ratio is baseline time / Embree time).
#include <benchmark/benchmark.h>

#include <cmath>

#include "../brute_force_ray.h"
#include "facestation/processing/correspondence.h"
#include "facestation/processing/face_model.h"
#include "facestation/sim/resampled_face.h"

using namespace facestation;
using namespace facestation::processing;

namespace {

const sim::ResampledFace& demo_face() {
    static const sim::ResampledFace face = sim::make_resampled_face(default_face_model(), 1);
    return face;
}

// Möller-Trumbore against every triangle: the naive way to find the nearest hit on a line.
double brute_force_nearest_hit(const Mesh& scan, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_max) {
    double best = std::numeric_limits<double>::infinity();
    for (Eigen::Index f = 0; f < scan.F.rows(); ++f) {
        const auto t = bench::ray_triangle(o, d, scan.V.row(scan.F(f, 0)), scan.V.row(scan.F(f, 1)), scan.V.row(scan.F(f, 2)));
        if (t && std::abs(*t) <= t_max && std::abs(*t) < std::abs(best)) best = *t;
    }
    return best;
}

void BM_BuildBvhAndCorrespond(benchmark::State& state) {
    const auto& face = demo_face();
    correspond(face.scan.mesh, face.landmarks);  // builds the shared refinement plan once
    for (auto _ : state) {
        const SurfaceQuery scan(face.scan.mesh.V, face.scan.mesh.F);
        benchmark::DoNotOptimize(correspond(scan, face.landmarks));
    }
    state.counters["scan_vertices"] = static_cast<double>(face.scan.mesh.V.rows());
}
BENCHMARK(BM_BuildBvhAndCorrespond)->Unit(benchmark::kMillisecond);

void BM_CorrespondWithBuiltBvh(benchmark::State& state) {
    const auto& face = demo_face();
    const SurfaceQuery scan(face.scan.mesh.V, face.scan.mesh.F);
    for (auto _ : state) benchmark::DoNotOptimize(correspond(scan, face.landmarks));
}
BENCHMARK(BM_CorrespondWithBuiltBvh)->Unit(benchmark::kMillisecond);

// The projection lines of the final level alone (9,648 lines), Embree against brute force.
struct Lines {
    Positions origins, directions;
    Eigen::VectorXd bounds;
};
const Lines& final_level_lines() {
    static const Lines lines = [] {
        const auto& face = demo_face();
        const auto r = correspond(face.scan.mesh, face.landmarks);
        Lines l;
        l.origins = r.mesh.V;
        l.directions = vertex_normals(r.mesh.V, r.mesh.F);
        l.bounds = Eigen::VectorXd::Constant(r.mesh.V.rows(), 4.0 * mean_edge_length(r.mesh.V, r.mesh.F));
        return l;
    }();
    return lines;
}

void BM_ProjectFinalLevelEmbree(benchmark::State& state) {
    const auto& face = demo_face();
    const SurfaceQuery scan(face.scan.mesh.V, face.scan.mesh.F);
    const Lines& l = final_level_lines();
    const Eigen::Index n = state.range(0);
    for (auto _ : state)
        for (Eigen::Index v = 0; v < n; ++v)
            benchmark::DoNotOptimize(scan.nearest_hit_on_line(l.origins.row(v).transpose(), l.directions.row(v).transpose(), l.bounds(v)));
    state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_ProjectFinalLevelEmbree)->Arg(9648)->Arg(200)->Unit(benchmark::kMillisecond);

void BM_ProjectBruteForceBaseline(benchmark::State& state) {
    const auto& face = demo_face();
    const Lines& l = final_level_lines();
    const Eigen::Index n = state.range(0);  // a sample of the lines: the full set takes minutes
    for (auto _ : state)
        for (Eigen::Index v = 0; v < n; ++v)
            benchmark::DoNotOptimize(brute_force_nearest_hit(face.scan.mesh, l.origins.row(v).transpose(), l.directions.row(v).transpose(), l.bounds(v)));
    state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_ProjectBruteForceBaseline)->Arg(200)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
