// Training and use of the photo-to-3D reconstruction model (reconstruction.h): Procrustes + PCA,
// piecewise-affine texture normalisation (OpenCV remap), the texture -> geometry ridge regression,
// the eos-style landmark fit, cross-validated weights, texturing with Embree visibility, and the
// model's binary serialisation.
#include "facestation/processing/reconstruction.h"

#include "facestation/processing/texture_coordinates.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <numeric>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <set>

#include "facestation/core/error.h"
#include "model_blob.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/rigid_alignment.h"
#include "facestation/processing/surface_query.h"

namespace facestation::processing {

namespace {

constexpr int kLandmarks = BaseFace::kLandmarkCount;

Eigen::Vector3d row3(const Eigen::VectorXd& flat, int vertex) { return flat.segment<3>(3 * vertex); }

Positions to_positions(const Eigen::VectorXd& flat) {
    Positions V(flat.size() / 3, 3);
    for (Eigen::Index i = 0; i < V.rows(); ++i) V.row(i) = flat.segment<3>(3 * i).transpose();
    return V;
}

Eigen::VectorXd to_flat(const Positions& V) {
    Eigen::VectorXd flat(V.size());
    for (Eigen::Index i = 0; i < V.rows(); ++i) flat.segment<3>(3 * i) = V.row(i).transpose();
    return flat;
}

// Bilinear colour of `image` at pixel position (x, y) (pixel centres at integers), clamped at the edges.
Eigen::Vector3d sample(const ColourImage& image, double x, double y) {
    const double fx = std::clamp(x, 0.0, image.width - 1.0), fy = std::clamp(y, 0.0, image.height - 1.0);
    const int c0 = std::min(static_cast<int>(fx), image.width - 1), r0 = std::min(static_cast<int>(fy), image.height - 1);
    const int c1 = std::min(c0 + 1, image.width - 1), r1 = std::min(r0 + 1, image.height - 1);
    const double ax = fx - c0, ay = fy - r0;
    auto px = [&](int r, int c) {
        const std::size_t i = (static_cast<std::size_t>(r) * static_cast<std::size_t>(image.width) + static_cast<std::size_t>(c)) * 3;
        return Eigen::Vector3d(image.rgb[i], image.rgb[i + 1], image.rgb[i + 2]);
    };
    return (1 - ay) * ((1 - ax) * px(r0, c0) + ax * px(r0, c1)) + ay * ((1 - ax) * px(r1, c0) + ax * px(r1, c1));
}

// Similarity mapping `from` onto `to` (both #P x 2) in the least-squares sense, as a 3 x 3 homogeneous
// matrix. Closed form with complex numbers (z -> a z + b); written out because GCC 12 warns falsely
// inside Eigen's vectorised 2D umeyama.
Eigen::Matrix3d similarity_2d(const Pixels& from, const Pixels& to) {
    const Eigen::RowVector2d cf = from.colwise().mean(), ct = to.colwise().mean();
    double re = 0, im = 0, den = 0;
    for (Eigen::Index i = 0; i < from.rows(); ++i) {
        const double fx = from(i, 0) - cf.x(), fy = from(i, 1) - cf.y(), tx = to(i, 0) - ct.x(), ty = to(i, 1) - ct.y();
        re += fx * tx + fy * ty;  // conj(f) t
        im += fx * ty - fy * tx;
        den += fx * fx + fy * fy;
    }
    const double a = den > 0 ? re / den : 1.0, b = den > 0 ? im / den : 0.0;
    Eigen::Matrix3d T = Eigen::Matrix3d::Identity();
    T(0, 0) = a, T(0, 1) = -b, T(1, 0) = b, T(1, 1) = a;
    T.topRightCorner<2, 1>() = ct.transpose() - T.topLeftCorner<2, 2>() * cf.transpose();
    return T;
}

Pixels apply_2d(const Eigen::Matrix3d& T, const Pixels& P) {
    return (P * T.topLeftCorner<2, 2>().transpose()).rowwise() + T.topRightCorner<2, 1>().transpose();
}

Pixels landmark_pixels(const TrainingFace& face, const std::vector<int>& ids) {
    Pixels P(kLandmarks, 2);
    for (int l = 0; l < kLandmarks; ++l) P.row(l) = face.pixels.row(ids[static_cast<std::size_t>(l)]);
    return P;
}

// ---- the landmark fit ----

struct FitProblem {
    const PcaSpace* geometry = nullptr;
    int modes = 0;
    std::vector<int> vertex;        // per observation: its model vertex
    Pixels observed;                // per observation: pixels
    std::vector<char> contour;      // per observation: may slide along the jaw
    const std::vector<std::vector<int>>* contour_candidates = nullptr;  // per observation
    std::vector<int> landmark;      // per observation: base landmark id
    std::optional<PinholeCamera> camera;
    double centre_x = 0, centre_y = 0;  // principal point for the orthographic camera
    double prior_weight = 1.0;
    int iterations = 6;
    bool solve_shape = true;
    Eigen::VectorXd fixed_coefficients;  // when !solve_shape
};

struct FitState {
    Eigen::VectorXd c;
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    Eigen::Vector3d t = Eigen::Vector3d::Zero();  // pinhole: camera frame translation (mm)
    double s = 1.0;                               // orthographic: pixels per mm
    Eigen::Vector2d d = Eigen::Vector2d::Zero();  // orthographic: image offset (pixels, y up)
    bool pinhole = false;
    double residual_px = 0.0;
};

Eigen::Vector3d model_point(const FitProblem& p, const Eigen::VectorXd& c, int vertex) {
    const PcaSpace& g = *p.geometry;
    Eigen::Vector3d x = row3(g.mean, vertex);
    if (c.size() > 0) x += g.basis.block(3 * vertex, 0, 3, c.size()) * c;
    return x;
}

Eigen::Vector2d project_state(const FitProblem& p, const FitState& s, const Eigen::Vector3d& X) {
    if (s.pinhole) return p.camera->project(s.R * X + s.t);
    const Eigen::Vector3d q = s.R * X;
    return {p.centre_x + s.s * q.x() + s.d.x(), p.centre_y - (s.s * q.y() + s.d.y())};
}

// Affine camera by linear least squares, then the nearest scaled rotation (as eos's
// estimate_orthographic_projection_linear does).
void fit_orthographic(const FitProblem& p, const std::vector<Eigen::Vector3d>& X, FitState& s) {
    const auto n = static_cast<Eigen::Index>(X.size());
    Eigen::MatrixXd A(n, 4);
    Eigen::MatrixXd b(n, 2);
    for (Eigen::Index i = 0; i < n; ++i) {
        A.row(i) << X[static_cast<std::size_t>(i)].transpose(), 1.0;
        b(i, 0) = p.observed(i, 0) - p.centre_x;
        b(i, 1) = -(p.observed(i, 1) - p.centre_y);
    }
    const Eigen::MatrixXd P = A.colPivHouseholderQr().solve(b);  // 4 x 2
    const Eigen::Matrix<double, 2, 3> M = P.topRows(3).transpose();
    const Eigen::JacobiSVD<Eigen::Matrix<double, 2, 3>> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Eigen::Matrix<double, 2, 3> R2 = svd.matrixU() * Eigen::Matrix<double, 2, 3>::Identity() * svd.matrixV().transpose();
    s.R.row(0) = R2.row(0);
    s.R.row(1) = R2.row(1);
    s.R.row(2) = R2.row(0).cross(R2.row(1));
    s.s = std::max(1e-6, 0.5 * (svd.singularValues()(0) + svd.singularValues()(1)));
    s.d = P.row(3).transpose();
    // The offset is refitted with the rotation fixed, so the projection is consistent with s R.
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    for (Eigen::Index i = 0; i < n; ++i) {
        const Eigen::Vector3d q = s.R * X[static_cast<std::size_t>(i)];
        sum += Eigen::Vector2d(b(i, 0) - s.s * q.x(), b(i, 1) - s.s * q.y());
    }
    s.d = sum / static_cast<double>(n);
}

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
    Eigen::Matrix3d m;
    m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
    return m;
}

// Gauss-Newton on the pinhole reprojection error over rotation (left increment) and translation.
void refine_pinhole(const FitProblem& p, const std::vector<Eigen::Vector3d>& X, FitState& s) {
    const PinholeCamera& cam = *p.camera;
    const auto n = static_cast<Eigen::Index>(X.size());
    for (int it = 0; it < 10; ++it) {
        Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
        Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
        for (Eigen::Index i = 0; i < n; ++i) {
            const Eigen::Vector3d q = s.R * X[static_cast<std::size_t>(i)];
            const Eigen::Vector3d pc = q + s.t;
            if (pc.z() > -1.0) continue;  // behind the camera: the orthographic start was poor
            const double iz = 1.0 / -pc.z();
            Eigen::Matrix<double, 2, 3> J_p;
            J_p << cam.focal_px * iz, 0, cam.focal_px * pc.x() * iz * iz, 0, -cam.focal_px * iz, -cam.focal_px * pc.y() * iz * iz;
            Eigen::Matrix<double, 3, 6> J_x;
            J_x.leftCols<3>() = -skew(q);
            J_x.rightCols<3>() = Eigen::Matrix3d::Identity();
            const Eigen::Matrix<double, 2, 6> J = J_p * J_x;
            const Eigen::Vector2d r = cam.project(pc) - p.observed.row(i).transpose();
            H += J.transpose() * J;
            g += J.transpose() * r;
        }
        H.diagonal().array() += 1e-6;
        const Eigen::Matrix<double, 6, 1> delta = -H.ldlt().solve(g);
        // Left increment of the rotation (q = R X turns by dR); the translation moves by its own step.
        const Eigen::Vector3d w = delta.head<3>();
        const Eigen::Matrix3d dR = w.norm() > 0 ? Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() : Eigen::Matrix3d::Identity();
        s.R = dR * s.R;
        s.t += delta.tail<3>();
        if (delta.norm() < 1e-8) break;
    }
}

void fit_pose(const FitProblem& p, const std::vector<Eigen::Vector3d>& X, FitState& s, bool first) {
    if (!p.camera) {
        fit_orthographic(p, X, s);
        return;
    }
    if (first || !s.pinhole) {
        fit_orthographic(p, X, s);
        Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
        for (const auto& x : X) centroid += x;
        centroid /= static_cast<double>(X.size());
        const double depth = p.camera->focal_px / s.s;
        const Eigen::Vector3d q = s.R * centroid;
        // Orthographic offsets were about the model origin with the principal point of the camera.
        s.t = Eigen::Vector3d(s.d.x() / s.s, s.d.y() / s.s, -depth - q.z());
        s.pinhole = true;
    }
    refine_pinhole(p, X, s);
}

// Regularised linear least squares for the coefficients with the camera fixed.
void fit_shape(const FitProblem& p, FitState& s) {
    const PcaSpace& g = *p.geometry;
    const int k = p.modes;
    const auto n = static_cast<Eigen::Index>(p.vertex.size());
    Eigen::MatrixXd A(2 * n, k);
    Eigen::VectorXd b(2 * n);
    for (Eigen::Index i = 0; i < n; ++i) {
        const int v = p.vertex[static_cast<std::size_t>(i)];
        const auto B = g.basis.block(3 * v, 0, 3, k);
        const Eigen::Vector3d m = row3(g.mean, v);
        const double u = p.observed(i, 0), w = p.observed(i, 1);
        Eigen::Vector3d gx, gy;
        double rx, ry, weight = 1.0;
        if (s.pinhole) {
            const PinholeCamera& cam = *p.camera;
            const Eigen::Vector3d pc = s.R * model_point(p, s.c, v) + s.t;
            weight = 1.0 / std::max(1.0, -pc.z());
            // f p.x + (u - cx) p.z = 0 and f p.y - (v - cy) p.z = 0, linear in the model point.
            gx = (cam.focal_px * s.R.row(0) + (u - cam.cx) * s.R.row(2)).transpose();
            rx = -(cam.focal_px * s.t.x() + (u - cam.cx) * s.t.z());
            gy = (cam.focal_px * s.R.row(1) - (w - cam.cy) * s.R.row(2)).transpose();
            ry = -(cam.focal_px * s.t.y() - (w - cam.cy) * s.t.z());
        } else {
            gx = s.s * s.R.row(0).transpose();
            rx = u - p.centre_x - s.d.x();
            gy = s.s * s.R.row(1).transpose();
            ry = -(w - p.centre_y) - s.d.y();
        }
        A.row(2 * i) = weight * (gx.transpose() * B);
        b(2 * i) = weight * (rx - gx.dot(m));
        A.row(2 * i + 1) = weight * (gy.transpose() * B);
        b(2 * i + 1) = weight * (ry - gy.dot(m));
    }
    Eigen::MatrixXd H = A.transpose() * A;
    for (int j = 0; j < k; ++j) H(j, j) += p.prior_weight / (g.stddev(j) * g.stddev(j));
    s.c = H.ldlt().solve(A.transpose() * b);
}

// Contour landmarks: the candidate vertex whose projection lies nearest the detected point (eos's
// contour correspondence, with candidates taken around the landmark on the mean face).
void update_contour(FitProblem& p, const FitState& s) {
    if (!p.contour_candidates) return;
    for (std::size_t i = 0; i < p.vertex.size(); ++i) {
        if (!p.contour[i]) continue;
        const auto& cands = (*p.contour_candidates)[static_cast<std::size_t>(p.landmark[i])];
        double best = std::numeric_limits<double>::infinity();
        for (int v : cands) {
            const Eigen::Vector2d q = project_state(p, s, model_point(p, s.c, v));
            const double d = (q - p.observed.row(static_cast<Eigen::Index>(i)).transpose()).squaredNorm();
            if (d < best) {
                best = d;
                p.vertex[i] = v;
            }
        }
    }
}

FitState run_fit(FitProblem& p) {
    FitState s;
    s.c = p.solve_shape ? Eigen::VectorXd::Zero(p.modes) : p.fixed_coefficients;
    auto points = [&] {
        std::vector<Eigen::Vector3d> X;
        X.reserve(p.vertex.size());
        for (int v : p.vertex) X.push_back(model_point(p, s.c, v));
        return X;
    };
    const int iterations = p.solve_shape ? p.iterations : 1;
    for (int it = 0; it < iterations; ++it) {
        fit_pose(p, points(), s, it == 0);
        update_contour(p, s);
        if (p.solve_shape) fit_shape(p, s);
    }
    fit_pose(p, points(), s, false);
    double sq = 0;
    const auto X = points();
    for (std::size_t i = 0; i < X.size(); ++i)
        sq += (project_state(p, s, X[i]) - p.observed.row(static_cast<Eigen::Index>(i)).transpose()).squaredNorm();
    s.residual_px = std::sqrt(sq / static_cast<double>(X.size()));
    return s;
}

// Candidate vertices for each outer-contour landmark: those within 20 mm of it on the mean face and
// not nearer the midline than it (the outline of a frontal face lies outward).
std::vector<std::vector<int>> contour_candidates(const PcaSpace& geometry, const std::vector<int>& landmark_vertices) {
    std::vector<std::vector<int>> out(kLandmarks);
    const int nv = static_cast<int>(geometry.dimension() / 3);
    const auto& outer = base_face().outer_loop;
    for (int l : outer) {
        const Eigen::Vector3d c = row3(geometry.mean, landmark_vertices[static_cast<std::size_t>(l)]);
        auto& list = out[static_cast<std::size_t>(l)];
        for (int v = 0; v < nv; ++v) {
            const Eigen::Vector3d x = row3(geometry.mean, v);
            if ((x - c).norm() < 20.0 && std::abs(x.x()) >= std::abs(c.x()) - 2.0) list.push_back(v);
        }
        if (list.empty()) list.push_back(landmark_vertices[static_cast<std::size_t>(l)]);
    }
    return out;
}

// Everything a fit of one photo's landmarks needs from the model.
FitProblem make_problem(const PcaSpace& geometry, const std::vector<int>& landmark_vertices, const Landmarks2D& lm,
                        const std::optional<PinholeCamera>& camera, double prior_weight, int modes, int iterations,
                        const std::vector<std::vector<int>>* candidates) {
    FitProblem p;
    p.geometry = &geometry;
    p.modes = modes;
    p.camera = camera;
    p.centre_x = camera ? camera->cx : 0.5 * (lm.image_width - 1);
    p.centre_y = camera ? camera->cy : 0.5 * (lm.image_height - 1);
    p.prior_weight = prior_weight;
    p.iterations = iterations;
    p.contour_candidates = candidates;
    std::vector<Eigen::Vector2d> obs;
    for (int l = 0; l < kLandmarks; ++l) {
        const auto k = static_cast<std::size_t>(l);
        if (!lm.visible[k]) continue;
        p.vertex.push_back(landmark_vertices[k]);
        p.landmark.push_back(l);
        p.contour.push_back(lm.contour[k]);
        obs.emplace_back(lm.points(l, 0), lm.points(l, 1));
    }
    p.observed.resize(static_cast<Eigen::Index>(obs.size()), 2);
    for (std::size_t i = 0; i < obs.size(); ++i) p.observed.row(static_cast<Eigen::Index>(i)) = obs[i].transpose();
    return p;
}

Positions posed_vertices(const Positions& V, const FitState& s) {
    if (s.pinhole) {
        Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
        T.linear() = s.R;
        T.translation() = s.t;
        return transformed(T, V);
    }
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = s.R;
    return transformed(T, V);
}

// Mean per-vertex distance after rigid alignment of `estimate` onto `truth`, on every 4th vertex
// (validation only compares candidates; the subsample keeps training within its time budget).
double aligned_error(const Positions& estimate, const Positions& truth) {
    const Eigen::Index n = (estimate.rows() + 3) / 4;
    Positions a(n, 3), b(n, 3);
    for (Eigen::Index i = 0; i < n; ++i) a.row(i) = estimate.row(4 * i), b.row(i) = truth.row(4 * i);
    const Eigen::Isometry3d T = rigid_fit(a, b);
    return (transformed(T, a) - b).rowwise().norm().mean();
}

// ---- texture normalisation ----

struct TextureFrame {
    Pixels reference;
    std::vector<int> pixels, triangle;
    Pixels bary;
};

TextureFrame make_texture_frame(const Pixels& mean_shape, int size) {
    TextureFrame f;
    const Eigen::RowVector2d lo = mean_shape.colwise().minCoeff(), hi = mean_shape.colwise().maxCoeff();
    const double margin = 1.5;
    const double scale = (size - 1 - 2 * margin) / std::max(hi.x() - lo.x(), hi.y() - lo.y());
    f.reference = ((mean_shape.rowwise() - lo) * scale).array() + margin;
    const Triangles& T = base_face().triangles;
    std::vector<Eigen::Vector2d> bary;
    for (int r = 0; r < size; ++r)
        for (int c = 0; c < size; ++c) {
            const Eigen::Vector2d q(c, r);
            for (Eigen::Index t = 0; t < T.rows(); ++t) {
                const Eigen::Vector2d a = f.reference.row(T(t, 0)), b = f.reference.row(T(t, 1)), d = f.reference.row(T(t, 2));
                Eigen::Matrix2d M;
                M << b - a, d - a;
                if (std::abs(M.determinant()) < 1e-9) continue;
                const Eigen::Vector2d w = M.inverse() * (q - a);
                if (w.x() >= -1e-9 && w.y() >= -1e-9 && w.x() + w.y() <= 1 + 1e-9) {
                    f.pixels.push_back(r * size + c);
                    f.triangle.push_back(static_cast<int>(t));
                    bary.push_back(w);
                    break;
                }
            }
        }
    f.bary.resize(static_cast<Eigen::Index>(bary.size()), 2);
    for (std::size_t i = 0; i < bary.size(); ++i) f.bary.row(static_cast<Eigen::Index>(i)) = bary[i].transpose();
    return f;
}

Eigen::VectorXd warp_texture(const std::vector<int>& mask_pixels, const std::vector<int>& mask_triangle, const Pixels& bary, int size,
                             const ColourImage& photo, const Pixels& landmarks) {
    // The piecewise-affine map from the reference shape to the photo, as a remap table: each mask pixel
    // takes the photo at the same barycentric position in the photo's triangle (affine per triangle).
    cv::Mat map_x(size, size, CV_32F, cv::Scalar(-1)), map_y(size, size, CV_32F, cv::Scalar(-1));
    const Triangles& T = base_face().triangles;
    for (std::size_t i = 0; i < mask_pixels.size(); ++i) {
        const int t = mask_triangle[i];
        const Eigen::Index ii = static_cast<Eigen::Index>(i);
        const Eigen::Vector2d q = (1 - bary(ii, 0) - bary(ii, 1)) * landmarks.row(T(t, 0)).transpose() +
                                  bary(ii, 0) * landmarks.row(T(t, 1)).transpose() + bary(ii, 1) * landmarks.row(T(t, 2)).transpose();
        map_x.at<float>(mask_pixels[i] / size, mask_pixels[i] % size) = static_cast<float>(q.x());
        map_y.at<float>(mask_pixels[i] / size, mask_pixels[i] % size) = static_cast<float>(q.y());
    }
    const cv::Mat src(photo.height, photo.width, CV_8UC3, const_cast<std::uint8_t*>(photo.rgb.data()));
    cv::Mat warped;
    cv::remap(src, warped, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    Eigen::VectorXd out(3 * static_cast<Eigen::Index>(mask_pixels.size()));
    for (std::size_t i = 0; i < mask_pixels.size(); ++i) {
        const cv::Vec3b px = warped.at<cv::Vec3b>(mask_pixels[i] / size, mask_pixels[i] % size);
        for (int k = 0; k < 3; ++k) out(3 * static_cast<Eigen::Index>(i) + k) = px[k] / 255.0;
    }
    return out;
}

Eigen::VectorXd shape_features(const Pixels& reference, const Eigen::VectorXd& stddev, const Pixels& landmarks) {
    const Pixels aligned = apply_2d(similarity_2d(landmarks, reference), landmarks);
    Eigen::VectorXd f(2 * kLandmarks);
    for (int l = 0; l < kLandmarks; ++l)
        for (int k = 0; k < 2; ++k) f(2 * l + k) = (aligned(l, k) - reference(l, k)) / std::max(1e-6, stddev(2 * l + k));
    return f;
}

// Features of the regression for one face: whitened texture coefficients [+ whitened 2D shape] + 1.
Eigen::VectorXd regression_features(const PcaSpace& texture, const Eigen::VectorXd& tex, bool with_shape, const Eigen::VectorXd& shape) {
    const Eigen::VectorXd tc = texture.project(tex).cwiseQuotient(texture.stddev);
    Eigen::VectorXd f(tc.size() + (with_shape ? shape.size() : 0) + 1);
    f.head(tc.size()) = tc;
    if (with_shape) f.segment(tc.size(), shape.size()) = shape;
    f(f.size() - 1) = 1.0;
    return f;
}

// Ridge regression Y ~ X W (no penalty on the last column, the intercept).
Eigen::MatrixXd ridge(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y, double lambda) {
    Eigen::MatrixXd H = X.transpose() * X;
    for (Eigen::Index j = 0; j + 1 < H.rows(); ++j) H(j, j) += lambda;
    H(H.rows() - 1, H.rows() - 1) += 1e-9;
    return H.ldlt().solve(X.transpose() * Y);
}

// Folds of subject ids (round robin over a seeded shuffle).
std::vector<int> subject_folds(const std::vector<std::string>& subjects, int folds, std::uint64_t seed, int& used_folds) {
    std::vector<std::string> distinct;
    for (const auto& s : subjects)
        if (std::find(distinct.begin(), distinct.end(), s) == distinct.end()) distinct.push_back(s);
    std::mt19937_64 rng(seed);
    std::shuffle(distinct.begin(), distinct.end(), rng);
    used_folds = std::min<int>(folds, static_cast<int>(distinct.size()));
    std::map<std::string, int> fold_of;
    for (std::size_t i = 0; i < distinct.size(); ++i) fold_of[distinct[i]] = static_cast<int>(i) % used_folds;
    std::vector<int> out;
    for (const auto& s : subjects) out.push_back(fold_of[s]);
    return out;
}

}  // namespace

Positions ReconstructionModel::mean_shape() const { return to_positions(geometry.mean); }
Positions ReconstructionModel::shape(const Eigen::VectorXd& coefficients) const { return to_positions(geometry.reconstruct(coefficients)); }

ReconstructionModel train_reconstruction_model(const std::vector<TrainingFace>& faces, const Triangles& F,
                                               const ReconstructionTrainingOptions& o) {
    if (faces.size() < 2) throw_error(ErrorCode::kInvalidArgument, "training needs at least two faces, got " + std::to_string(faces.size()));
    if (o.texture_size < 16 || o.texture_size > 256) throw_error(ErrorCode::kInvalidArgument, "texture size must be 16..256");
    const Eigen::Index nv = faces.front().V.rows();
    for (const auto& f : faces) {
        if (f.V.rows() != nv || nv < kLandmarks || f.pixels.rows() != nv)
            throw_error(ErrorCode::kInvalidArgument, "training face " + f.subject + "/" + f.pose + ": vertex or pixel count differs");
        if (f.photo.width < 32 || f.photo.height < 32 || f.photo.rgb.size() != static_cast<std::size_t>(f.photo.width) * f.photo.height * 3)
            throw_error(ErrorCode::kInvalidArgument, "training face " + f.subject + "/" + f.pose + ": no usable colour image");
        if (f.landmarks.rows() != 0 && f.landmarks.rows() != kLandmarks)
            throw_error(ErrorCode::kInvalidArgument, "training face " + f.subject + "/" + f.pose + ": landmarks must be 48 x 3");
    }
    const auto N = static_cast<Eigen::Index>(faces.size());
    if (o.geometry_modes > N - 1 || o.texture_modes > N - 1)
        throw_error(ErrorCode::kInvalidArgument, "a model of " + std::to_string(N) + " faces supports at most " + std::to_string(N - 1) +
                                                     " modes; " + std::to_string(std::max(o.geometry_modes, o.texture_modes)) + " requested");
    ReconstructionModel m;
    for (const auto& f : faces)
        if (std::find(m.training_subjects.begin(), m.training_subjects.end(), f.subject) == m.training_subjects.end())
            m.training_subjects.push_back(f.subject);
    if (m.training_subjects.size() < 2) throw_error(ErrorCode::kInvalidArgument, "training needs faces of at least two subjects");
    m.training_faces = static_cast<int>(N);
    m.texture_size = o.texture_size;
    m.regression_uses_shape = o.regression_uses_shape;

    // Landmark vertices: the vertex nearest each scan landmark, summed over the faces.
    m.landmark_vertices.resize(kLandmarks);
    std::iota(m.landmark_vertices.begin(), m.landmark_vertices.end(), 0);
    {
        Eigen::MatrixXd cost = Eigen::MatrixXd::Zero(kLandmarks, nv);
        bool any = false;
        for (const auto& f : faces) {
            if (f.landmarks.rows() != kLandmarks) continue;
            any = true;
            for (int l = 0; l < kLandmarks; ++l) cost.row(l) += (f.V.rowwise() - f.landmarks.row(l)).rowwise().norm().transpose();
        }
        if (any)
            for (int l = 0; l < kLandmarks; ++l) cost.row(l).minCoeff(&m.landmark_vertices[static_cast<std::size_t>(l)]);
    }

    // Generalised Procrustes (rigid): every face onto the running mean, centred at the origin.
    std::vector<Positions> aligned(faces.size());
    Positions ref = faces.front().V.rowwise() - faces.front().V.colwise().mean();
    for (int round = 0; round < 3; ++round) {
        Positions sum = Positions::Zero(nv, 3);
        for (std::size_t i = 0; i < faces.size(); ++i) {
            aligned[i] = transformed(rigid_fit(faces[i].V, ref), faces[i].V);
            sum += aligned[i];
        }
        ref = sum / static_cast<double>(N);
        ref = ref.rowwise() - ref.colwise().mean();
    }
    Eigen::MatrixXd G(N, 3 * nv);
    for (Eigen::Index i = 0; i < N; ++i) G.row(i) = to_flat(aligned[static_cast<std::size_t>(i)]).transpose();

    // The training images' camera, where they share a size (fitted on a sparse subset of vertices).
    {
        bool same = true;
        for (const auto& f : faces) same = same && f.photo.width == faces.front().photo.width && f.photo.height == faces.front().photo.height;
        bool in_front = true;
        for (const auto& f : faces) in_front = in_front && (f.V.col(2).array() < 0).all();
        if (same && in_front) {
            const Eigen::Index step = 97;
            const Eigen::Index per = (nv + step - 1) / step;
            Positions P(per * N, 3);
            Pixels Q(per * N, 2);
            Eigen::Index r = 0;
            for (const auto& f : faces)
                for (Eigen::Index v = 0; v < nv; v += step, ++r) {
                    P.row(r) = f.V.row(v);
                    Q.row(r) = f.pixels.row(v);
                }
            m.camera = fit_pinhole(P.topRows(r), Q.topRows(r), faces.front().photo.width, faces.front().photo.height);
        }
    }

    // Texture frame: the mean of the similarity-aligned 2D landmark shapes.
    std::vector<Pixels> shapes2d;
    for (const auto& f : faces) shapes2d.push_back(landmark_pixels(f, m.landmark_vertices));
    Pixels mean2d = shapes2d.front();
    for (int round = 0; round < 3; ++round) {
        Pixels sum = Pixels::Zero(kLandmarks, 2);
        for (const auto& s : shapes2d) sum += apply_2d(similarity_2d(s, mean2d), s);
        mean2d = sum / static_cast<double>(N);
    }
    const TextureFrame frame = make_texture_frame(mean2d, o.texture_size);
    m.reference_shape = frame.reference;
    m.mask_pixels = frame.pixels;
    m.mask_triangle = frame.triangle;
    m.mask_barycentric = frame.bary;
    Eigen::MatrixXd Tx(N, 3 * static_cast<Eigen::Index>(frame.pixels.size()));
    Eigen::MatrixXd S(N, 2 * kLandmarks);
    for (Eigen::Index i = 0; i < N; ++i) {
        const auto k = static_cast<std::size_t>(i);
        Tx.row(i) = warp_texture(m.mask_pixels, m.mask_triangle, m.mask_barycentric, m.texture_size, faces[k].photo, shapes2d[k]).transpose();
        const Pixels a = apply_2d(similarity_2d(shapes2d[k], m.reference_shape), shapes2d[k]);
        for (int l = 0; l < kLandmarks; ++l) S(i, 2 * l) = a(l, 0) - m.reference_shape(l, 0), S(i, 2 * l + 1) = a(l, 1) - m.reference_shape(l, 1);
    }
    m.shape_stddev = (S.array().square().colwise().sum() / static_cast<double>(N)).sqrt().transpose();
    m.shape_stddev = m.shape_stddev.cwiseMax(1e-3);

    // Mean colour per vertex (the scanned vertices are the ones the camera saw).
    m.mean_colour = Eigen::MatrixXd::Zero(nv, 3);
    for (const auto& f : faces)
        for (Eigen::Index v = 0; v < nv; ++v) m.mean_colour.row(v) += sample(f.photo, f.pixels(v, 0), f.pixels(v, 1)).transpose();
    m.mean_colour /= static_cast<double>(N);
    m.F = F;
    if (F.rows() > 0 && (F.minCoeff() < 0 || F.maxCoeff() >= nv))
        throw_error(ErrorCode::kInvalidArgument, "training: a triangle names a vertex outside the faces");

    // Cross-validation over subjects for the prior weight (landmark fit) and the ridge (regression).
    std::vector<std::string> subject_of;
    for (const auto& f : faces) subject_of.push_back(f.subject);
    int folds = 0;
    const auto fold = subject_folds(subject_of, o.folds, o.seed, folds);
    std::vector<double> prior_error(o.prior_candidates.size(), 0.0), ridge_error(o.ridge_candidates.size(), 0.0);
    std::mt19937_64 rng(o.seed ^ 0x9E3779B97F4A7C15ull);
    std::normal_distribution<double> noise(0.0, o.validation_click_px);
    for (int k = 0; k < folds; ++k) {
        std::vector<Eigen::Index> train, test;
        for (Eigen::Index i = 0; i < N; ++i) (fold[static_cast<std::size_t>(i)] == k ? test : train).push_back(i);
        if (train.size() < 2 || test.empty()) continue;
        const auto nt = static_cast<Eigen::Index>(train.size());
        Eigen::MatrixXd Gt(nt, G.cols()), Tt(nt, Tx.cols()), St(nt, S.cols());
        for (Eigen::Index j = 0; j < nt; ++j) Gt.row(j) = G.row(train[static_cast<std::size_t>(j)]), Tt.row(j) = Tx.row(train[static_cast<std::size_t>(j)]),
                                              St.row(j) = S.row(train[static_cast<std::size_t>(j)]);
        const int gm = o.geometry_modes > 0 ? std::min<int>(o.geometry_modes, static_cast<int>(nt - 1)) : 0;
        const int tm = o.texture_modes > 0 ? std::min<int>(o.texture_modes, static_cast<int>(nt - 1)) : 0;
        const PcaSpace gp = fit_pca(Gt, gm), tp = fit_pca(Tt, tm);
        const Eigen::VectorXd sstd = ((St.array().square().colwise().sum() / static_cast<double>(nt)).sqrt().transpose()).cwiseMax(1e-3);
        // Regression features/targets on the fold's training faces.
        Eigen::MatrixXd X(nt, 0), Y(nt, gp.modes());
        for (Eigen::Index j = 0; j < nt; ++j) {
            const auto i = train[static_cast<std::size_t>(j)];
            const Eigen::VectorXd shp = shape_features(m.reference_shape, sstd, shapes2d[static_cast<std::size_t>(i)]);
            const Eigen::VectorXd f = regression_features(tp, Tx.row(i).transpose(), o.regression_uses_shape, shp);
            if (X.cols() == 0) X.resize(nt, f.size());
            X.row(j) = f.transpose();
            Y.row(j) = gp.project(G.row(i).transpose()).cwiseQuotient(gp.stddev).transpose();
        }
        const auto cands = contour_candidates(gp, m.landmark_vertices);
        (void)cands;
        // At most 6 held-out faces per fold keep the landmark-fit validation quick (30 fits per
        // candidate weight over the 5 folds).
        const std::size_t stride = std::max<std::size_t>(1, (test.size() + 5) / 6);
        for (std::size_t ti = 0; ti < test.size(); ++ti) {
            const auto i = test[ti];
            const Positions truth = aligned[static_cast<std::size_t>(i)];
            const Eigen::VectorXd shp = shape_features(m.reference_shape, sstd, shapes2d[static_cast<std::size_t>(i)]);
            const Eigen::VectorXd f = regression_features(tp, Tx.row(i).transpose(), o.regression_uses_shape, shp);
            for (std::size_t r = 0; r < o.ridge_candidates.size(); ++r) {
                const Eigen::MatrixXd W = ridge(X, Y, o.ridge_candidates[r]);
                const Eigen::VectorXd c = (W.transpose() * f).cwiseProduct(gp.stddev);
                ridge_error[r] += aligned_error(to_positions(gp.reconstruct(c)), truth);
            }
            if (ti % stride != 0) continue;
            Landmarks2D lm;
            lm.image_width = faces[static_cast<std::size_t>(i)].photo.width;
            lm.image_height = faces[static_cast<std::size_t>(i)].photo.height;
            for (int l = 0; l < kLandmarks; ++l) {
                lm.points.row(l) = faces[static_cast<std::size_t>(i)].pixels.row(m.landmark_vertices[static_cast<std::size_t>(l)]);
                lm.points(l, 0) += noise(rng);
                lm.points(l, 1) += noise(rng);
                lm.visible[static_cast<std::size_t>(l)] = 1;
            }
            for (std::size_t r = 0; r < o.prior_candidates.size(); ++r) {
                FitProblem p = make_problem(gp, m.landmark_vertices, lm, m.camera, o.prior_candidates[r], gp.modes(), 6, nullptr);
                const FitState s = run_fit(p);
                prior_error[r] += aligned_error(to_positions(gp.reconstruct(s.c)), truth);
            }
        }
    }
    m.prior_weight = o.prior_candidates.empty() ? 1.0 : o.prior_candidates[static_cast<std::size_t>(
                                                            std::min_element(prior_error.begin(), prior_error.end()) - prior_error.begin())];
    m.regression_ridge = o.ridge_candidates.empty() ? 1.0 : o.ridge_candidates[static_cast<std::size_t>(
                                                              std::min_element(ridge_error.begin(), ridge_error.end()) - ridge_error.begin())];

    // The final spaces and regression on every face.
    m.geometry = fit_pca(G, o.geometry_modes);
    m.texture = fit_pca(Tx, o.texture_modes);
    Eigen::MatrixXd X, Y(N, m.geometry.modes());
    for (Eigen::Index i = 0; i < N; ++i) {
        const Eigen::VectorXd shp = shape_features(m.reference_shape, m.shape_stddev, shapes2d[static_cast<std::size_t>(i)]);
        const Eigen::VectorXd f = regression_features(m.texture, Tx.row(i).transpose(), m.regression_uses_shape, shp);
        if (X.size() == 0) X.resize(N, f.size());
        X.row(i) = f.transpose();
        Y.row(i) = m.geometry.project(G.row(i).transpose()).cwiseQuotient(m.geometry.stddev).transpose();
    }
    m.regression = ridge(X, Y, m.regression_ridge).transpose();  // geometry modes x features
    return m;
}

Eigen::VectorXd normalised_texture(const ReconstructionModel& model, const ColourImage& photo, const Pixels& landmarks) {
    if (landmarks.rows() != kLandmarks) throw_error(ErrorCode::kInvalidArgument, "normalised_texture: needs 48 landmarks");
    return warp_texture(model.mask_pixels, model.mask_triangle, model.mask_barycentric, model.texture_size, photo, landmarks);
}

std::string method_name(ReconstructionMethod method) { return method == ReconstructionMethod::kTexturePca ? "texture-pca" : "landmark-fit"; }

std::optional<ReconstructionMethod> parse_method(const std::string& name) {
    if (name == "texture-pca") return ReconstructionMethod::kTexturePca;
    if (name == "landmark-fit") return ReconstructionMethod::kLandmarkFit;
    return std::nullopt;
}

namespace {

// Projects the photo onto the posed mesh: visible vertices (facing the camera, first along their line
// of sight) take the photo's colour and uv; the others the model's mean colour, from a band of texels
// appended below the photo so one texture serves the exported mesh.
void texture_mesh(const ReconstructionModel& model, const ColourImage& photo, const FitProblem& p, const FitState& s, Reconstruction& out) {
    const Positions& V = out.mesh.V;  // camera frame (pinhole) or rotated model frame (orthographic)
    const Eigen::Index nv = V.rows();
    const Positions N = vertex_normals(V, out.mesh.F);
    const SurfaceQuery query(V, out.mesh.F);
    std::vector<char> seen(static_cast<std::size_t>(nv), 0);
    Pixels px(nv, 2);
    for (Eigen::Index i = 0; i < nv; ++i) {
        const Eigen::Vector3d x = V.row(i).transpose();
        Eigen::Vector3d to_camera;
        double reach = 1e4;
        if (s.pinhole) {
            px.row(i) = p.camera->project(x).transpose();
            reach = x.norm();
            to_camera = -x / reach;
        } else {
            px(i, 0) = p.centre_x + s.s * x.x() + s.d.x();
            px(i, 1) = p.centre_y - (s.s * x.y() + s.d.y());
            to_camera = Eigen::Vector3d::UnitZ();
        }
        const bool inside = px(i, 0) >= 0 && px(i, 1) >= 0 && px(i, 0) <= photo.width - 1 && px(i, 1) <= photo.height - 1;
        if (!inside || N.row(i).dot(to_camera) <= 0.05) continue;
        const auto hit = query.first_hit(x + 0.3 * to_camera, to_camera, 0.0, reach);
        seen[static_cast<std::size_t>(i)] = hit ? 0 : 1;
    }
    const int hidden = static_cast<int>(std::count(seen.begin(), seen.end(), 0));
    const int band = (hidden + photo.width - 1) / photo.width;
    out.texture = photo;
    out.texture.height = photo.height + band;
    out.texture.rgb.resize(static_cast<std::size_t>(out.texture.width) * out.texture.height * 3, 0);
    out.mesh.colours.resize(nv, 3);
    out.mesh.uv.resize(nv, 2);
    int next = 0;
    for (Eigen::Index i = 0; i < nv; ++i) {
        double x = 0, y = 0;
        Eigen::Vector3d c;
        if (seen[static_cast<std::size_t>(i)]) {
            x = px(i, 0), y = px(i, 1);
            c = sample(photo, x, y);
        } else {
            x = next % photo.width;
            y = photo.height + next / photo.width;
            ++next;
            c = model.mean_colour.row(i).transpose();
            const std::size_t o = (static_cast<std::size_t>(y) * static_cast<std::size_t>(out.texture.width) + static_cast<std::size_t>(x)) * 3;
            for (int k = 0; k < 3; ++k) out.texture.rgb[o + static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(std::clamp(std::lround(c(k)), 0L, 255L));
        }
        for (int k = 0; k < 3; ++k) out.mesh.colours(i, k) = static_cast<std::uint8_t>(std::clamp(std::lround(c(k)), 0L, 255L));
        out.mesh.uv(i, 0) = (x + 0.5) / out.texture.width;
        out.mesh.uv(i, 1) = 1.0 - (y + 0.5) / out.texture.height;
    }
    out.visible_vertices = static_cast<int>(nv) - hidden;
}

}  // namespace

Reconstruction reconstruct_face(const ReconstructionModel& model, const ColourImage& photo, const Landmarks2D& landmarks,
                                const ReconstructionOptions& options) {
    if (photo.width < 32 || photo.height < 32 || photo.rgb.size() != static_cast<std::size_t>(photo.width) * photo.height * 3)
        throw_error(ErrorCode::kInvalidArgument, "the photo is " + std::to_string(photo.width) + " x " + std::to_string(photo.height) +
                                                     " pixels; at least 32 x 32 is needed");
    if (landmarks.image_width != photo.width || landmarks.image_height != photo.height)
        throw_error(ErrorCode::kInvalidArgument, "the landmarks were placed on a " + std::to_string(landmarks.image_width) + " x " +
                                                     std::to_string(landmarks.image_height) + " image, the photo is " +
                                                     std::to_string(photo.width) + " x " + std::to_string(photo.height));
    if (landmarks.visible_count() < 6)
        throw_error(ErrorCode::kInvalidArgument, "only " + std::to_string(landmarks.visible_count()) + " landmarks are visible; at least 6 are needed");
    const int modes = options.modes > 0 ? options.modes : model.geometry.modes();
    if (modes > model.geometry.modes())
        throw_error(ErrorCode::kInvalidArgument, std::to_string(modes) + " modes requested; the model has " + std::to_string(model.geometry.modes()));
    std::optional<PinholeCamera> camera = options.camera;
    if (!camera && model.camera && model.camera->width == photo.width && model.camera->height == photo.height) camera = model.camera;
    if (options.orthographic_only) camera.reset();
    const double prior = options.prior_weight.value_or(model.prior_weight);
    const auto candidates = contour_candidates(model.geometry, model.landmark_vertices);

    Reconstruction out;
    out.method = options.method;
    FitProblem p = make_problem(model.geometry, model.landmark_vertices, landmarks, camera, prior, modes, options.iterations, &candidates);
    FitState s;
    if (options.method == ReconstructionMethod::kLandmarkFit) {
        s = run_fit(p);
    } else {
        // The texture method needs all 48 landmarks to normalise the texture; those not given are
        // predicted by a landmark fit and projected.
        Pixels all = landmarks.points;
        if (landmarks.visible_count() < kLandmarks) {
            FitProblem q = p;
            const FitState fs = run_fit(q);
            for (int l = 0; l < kLandmarks; ++l)
                if (!landmarks.visible[static_cast<std::size_t>(l)])
                    all.row(l) = project_state(q, fs, model_point(q, fs.c, model.landmark_vertices[static_cast<std::size_t>(l)])).transpose();
        }
        const Eigen::VectorXd tex = normalised_texture(model, photo, all);
        const Eigen::VectorXd shp = shape_features(model.reference_shape, model.shape_stddev, all);
        const Eigen::VectorXd f = regression_features(model.texture, tex, model.regression_uses_shape, shp);
        const Eigen::VectorXd c = (model.regression * f).cwiseProduct(model.geometry.stddev);
        p.solve_shape = false;
        p.fixed_coefficients = c.head(modes);
        s = run_fit(p);
    }
    out.coefficients = s.c;
    out.pinhole = s.pinhole;
    out.scale = s.s;
    out.pose.linear() = s.R;
    out.pose.translation() = s.pinhole ? s.t : Eigen::Vector3d::Zero();
    out.residual_px = s.residual_px;
    out.landmarks_used = static_cast<int>(p.vertex.size());
    out.mesh.F = model.F;
    out.mesh.V = posed_vertices(model.shape(s.c), s);
    if (options.texture && out.mesh.F.rows() > 0) texture_mesh(model, photo, p, s, out);
    return out;
}

// ---- serialisation ----

namespace {

constexpr char kMagic[4] = {'F', 'S', 'R', 'M'};

using blob::Reader;
using blob::Writer;
using blob::read_pca;
using blob::write_pca;

}  // namespace

std::string serialise_model(const ReconstructionModel& m) {
    Writer w;
    w.out.append(kMagic, 4);
    w.pod<std::uint32_t>(ReconstructionModel::kFormatVersion);
    w.pod<std::uint32_t>(static_cast<std::uint32_t>(m.training_subjects.size()));
    for (const auto& s : m.training_subjects) w.str(s);
    w.pod<std::int32_t>(m.training_faces);
    w.mat(m.F);
    w.ints(m.landmark_vertices);
    write_pca(w, m.geometry);
    write_pca(w, m.texture);
    w.mat(m.regression);
    w.pod<std::uint8_t>(m.regression_uses_shape ? 1 : 0);
    w.pod(m.regression_ridge);
    w.pod(m.prior_weight);
    w.pod<std::int32_t>(m.texture_size);
    w.mat(m.reference_shape);
    w.mat(m.shape_stddev);
    w.ints(m.mask_pixels);
    w.ints(m.mask_triangle);
    w.mat(m.mask_barycentric);
    w.mat(m.mean_colour);
    w.pod<std::uint8_t>(m.camera ? 1 : 0);
    if (m.camera) {
        w.pod<std::int32_t>(m.camera->width);
        w.pod<std::int32_t>(m.camera->height);
        w.pod(m.camera->focal_px);
        w.pod(m.camera->cx);
        w.pod(m.camera->cy);
    }
    return w.out;
}

ReconstructionModel deserialise_model(const std::string& blob) {
    if (blob.size() < 8 || std::memcmp(blob.data(), kMagic, 4) != 0)
        throw_error(ErrorCode::kCorrupt, "reconstruction model: not a FaceStation reconstruction model");
    Reader r{blob, 4, "reconstruction model"};
    const auto version = r.pod<std::uint32_t>();
    if (version != ReconstructionModel::kFormatVersion)
        throw_error(ErrorCode::kCorrupt, "reconstruction model: format version " + std::to_string(version) + ", this build reads " +
                                             std::to_string(ReconstructionModel::kFormatVersion));
    ReconstructionModel m;
    const auto ns = r.pod<std::uint32_t>();
    if (ns > blob.size()) r.bad();
    for (std::uint32_t i = 0; i < ns; ++i) m.training_subjects.push_back(r.str());
    m.training_faces = r.pod<std::int32_t>();
    r.mat(m.F);
    m.landmark_vertices = r.ints();
    read_pca(r, m.geometry);
    read_pca(r, m.texture);
    r.mat(m.regression);
    m.regression_uses_shape = r.pod<std::uint8_t>() != 0;
    m.regression_ridge = r.pod<double>();
    m.prior_weight = r.pod<double>();
    m.texture_size = r.pod<std::int32_t>();
    r.mat(m.reference_shape);
    r.mat(m.shape_stddev);
    m.mask_pixels = r.ints();
    m.mask_triangle = r.ints();
    r.mat(m.mask_barycentric);
    r.mat(m.mean_colour);
    if (r.pod<std::uint8_t>()) {
        PinholeCamera c;
        c.width = r.pod<std::int32_t>();
        c.height = r.pod<std::int32_t>();
        c.focal_px = r.pod<double>();
        c.cx = r.pod<double>();
        c.cy = r.pod<double>();
        m.camera = c;
    }
    if (r.at != blob.size()) r.bad();
    const auto nv = m.geometry.dimension() / 3;
    if (m.landmark_vertices.size() != static_cast<std::size_t>(kLandmarks) || m.mean_colour.rows() != nv ||
        m.geometry.basis.rows() != m.geometry.dimension() || m.mask_pixels.size() != m.mask_triangle.size())
        throw_error(ErrorCode::kCorrupt, "reconstruction model: inconsistent sizes");
    for (int v : m.landmark_vertices)
        if (v < 0 || v >= nv) throw_error(ErrorCode::kCorrupt, "reconstruction model: landmark vertex out of range");
    return m;
}

}  // namespace facestation::processing
