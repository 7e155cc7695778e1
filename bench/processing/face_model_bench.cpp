// Evaluating a face from the model's weights: the contiguous-Eigen GEMV path against a naive baseline
// (vertex by vertex, mode by mode, in double), for the full face area (9,409 vertices, 153 modes).
#include <benchmark/benchmark.h>

#include "facestation/processing/face_model.h"

using namespace facestation;
using processing::FaceModel;

namespace {

Eigen::VectorXd weights(int n, double scale) {
    Eigen::VectorXd w(n);
    for (int i = 0; i < n; ++i) w(i) = scale * std::sin(1.7 * i + 0.3);
    return w;
}

void BM_EvaluateFaceArea(benchmark::State& state) {
    const FaceModel& model = processing::default_face_model();
    const Eigen::VectorXd a = weights(100, 1.0), b = weights(53, 0.5).cwiseAbs();
    for (auto _ : state) benchmark::DoNotOptimize(model.evaluate(a, b, FaceModel::kFaceVertices));
}
BENCHMARK(BM_EvaluateFaceArea)->Unit(benchmark::kMicrosecond);

void BM_EvaluateFaceAreaNaiveBaseline(benchmark::State& state) {
    const FaceModel& model = processing::default_face_model();
    const Eigen::VectorXd a = weights(100, 1.0), b = weights(53, 0.5).cwiseAbs();
    const int n = FaceModel::kFaceVertices.size();
    for (auto _ : state) {
        Positions out = model.neutral.topRows(n);
        for (int v = 0; v < n; ++v)
            for (int k = 0; k < 3; ++k) {
                double s = 0.0;
                for (int i = 0; i < 100; ++i) s += a(i) * model.identity_deltas(3 * v + k, i);
                for (int j = 0; j < 53; ++j) s += b(j) * model.expression_deltas(3 * v + k, j);
                out(v, k) += s;
            }
        benchmark::DoNotOptimize(out);
    }
}
BENCHMARK(BM_EvaluateFaceAreaNaiveBaseline)->Unit(benchmark::kMicrosecond);

void BM_LoadModelFromCache(benchmark::State& state) {
    processing::default_face_model();  // make sure the cache exists
    const auto dir = processing::locate_face_model_dir();
    for (auto _ : state) benchmark::DoNotOptimize(processing::load_face_model(dir));
}
BENCHMARK(BM_LoadModelFromCache)->Unit(benchmark::kMillisecond)->Iterations(5);

}  // namespace
