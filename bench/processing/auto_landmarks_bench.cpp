// Speed of the automatic landmarks for one FINE scan (640 x 480 range and colour; target
// <= 200 ms), beside naive baselines in the same run: the model's mean shape at the initial pose (no
// fit), the rigid-only fit (mean shape, no coefficients), the fit without the colour image (no dlib),
// the fit without its stages (non-rigid, colour features) and the dlib detection alone. Inputs: a model trained on 10 simulated people (neutral + joy) and one
// held-out person's neutral FINE scan.
#include <benchmark/benchmark.h>

#include "facestation/processing/auto_landmarks.h"
#include "facestation/processing/face_landmarks_2d.h"
#include "facestation/processing/face_model.h"
#include "facestation/sim/landmark_data.h"

namespace facestation {
namespace {

struct Data {
    processing::LandmarkModel model;
    sim::LandmarkTestScan scan;
};

const Data& data() {
    static const Data d = [] {
        Data out;
        const auto& m = processing::default_face_model();
        out.model = processing::train_landmark_model(
            sim::simulated_landmark_training_set(m, 42000, 10, {Pose::kNeutral, Pose::kJoy}, sim::photo_scanner_options(320)));
        sim::ScannerOptions fine;  // the station's defaults: FINE, 640 x 480 colour
        out.scan = sim::simulated_landmark_scan(m, 43000, Pose::kNeutral, 0, fine);
        // Load dlib's predictor outside the timing.
        processing::place_landmarks_automatically(out.model, out.scan.raw, &out.scan.scan.scan.scan.colour);
        return out;
    }();
    return d;
}

void run(benchmark::State& state, const processing::AutoLandmarkOptions& o, bool colour) {
    const auto& d = data();
    for (auto _ : state)
        benchmark::DoNotOptimize(processing::place_landmarks_automatically(d.model, d.scan.raw, colour ? &d.scan.scan.scan.scan.colour : nullptr, o));
    state.counters["raw_vertices"] = static_cast<double>(d.scan.raw.mesh.V.rows());
}

void BM_AutoLandmarksFine(benchmark::State& state) { run(state, {}, true); }
BENCHMARK(BM_AutoLandmarksFine)->Unit(benchmark::kMillisecond);

void BM_AutoLandmarksFineNoColour(benchmark::State& state) { run(state, {}, false); }
BENCHMARK(BM_AutoLandmarksFineNoColour)->Unit(benchmark::kMillisecond);

// Without the non-rigid stage (the model fit alone): what that stage costs.
void BM_AutoLandmarksFineNoNonrigid(benchmark::State& state) {
    processing::AutoLandmarkOptions o;
    o.nonrigid_stiffness.clear();
    run(state, o, true);
}
BENCHMARK(BM_AutoLandmarksFineNoNonrigid)->Unit(benchmark::kMillisecond);

// Without the colour features (the lip corners from the colour image): what they cost.
void BM_AutoLandmarksFineNoColourFeatures(benchmark::State& state) {
    processing::AutoLandmarkOptions o;
    o.colour_features = false;
    run(state, o, true);
}
BENCHMARK(BM_AutoLandmarksFineNoColourFeatures)->Unit(benchmark::kMillisecond);

void BM_AutoLandmarksRigidOnlyBaseline(benchmark::State& state) {
    processing::AutoLandmarkOptions o;
    o.fit_coefficients = false;
    run(state, o, true);
}
BENCHMARK(BM_AutoLandmarksRigidOnlyBaseline)->Unit(benchmark::kMillisecond);

void BM_AutoLandmarksMeanShapeBaseline(benchmark::State& state) {
    processing::AutoLandmarkOptions o;
    o.iterations = 0;
    run(state, o, true);
}
BENCHMARK(BM_AutoLandmarksMeanShapeBaseline)->Unit(benchmark::kMillisecond);

void BM_Dlib68OnFineColour(benchmark::State& state) {
    const auto& d = data();
    for (auto _ : state) benchmark::DoNotOptimize(processing::detect_landmarks_2d(d.scan.scan.scan.scan.colour));
}
BENCHMARK(BM_Dlib68OnFineColour)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace facestation
