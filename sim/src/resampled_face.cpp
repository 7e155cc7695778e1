// make_resampled_face(): model face -> regular resampling, with its truth.
#include "facestation/sim/resampled_face.h"

#include "facestation/sim/ict_landmarks.h"

namespace facestation::sim {

Eigen::VectorXd random_identity(const processing::FaceModel& model, std::uint64_t seed, double sigma) {
    // std::mt19937_64 is specified bit-for-bit by the standard; normal_distribution is not, so the
    // normal deviates come from Box-Muller on our own uniform draws to keep seeds portable.
    std::mt19937_64 rng(seed);
    auto uniform = [&rng] { return (static_cast<double>(rng() >> 11) + 0.5) * (1.0 / 9007199254740992.0); };
    Eigen::VectorXd w(model.identity_count());
    for (Eigen::Index i = 0; i < w.size(); ++i) {
        const double u1 = uniform(), u2 = uniform();
        w(i) = sigma * std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * 3.14159265358979323846 * u2);
    }
    return w;
}

Mesh face_area(const processing::FaceModel& model, const Eigen::VectorXd& identity_weights,
               const Eigen::VectorXd& expression_weights) {
    Mesh mesh;
    mesh.V = model.evaluate(identity_weights, expression_weights, processing::FaceModel::kFaceVertices);
    mesh.F = model.triangles_of(processing::FaceModel::kFacePolygons, processing::FaceModel::kFaceVertices);
    return mesh;
}

ResampledFace make_resampled_face(const processing::FaceModel& model, std::uint64_t seed, const ResamplingOptions& options) {
    ResampledFace face;
    face.identity_weights = random_identity(model, seed);
    face.truth = face_area(model, face.identity_weights);
    face.scan = resample_regular(face.truth.V, face.truth.F, options);
    face.landmarks = true_landmarks(face.truth.V);
    return face;
}

}  // namespace facestation::sim
