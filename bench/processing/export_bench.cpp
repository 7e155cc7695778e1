// The exports: rendering a 640 x 480 frame of the 9,648-vertex face (target <= 100 ms; BVH
// build included, as every animation frame is a new mesh) beside a brute-force renderer that tests every
// triangle for every pixel (on a small image: compare the per-pixel counters), and a 10 s / 30 fps
// animation with 7 morph targets exported to .glb (target <= 1 s) beside writing the same frames as
// ASCII OBJ files, the way without morph targets.
// Run: build/bench/processing/processing_bench --benchmark_filter='Render|Export|Obj'
#include <benchmark/benchmark.h>

#include "../brute_force_ray.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>

#include "export_face.h"
#include "facestation/processing/gltf_export.h"
#include "facestation/processing/mesh_render.h"

using namespace facestation;
using namespace facestation::processing;
namespace fs = std::filesystem;

namespace {

const testing::ExportFace& bench_face() {
    static const testing::ExportFace face = testing::make_export_face(default_face_model());
    return face;
}

constexpr int kFps = 30, kSeconds = 10;

// 301 keys (10 s at 30 fps): each of the 7 poses rises and falls in turn.
WeightTimeline bench_timeline(int poses) {
    WeightTimeline t;
    const int keys = kFps * kSeconds + 1;
    t.times_s = Eigen::VectorXd::LinSpaced(keys, 0.0, kSeconds);
    t.weights.resize(keys, poses);
    for (int k = 0; k < keys; ++k)
        for (int j = 0; j < poses; ++j)
            t.weights(k, j) = std::max(0.0, 1.0 - std::abs(static_cast<double>(k) / (keys - 1) * poses - j - 0.5));
    return t;
}

fs::path bench_dir() {
    static const fs::path dir = [] {
        const fs::path d = fs::temp_directory_path() / "facestation-export-bench";
        fs::create_directories(d);
        return d;
    }();
    return dir;
}

void BM_RenderFrameEmbree(benchmark::State& state) {
    const auto& face = bench_face();
    RenderOptions o;
    o.width = static_cast<int>(state.range(0));
    o.height = o.width * 3 / 4;
    for (auto _ : state) benchmark::DoNotOptimize(render_mesh(face.neutral, o));
    const double pixels = static_cast<double>(o.width) * o.height;
    state.counters["pixels"] = pixels;
    state.counters["time_per_pixel"] = benchmark::Counter(pixels, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_RenderFrameEmbree)->Arg(640)->Arg(80)->Unit(benchmark::kMillisecond)->UseRealTime();  // 2 threads

// Baseline: one ray per pixel tested against every triangle (Moller-Trumbore), nearest hit kept, with
// the same camera and Lambert term, so the per-pixel cost compares like with like.
void BM_RenderFrameBruteForce(benchmark::State& state) {
    const auto& face = bench_face();
    const auto& V = face.neutral.V;
    const auto& F = face.neutral.F;
    const int w = static_cast<int>(state.range(0)), h = w * 3 / 4;
    Eigen::AlignedBox3d box;
    for (Eigen::Index i = 0; i < V.rows(); ++i) box.extend(V.row(i).transpose());
    const double tan_y = std::tan(0.5 * 25.0 * M_PI / 180.0), tan_x = tan_y * w / h;
    const Eigen::Vector3d size = box.sizes() * 1.16;
    const double half = std::max(0.5 * size.y(), 0.5 * size.x() * h / w);
    const Eigen::Vector3d eye(box.center().x(), box.center().y(), box.max().z() + half / tan_y);
    const Positions Nf = face_normals(V, F);
    const Eigen::Vector3d light = Eigen::Vector3d(-0.4, 0.5, 1.0).normalized();
    std::vector<std::uint8_t> img(static_cast<std::size_t>(w * h));
    for (auto _ : state) {
        for (int r = 0; r < h; ++r)
            for (int c = 0; c < w; ++c) {
                const Eigen::Vector3d d((2.0 * (c + 0.5) / w - 1.0) * tan_x, (1.0 - 2.0 * (r + 0.5) / h) * tan_y, -1.0);
                double best = std::numeric_limits<double>::infinity();
                Eigen::Index hit = -1;
                for (Eigen::Index f = 0; f < F.rows(); ++f) {
                    const auto t = bench::ray_triangle(eye, d, V.row(F(f, 0)), V.row(F(f, 1)), V.row(F(f, 2)));
                    if (t && *t > 0 && *t < best) best = *t, hit = f;
                }
                img[static_cast<std::size_t>(r * w + c)] =
                    hit < 0 ? 0 : static_cast<std::uint8_t>(255.0 * std::max(0.0, std::abs(Nf.row(hit).dot(light))));
            }
        benchmark::DoNotOptimize(img.data());
    }
    const double pixels = static_cast<double>(w) * h;
    state.counters["pixels"] = pixels;
    state.counters["time_per_pixel"] = benchmark::Counter(pixels, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_RenderFrameBruteForce)->Arg(80)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();

void BM_ExportGlb10s30fps7Targets(benchmark::State& state) {
    const auto& face = bench_face();
    GltfFace g;
    g.neutral = face.neutral;
    g.poses = face.poses;
    g.animations.push_back(bench_timeline(static_cast<int>(g.poses.size())));
    const fs::path file = bench_dir() / "animation.glb";
    for (auto _ : state) write_glb(file, g);
    state.counters["targets"] = static_cast<double>(g.poses.size());
    state.counters["MB"] = static_cast<double>(fs::file_size(file)) / 1e6;
}
BENCHMARK(BM_ExportGlb10s30fps7Targets)->Unit(benchmark::kMillisecond)->UseRealTime();

// Baseline: the same 301 frames blended on the CPU and written as one ASCII OBJ each (what a tool
// without morph targets would have to exchange), buffered stdio, no fsync.
void BM_BaselineObjPerFrame(benchmark::State& state) {
    const auto& face = bench_face();
    const WeightTimeline t = bench_timeline(static_cast<int>(face.poses.size()));
    std::uintmax_t bytes = 0;
    for (auto _ : state) {
        bytes = 0;
        for (Eigen::Index k = 0; k < t.times_s.size(); ++k) {
            Positions V = face.neutral.V;
            for (std::size_t j = 0; j < face.poses.size(); ++j) V += t.weights(k, static_cast<Eigen::Index>(j)) * face.poses[j].second;
            const fs::path file = bench_dir() / ("frame" + std::to_string(k) + ".obj");
            FILE* f = std::fopen(file.c_str(), "w");
            if (!f) {
                state.SkipWithError("cannot write OBJ");
                return;
            }
            for (Eigen::Index i = 0; i < V.rows(); ++i) std::fprintf(f, "v %.6f %.6f %.6f\n", V(i, 0), V(i, 1), V(i, 2));
            for (Eigen::Index i = 0; i < face.neutral.F.rows(); ++i)
                std::fprintf(f, "f %d %d %d\n", face.neutral.F(i, 0) + 1, face.neutral.F(i, 1) + 1, face.neutral.F(i, 2) + 1);
            std::fclose(f);
            bytes += fs::file_size(file);
        }
    }
    state.counters["frames"] = static_cast<double>(t.times_s.size());
    state.counters["MB"] = static_cast<double>(bytes) / 1e6;
    for (Eigen::Index k = 0; k < t.times_s.size(); ++k) fs::remove(bench_dir() / ("frame" + std::to_string(k) + ".obj"));
}
BENCHMARK(BM_BaselineObjPerFrame)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();

}  // namespace
