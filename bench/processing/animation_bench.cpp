// Blending 8 poses over the 9,648-vertex corresponded mesh, one frame (target <= 50 us per frame):
// blend_into on the packed float form (the playback path) and on the double basis (one vectorised pass
// per pose), beside a naive per-vertex loop. Inputs: a simulated
// person, corresponded from the model's face area with its true landmarks: the neutral and eight poses
// (the seven expressions and a second joy). Compare CPU times: the wall time includes other load.
#include <benchmark/benchmark.h>

#include "facestation/processing/animation.h"
#include "facestation/processing/correspondence.h"
#include "facestation/processing/face_model.h"
#include "facestation/sim/ict_landmarks.h"
#include "facestation/sim/person.h"

using namespace facestation;
using namespace facestation::processing;

namespace {

Positions corresponded(const FaceModel& model, const sim::Person& person, const Eigen::VectorXd& expression, const Triangles& F) {
    const Positions all = sim::person_vertices(model, person, expression);
    Mesh face;
    face.V = all.topRows(FaceModel::kFaceVertices.end);
    face.F = F;
    return correspond(face, sim::true_landmarks(all)).mesh.V;
}

const PoseBasis& basis() {
    static const PoseBasis b = [] {
        const FaceModel& model = default_face_model();
        Eigen::Index n = 0;
        while (n < model.triangles.rows() && model.triangle_polygon[static_cast<std::size_t>(n)] < FaceModel::kFacePolygons.end) ++n;
        const Triangles F = model.triangles.topRows(n);
        const sim::Person person = sim::make_person(model, 77);
        PoseBasis out;
        out.neutral = corresponded(model, person, Eigen::VectorXd(), F);
        for (std::size_t p = 1; p < sim::kAllPoses.size(); ++p) {
            out.names.emplace_back(pose_name(sim::kAllPoses[p]));
            out.displacements.push_back(corresponded(model, person, person.style.pose_weights[p], F) - out.neutral);
        }
        out.names.emplace_back("joy_2");
        out.displacements.push_back(
            corresponded(model, person, sim::scan_variation(model, person, Pose::kJoy, 1).expression_weights, F) - out.neutral);
        return out;
    }();
    return b;
}

Eigen::VectorXd frame_weights(int frame, Eigen::Index poses) {
    Eigen::VectorXd w(poses);
    for (Eigen::Index k = 0; k < poses; ++k) w(k) = 0.5 + 0.4 * std::sin(0.1 * frame + static_cast<double>(k));
    return w;
}

void BM_Blend8Poses(benchmark::State& state) {
    const PoseBasis& b = basis();
    Positions out;
    int frame = 0;
    for (auto _ : state) {
        blend_into(b, frame_weights(frame++, static_cast<Eigen::Index>(b.names.size())), out);
        benchmark::DoNotOptimize(out.data());
        benchmark::ClobberMemory();
    }
    state.counters["vertices"] = static_cast<double>(b.neutral.rows());
    state.counters["poses"] = static_cast<double>(b.names.size());
}
BENCHMARK(BM_Blend8Poses)->Unit(benchmark::kMicrosecond);

void BM_Blend8PosesPackedFloat(benchmark::State& state) {
    const PackedPoses p = pack_poses(basis());
    Positions out;
    int frame = 0;
    for (auto _ : state) {
        blend_into(p, frame_weights(frame++, static_cast<Eigen::Index>(p.names.size())), out);
        benchmark::DoNotOptimize(out.data());
        benchmark::ClobberMemory();
    }
}
BENCHMARK(BM_Blend8PosesPackedFloat)->Unit(benchmark::kMicrosecond);

void BM_Blend8PosesNaiveBaseline(benchmark::State& state) {
    const PoseBasis& b = basis();
    Positions out(b.neutral.rows(), 3);
    int frame = 0;
    for (auto _ : state) {
        const Eigen::VectorXd w = frame_weights(frame++, static_cast<Eigen::Index>(b.names.size()));
        // Vertex by vertex, coordinate by coordinate, pose by pose, through Eigen's checked-free
        // coefficient access: what one writes first.
        for (Eigen::Index i = 0; i < b.neutral.rows(); ++i)
            for (int c = 0; c < 3; ++c) {
                double s = b.neutral(i, c);
                for (std::size_t k = 0; k < b.displacements.size(); ++k)
                    s += w(static_cast<Eigen::Index>(k)) * b.displacements[k](i, c);
                out(i, c) = s;
            }
        benchmark::DoNotOptimize(out.data());
        benchmark::ClobberMemory();
    }
}
BENCHMARK(BM_Blend8PosesNaiveBaseline)->Unit(benchmark::kMicrosecond);

}  // namespace
