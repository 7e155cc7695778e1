// Speed of the photo-to-3D reconstruction: the landmark fit of one photo (target <= 20 ms),
// the texture-PCA method (<= 10 ms), both without texturing and with it (Embree visibility), and
// training on 70 faces (<= 2 s), beside naive baselines in the same run: the pose of the mean face
// alone (no shape), and the two PCAs without the cross-validation of the weights. Inputs: 10 simulated
// people x 7 poses at the station's 640 x 480 colour size, and one held-out photo.
#include <benchmark/benchmark.h>

#include "facestation/processing/face_model.h"
#include "facestation/processing/pca.h"
#include "facestation/processing/reconstruction.h"
#include "facestation/sim/reconstruction_data.h"

namespace facestation {
namespace {

struct Data {
    std::vector<processing::TrainingFace> faces;
    Triangles F;
    processing::ReconstructionModel model;
    sim::SimulatedPhoto photo;
    processing::Landmarks2D clicks;
};

const Data& data() {
    static const Data d = [] {
        Data out;
        const auto& m = processing::default_face_model();
        for (std::uint64_t p = 0; p < 10; ++p) {
            auto faces = sim::simulated_training_faces(m, 40000 + p, sim::paper_poses(), &out.F);
            out.faces.insert(out.faces.end(), faces.begin(), faces.end());
        }
        out.model = processing::train_reconstruction_model(out.faces, out.F);
        out.photo = sim::simulated_photo(m, 41000);
        out.clicks = sim::operator_clicks_2d(out.photo.exact, 1.0, 1);
        return out;
    }();
    return d;
}

void BM_LandmarkFit(benchmark::State& state) {
    const auto& d = data();
    processing::ReconstructionOptions o;
    o.texture = state.range(0) != 0;
    for (auto _ : state) benchmark::DoNotOptimize(processing::reconstruct_face(d.model, d.photo.photo, d.clicks, o));
}
BENCHMARK(BM_LandmarkFit)->ArgName("texture")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_TexturePca(benchmark::State& state) {
    const auto& d = data();
    processing::ReconstructionOptions o;
    o.method = processing::ReconstructionMethod::kTexturePca;
    o.texture = state.range(0) != 0;
    for (auto _ : state) benchmark::DoNotOptimize(processing::reconstruct_face(d.model, d.photo.photo, d.clicks, o));
}
BENCHMARK(BM_TexturePca)->ArgName("texture")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// Baseline: the mean face posed to the landmarks (no shape coefficients: modes = 1 with a huge prior).
void BM_MeanFacePoseOnly(benchmark::State& state) {
    const auto& d = data();
    processing::ReconstructionOptions o;
    o.texture = false;
    o.modes = 1;
    o.prior_weight = 1e12;
    o.iterations = 1;
    for (auto _ : state) benchmark::DoNotOptimize(processing::reconstruct_face(d.model, d.photo.photo, d.clicks, o));
}
BENCHMARK(BM_MeanFacePoseOnly)->Unit(benchmark::kMillisecond);

void BM_Train70Faces(benchmark::State& state) {
    const auto& d = data();
    for (auto _ : state) benchmark::DoNotOptimize(processing::train_reconstruction_model(d.faces, d.F));
}
BENCHMARK(BM_Train70Faces)->Unit(benchmark::kMillisecond)->Iterations(2);

// Baseline: the geometry PCA alone (what any training must do), no texture, no validation.
void BM_GeometryPcaOnly(benchmark::State& state) {
    const auto& d = data();
    Eigen::MatrixXd G(static_cast<Eigen::Index>(d.faces.size()), 3 * d.faces.front().V.rows());
    for (std::size_t i = 0; i < d.faces.size(); ++i)
        for (Eigen::Index v = 0; v < d.faces[i].V.rows(); ++v) G.block<1, 3>(static_cast<Eigen::Index>(i), 3 * v) = d.faces[i].V.row(v);
    for (auto _ : state) benchmark::DoNotOptimize(processing::fit_pca(G));
}
BENCHMARK(BM_GeometryPcaOnly)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace
}  // namespace facestation
