// The statistical face model behind the automatic landmarks (auto_landmarks.h): PCA over the
// catalogue's own corresponded meshes, on the level-2 vertex subset, and its versioned binary form.
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <map>
#include <numeric>

#include "facestation/core/error.h"
#include "facestation/core/pose.h"
#include "model_blob.h"
#include "facestation/processing/auto_landmarks.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/correspondence.h"
#include "facestation/processing/rigid_alignment.h"
#include "facestation/processing/subdivision.h"

namespace facestation::processing {

namespace {

constexpr int kCorrespondedVertices = 9648;
// Levels 0-2 of the subdivision (Table I): 636 vertices spread over the whole face about 8 mm apart,
// dense enough for point-to-plane fitting and cheap enough for the 200 ms budget.
constexpr int kSubsetVertices = kTableOne[2].vertices;
constexpr char kMagic[4] = {'F', 'S', 'L', 'M'};

Positions subset_of(const Positions& V) { return V.topRows(kSubsetVertices); }

Eigen::VectorXd flatten(const Positions& P) {
    Eigen::VectorXd x(P.size());
    for (Eigen::Index i = 0; i < P.rows(); ++i) x.segment<3>(3 * i) = P.row(i).transpose();
    return x;
}

Positions unflatten(const Eigen::VectorXd& x) {
    Positions P(x.size() / 3, 3);
    for (Eigen::Index i = 0; i < P.rows(); ++i) P.row(i) = x.segment<3>(3 * i).transpose();
    return P;
}

// The level-2 triangles over the first 636 vertices: the base face linearly subdivided twice (the
// correspondence's first two steps are linear and keep vertex order, so the ids match).
Triangles subset_triangles() {
    Triangles F = base_face().triangles;
    Eigen::Index n = BaseFace::kLandmarkCount;
    for (int level = 0; level < 2; ++level) {
        const SubdivisionStencil s = subdivision_stencil(F, n, SubdivisionScheme::kLinear);
        F = s.F;
        n = s.S.rows();
    }
    return F;
}

// Rigid fit that ignores the half of the points that fit worst (an expression's moving parts).
Eigen::Isometry3d robust_fit(const Positions& moving, const Positions& fixed) {
    Eigen::Isometry3d T = rigid_fit(moving, fixed);
    for (int round = 0; round < 2; ++round) {
        const Eigen::VectorXd d = (transformed(T, moving) - fixed).rowwise().norm();
        std::vector<double> sorted(d.data(), d.data() + d.size());
        std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
        const double median = sorted[sorted.size() / 2];
        std::vector<Eigen::Index> keep;
        for (Eigen::Index i = 0; i < d.size(); ++i)
            if (d(i) <= median) keep.push_back(i);
        if (keep.size() < 6) break;
        Positions a(static_cast<Eigen::Index>(keep.size()), 3), b(a.rows(), 3);
        for (std::size_t k = 0; k < keep.size(); ++k) a.row(static_cast<Eigen::Index>(k)) = moving.row(keep[k]), b.row(static_cast<Eigen::Index>(k)) = fixed.row(keep[k]);
        T = rigid_fit(a, b);
    }
    return T;
}

using blob::Reader;
using blob::Writer;
using blob::read_pca;
using blob::write_pca;

}  // namespace

Positions LandmarkModel::surface(const Eigen::VectorXd& shape_coefficients, const Eigen::VectorXd& expression_coefficients) const {
    Eigen::VectorXd x = shape_coefficients.size() > 0 ? shape.reconstruct(shape_coefficients) : shape.mean;
    if (expression_coefficients.size() > 0 && expression.modes() > 0)
        x += expression.basis.leftCols(expression_coefficients.size()) * expression_coefficients;
    return unflatten(x);
}

LandmarkModel train_landmark_model(const std::vector<LandmarkTrainingFace>& faces, const LandmarkModelOptions& options) {
    for (const auto& f : faces)
        if (f.V.rows() != kCorrespondedVertices)
            throw_error(ErrorCode::kInvalidArgument, "landmark model: face " + f.subject + "/" + f.pose + " has " +
                                                         std::to_string(f.V.rows()) + " vertices, not " +
                                                         std::to_string(kCorrespondedVertices));
    LandmarkModel m;
    std::map<std::string, std::size_t> neutral_of;  // subject -> its first neutral face
    std::vector<std::size_t> neutrals, expressions;
    for (std::size_t i = 0; i < faces.size(); ++i) {
        const auto& f = faces[i];
        if (is_neutral(f.pose)) {
            neutrals.push_back(i);
            neutral_of.emplace(f.subject, i);
        }
    }
    if (neutral_of.size() < 2)
        throw_error(ErrorCode::kInvalidArgument, "landmark model: needs neutral faces of at least two subjects, has " +
                                                     std::to_string(neutral_of.size()));
    // A subject counts once its neutral is in (first-seen order); an expression without its subject's
    // neutral has no displacement to contribute and is not counted.
    for (const auto& f : faces)
        if (neutral_of.count(f.subject) && std::find(m.training_subjects.begin(), m.training_subjects.end(), f.subject) == m.training_subjects.end())
            m.training_subjects.push_back(f.subject);
    for (std::size_t i = 0; i < faces.size(); ++i)
        if (!is_neutral(faces[i].pose) && neutral_of.count(faces[i].subject)) expressions.push_back(i);
    m.training_faces = static_cast<int>(neutrals.size() + expressions.size());
    m.vertices.resize(kSubsetVertices);
    std::iota(m.vertices.begin(), m.vertices.end(), 0);
    m.triangles = subset_triangles();

    // Generalised Procrustes (rigid: the scanner measures true size) of the neutral subsets, in the frame
    // of the first neutral: the training scans face the scanner, so the model frame is the frontal pose.
    std::vector<Positions> aligned(faces.size());
    std::vector<Eigen::Isometry3d> to_model(faces.size(), Eigen::Isometry3d::Identity());
    Positions mean = subset_of(faces[neutrals[0]].V);
    for (int round = 0; round < 4; ++round) {
        Positions sum = Positions::Zero(kSubsetVertices, 3);
        for (std::size_t i : neutrals) {
            to_model[i] = rigid_fit(subset_of(faces[i].V), mean);
            aligned[i] = transformed(to_model[i], subset_of(faces[i].V));
            sum += aligned[i];
        }
        const Positions next = sum / static_cast<double>(neutrals.size());
        // Keep the mean in the first neutral's frame so the frame does not wander between rounds.
        mean = round == 0 ? next : transformed(rigid_fit(next, mean), next);
    }
    Eigen::MatrixXd samples(static_cast<Eigen::Index>(neutrals.size()), 3 * kSubsetVertices);
    for (std::size_t k = 0; k < neutrals.size(); ++k) samples.row(static_cast<Eigen::Index>(k)) = flatten(aligned[neutrals[k]]).transpose();
    const int max_shape = static_cast<int>(neutrals.size()) - 1;
    if (options.shape_modes > max_shape)
        throw_error(ErrorCode::kInvalidArgument, "landmark model: " + std::to_string(options.shape_modes) + " shape modes asked, " +
                                                     std::to_string(neutrals.size()) + " neutral faces support " + std::to_string(max_shape));
    m.shape = fit_pca(samples, options.shape_modes > 0 ? options.shape_modes : std::min<int>(max_shape, static_cast<int>(neutral_of.size()) - 1));

    m.landmark_spread = Eigen::VectorXd::Zero(BaseFace::kLandmarkCount);
    for (std::size_t i : neutrals)
        for (int l = 0; l < BaseFace::kLandmarkCount; ++l) m.landmark_spread(l) += (aligned[i].row(l) - m.shape.mean.segment<3>(3 * l).transpose()).squaredNorm();
    m.landmark_spread = (m.landmark_spread / static_cast<double>(neutrals.size())).cwiseSqrt();

    // Expression displacements from the subject's neutral, rotated into the model frame. The samples go
    // in with their negatives so that the space is centred on "no expression" (a neutral scan has zero
    // coefficients, not minus the average expression).
    if (options.expression_modes > static_cast<int>(expressions.size()))
        throw_error(ErrorCode::kInvalidArgument, "landmark model: " + std::to_string(options.expression_modes) + " expression modes asked, " +
                                                     std::to_string(expressions.size()) + " expression faces support " +
                                                     std::to_string(expressions.size()));
    m.expression.mean = Eigen::VectorXd::Zero(3 * kSubsetVertices);
    m.expression.basis.resize(3 * kSubsetVertices, 0);
    if (!expressions.empty()) {
        Eigen::MatrixXd d(2 * static_cast<Eigen::Index>(expressions.size()), 3 * kSubsetVertices);
        for (std::size_t k = 0; k < expressions.size(); ++k) {
            const std::size_t e = expressions[k], n = neutral_of.at(faces[e].subject);
            const Positions neutral = subset_of(faces[n].V);
            const Positions expr = transformed(robust_fit(subset_of(faces[e].V), neutral), subset_of(faces[e].V));
            const Positions disp = (expr - neutral) * to_model[n].linear().transpose();
            d.row(2 * static_cast<Eigen::Index>(k)) = flatten(disp).transpose();
            d.row(2 * static_cast<Eigen::Index>(k) + 1) = -flatten(disp).transpose();
        }
        const int modes = options.expression_modes > 0 ? options.expression_modes : static_cast<int>(expressions.size());
        m.expression = fit_pca(d, modes);
        m.expression.mean.setZero();
    }
    return m;
}

std::string serialise_landmark_model(const LandmarkModel& m) {
    Writer w;
    w.out.append(kMagic, 4);
    w.pod<std::uint32_t>(LandmarkModel::kFormatVersion);
    w.pod<std::uint32_t>(static_cast<std::uint32_t>(m.training_subjects.size()));
    for (const auto& s : m.training_subjects) w.str(s);
    w.pod<std::int32_t>(m.training_faces);
    write_pca(w, m.shape);
    write_pca(w, m.expression);
    w.pod<std::int64_t>(static_cast<std::int64_t>(m.vertices.size()));
    for (int v : m.vertices) w.pod<std::int32_t>(v);
    w.mat(m.triangles);
    w.mat(m.landmark_spread);
    return w.out;
}

LandmarkModel deserialise_landmark_model(const std::string& blob) {
    if (blob.size() < 8 || std::memcmp(blob.data(), kMagic, 4) != 0)
        throw_error(ErrorCode::kCorrupt, "landmark model: not a FaceStation landmark model");
    Reader r{blob, 4, "landmark model"};
    const auto version = r.pod<std::uint32_t>();
    if (version != LandmarkModel::kFormatVersion)
        throw_error(ErrorCode::kCorrupt, "landmark model: format version " + std::to_string(version) + ", this build reads " +
                                             std::to_string(LandmarkModel::kFormatVersion));
    LandmarkModel m;
    const auto ns = r.pod<std::uint32_t>();
    if (ns > blob.size()) r.bad();
    for (std::uint32_t i = 0; i < ns; ++i) m.training_subjects.push_back(r.str());
    m.training_faces = r.pod<std::int32_t>();
    read_pca(r, m.shape);
    read_pca(r, m.expression);
    const auto nv = r.pod<std::int64_t>();
    if (nv < 0 || static_cast<std::size_t>(nv) * 4 > blob.size() - r.at) r.bad();
    m.vertices.resize(static_cast<std::size_t>(nv));
    for (auto& v : m.vertices) v = r.pod<std::int32_t>();
    r.mat(m.triangles);
    r.mat(m.landmark_spread);
    if (r.at != blob.size()) r.bad();
    const Eigen::Index dim = 3 * static_cast<Eigen::Index>(m.vertices.size());
    if (m.vertices.size() < static_cast<std::size_t>(BaseFace::kLandmarkCount) || m.shape.dimension() != dim || m.shape.basis.rows() != dim ||
        m.shape.stddev.size() != m.shape.modes() || m.expression.dimension() != dim || m.expression.basis.rows() != dim ||
        m.expression.stddev.size() != m.expression.modes() || m.landmark_spread.size() != BaseFace::kLandmarkCount)
        throw_error(ErrorCode::kCorrupt, "landmark model: inconsistent sizes");
    if (m.triangles.size() > 0 && (m.triangles.minCoeff() < 0 || m.triangles.maxCoeff() >= static_cast<int>(m.vertices.size())))
        throw_error(ErrorCode::kCorrupt, "landmark model: triangle vertex out of range");
    return m;
}

std::vector<LandmarkDeviation> landmark_deviations(const LandmarkModel& model, const Positions& landmarks, double min_limit_mm, double spreads) {
    constexpr int n = BaseFace::kLandmarkCount;
    if (landmarks.rows() != n || model.shape.mean.size() < 3 * n || model.landmark_spread.size() != n)
        throw_error(ErrorCode::kInvalidArgument, "landmark deviations: need 48 landmarks and a landmarks model");
    Eigen::Matrix3Xd expected(3, n), placed(3, n);
    for (int i = 0; i < n; ++i) {
        expected.col(i) = model.shape.mean.segment<3>(3 * i);
        placed.col(i) = landmarks.row(i).transpose();
    }
    std::vector<LandmarkDeviation> out(n);
    std::vector<int> inliers(n);
    std::iota(inliers.begin(), inliers.end(), 0);
    for (int round = 0; round < 3; ++round) {
        Eigen::Matrix3Xd src(3, static_cast<Eigen::Index>(inliers.size())), dst(3, static_cast<Eigen::Index>(inliers.size()));
        for (std::size_t k = 0; k < inliers.size(); ++k) {
            src.col(static_cast<Eigen::Index>(k)) = expected.col(inliers[k]);
            dst.col(static_cast<Eigen::Index>(k)) = placed.col(inliers[k]);
        }
        const Eigen::Matrix4d T = Eigen::umeyama(src, dst, true);
        const Eigen::Matrix3Xd moved = (T.topLeftCorner<3, 3>() * expected).colwise() + T.topRightCorner<3, 1>();
        std::vector<int> next;
        for (int i = 0; i < n; ++i) {
            out[static_cast<std::size_t>(i)] = {i, (moved.col(i) - placed.col(i)).norm(), std::max(min_limit_mm, spreads * model.landmark_spread(i))};
            if (!out[static_cast<std::size_t>(i)].far()) next.push_back(i);
        }
        if (next.size() == inliers.size() || next.size() < 8) break;  // settled, or too few left to fit a similarity
        inliers = std::move(next);
    }
    return out;
}

}  // namespace facestation::processing
