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

ResampledFace make_resampled_face(const processing::FaceModel& model, std::uint64_t seed, int texture_grid) {
    using processing::FaceModel;
    constexpr processing::IndexRange kEyeballVertices{21451, 24591}, kEyeballPolygons{21496, 24692};
    ResampledFace face;
    face.identity_weights = random_identity(model, seed);
    const Positions all = model.evaluate(face.identity_weights, Eigen::VectorXd());
    face.landmarks = true_landmarks(all);

    // Face area resampled in texture space, with the face area's own texture triangles.
    const Triangles face_f = model.triangles_of(FaceModel::kFacePolygons, FaceModel::kFaceVertices);
    Triangles face_fuv(face_f.rows(), 3);
    Eigen::Index row = 0;
    for (Eigen::Index f = 0; f < model.triangles.rows(); ++f) {
        const int p = model.triangle_polygon[static_cast<std::size_t>(f)];
        if (p >= FaceModel::kFacePolygons.begin && p < FaceModel::kFacePolygons.end) face_fuv.row(row++) = model.triangle_uv.row(f);
    }
    const Positions face_v = all.middleRows(FaceModel::kFaceVertices.begin, FaceModel::kFaceVertices.size());
    ResampledSurface grid = resample_in_texture_space(face_v, face_f, model.uv, face_fuv, texture_grid);

    // Eyeballs as they are: they close the eye openings, as a scanner sees them.
    const Triangles eye_f = model.triangles_of(kEyeballPolygons, kEyeballVertices);
    const Positions eye_v = all.middleRows(kEyeballVertices.begin, kEyeballVertices.size());

    const Eigen::Index nf = face_v.rows(), ne = eye_v.rows();
    face.truth.V.resize(nf + ne, 3);
    face.truth.V << face_v, eye_v;
    face.truth.F.resize(face_f.rows() + eye_f.rows(), 3);
    face.truth.F << face_f, (eye_f.array() + static_cast<int>(nf)).matrix();

    const Eigen::Index ng = grid.mesh.V.rows();
    face.scan.mesh.V.resize(ng + ne, 3);
    face.scan.mesh.V << grid.mesh.V, eye_v;
    face.scan.mesh.F.resize(grid.mesh.F.rows() + eye_f.rows(), 3);
    face.scan.mesh.F << grid.mesh.F, (eye_f.array() + static_cast<int>(ng)).matrix();
    face.scan.source_triangle = std::move(grid.source_triangle);
    face.scan.barycentric.resize(ng + ne, 3);
    face.scan.barycentric.topRows(ng) = grid.barycentric;
    // Eyeball vertices are the truth's own vertices: point them at a triangle that uses them.
    std::vector<int> owner(static_cast<std::size_t>(ne), -1);
    std::vector<int> corner(static_cast<std::size_t>(ne), 0);
    for (Eigen::Index f = 0; f < eye_f.rows(); ++f)
        for (int k = 0; k < 3; ++k)
            if (owner[static_cast<std::size_t>(eye_f(f, k))] < 0) {
                owner[static_cast<std::size_t>(eye_f(f, k))] = static_cast<int>(face_f.rows() + f);
                corner[static_cast<std::size_t>(eye_f(f, k))] = k;
            }
    for (Eigen::Index v = 0; v < ne; ++v) {
        face.scan.source_triangle.push_back(owner[static_cast<std::size_t>(v)]);
        Eigen::RowVector3d b = Eigen::RowVector3d::Zero();
        b(corner[static_cast<std::size_t>(v)]) = 1.0;
        face.scan.barycentric.row(ng + v) = b;
    }
    return face;
}

}  // namespace facestation::sim
