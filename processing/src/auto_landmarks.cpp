// Automatic landmarks (auto_landmarks.h): the catalogue-trained model fitted to a raw scan by
// alternating robust point-to-plane rigid steps and regularised linear coefficient solves, seeded by
// the scan's nose tip and dlib's points on the colour image, with a confidence per landmark.
#include "facestation/processing/auto_landmarks.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include <Eigen/SparseCholesky>
#include <opencv2/imgproc.hpp>

#include "facestation/core/error.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/face_landmarks_2d.h"
#include "facestation/processing/rigid_alignment.h"
#include "facestation/processing/surface_query.h"

namespace facestation::processing {

namespace {

constexpr int kLandmarks = BaseFace::kLandmarkCount;

std::string format_mm(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.1f", v);
    return buf;
}

double tukey(double u) {
    if (std::abs(u) >= 1.0) return 0.0;
    const double a = 1.0 - u * u;
    return a * a;
}

// One model point paired with the scan.
struct Pair {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();  // closest scan point
    Eigen::Vector3d n = Eigen::Vector3d::Zero();  // its triangle's normal
    double r = 0.0;                               // signed point-to-plane residual
    double w = 0.0;                               // robust weight (0: no pair)
    bool found = false;                           // a pair on the scan's surface (not its edge, not a far sheet)
};

// Pairs every point of Y (model surface in the scan frame, normals N) with the scan. A closest point
// off to the side of the point (not along the normal) lies on the scan's edge: a hole, not a match.
std::vector<Pair> pair_up(const SurfaceQuery& scan, const Positions& Y, const Positions& N, double max_pair_mm, double cutoff_mm) {
    std::vector<Pair> pairs(static_cast<std::size_t>(Y.rows()));
    for (Eigen::Index i = 0; i < Y.rows(); ++i) {
        Pair& q = pairs[static_cast<std::size_t>(i)];
        const Eigen::Vector3d y = Y.row(i).transpose();
        const auto hit = scan.closest_point(y, max_pair_mm);
        if (!hit) continue;
        const Eigen::Vector3d d = y - hit->point;
        const double r = hit->normal.dot(d);
        const double tangential = (d - r * hit->normal).norm();
        if (tangential > 1.0 + 0.1 * std::abs(r)) continue;
        if (hit->normal.dot(N.row(i).transpose()) < 0.5) continue;  // more than 60 degrees apart: another sheet
        q.p = hit->point;
        q.n = hit->normal;
        q.r = r;
        q.found = true;
        q.w = tukey(r / cutoff_mm);
    }
    return pairs;
}

// The scan's nose tip: the point nearest the scanner (largest z; the scanner looks along -z), taken as
// the centroid of the nearest few so that one noisy sample does not decide it.
Eigen::Vector3d nose_tip_of(const Positions& V) {
    const Eigen::Index n = V.rows();
    const Eigen::Index k = std::clamp<Eigen::Index>(n / 1000, 1, 20);
    std::vector<Eigen::Index> ids(static_cast<std::size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) ids[static_cast<std::size_t>(i)] = i;
    std::partial_sort(ids.begin(), ids.begin() + k, ids.end(), [&](Eigen::Index a, Eigen::Index b) { return V(a, 2) > V(b, 2); });
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (Eigen::Index j = 0; j < k; ++j) c += V.row(ids[static_cast<std::size_t>(j)]).transpose();
    return c / static_cast<double>(k);
}

// A half-size copy (2 x 2 box filter): dlib's HOG detector costs in proportion to the pixels and finds
// a face of 120 pixels as well as one of 240.
ColourImage half_size(const ColourImage& in) {
    ColourImage out;
    out.width = in.width / 2;
    out.height = in.height / 2;
    out.rgb.resize(static_cast<std::size_t>(out.width) * static_cast<std::size_t>(out.height) * 3);
    for (int r = 0; r < out.height; ++r)
        for (int c = 0; c < out.width; ++c)
            for (int ch = 0; ch < 3; ++ch) {
                auto at = [&](int rr, int cc) {
                    return static_cast<int>(in.rgb[(static_cast<std::size_t>(rr) * static_cast<std::size_t>(in.width) + static_cast<std::size_t>(cc)) * 3 +
                                                   static_cast<std::size_t>(ch)]);
                };
                const int s = at(2 * r, 2 * c) + at(2 * r + 1, 2 * c) + at(2 * r, 2 * c + 1) + at(2 * r + 1, 2 * c + 1);
                out.rgb[(static_cast<std::size_t>(r) * static_cast<std::size_t>(out.width) + static_cast<std::size_t>(c)) * 3 +
                        static_cast<std::size_t>(ch)] = static_cast<std::uint8_t>((s + 2) / 4);
            }
    return out;
}

// dlib's points on the colour image, lifted to the scan through the raw vertices' uv: the vertex whose
// pixel is nearest (within 2 pixels) gives the 3D point. Returns 48 rows, NaN where there is none.
Positions lifted_dlib_landmarks(const ScanMesh& raw, const ColourImage& colour) {
    Positions out = Positions::Constant(kLandmarks, 3, std::numeric_limits<double>::quiet_NaN());
    if (raw.mesh.uv.rows() != raw.mesh.V.rows() || colour.width < 64) return out;
    const bool half = colour.width > 400;
    DetectedLandmarks det;
    try {
        det = detect_landmarks_2d(half ? half_size(colour) : colour);
    } catch (const Error& e) {
        if (e.code() == ErrorCode::kNotFound) return out;  // no face on the photo: geometry alone
        throw;
    }
    const double s = half ? 2.0 : 1.0;
    // Raw vertex pixels in the colour image, bucketed on a 4-pixel grid.
    const int cell = 4, gw = colour.width / cell + 1, gh = colour.height / cell + 1;
    std::vector<std::vector<int>> grid(static_cast<std::size_t>(gw * gh));
    Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> px(raw.mesh.V.rows(), 2);
    for (Eigen::Index v = 0; v < raw.mesh.V.rows(); ++v) {
        px(v, 0) = raw.mesh.uv(v, 0) * colour.width - 0.5;
        px(v, 1) = (1.0 - raw.mesh.uv(v, 1)) * colour.height - 0.5;
        const int gx = std::clamp(static_cast<int>(px(v, 0) / cell), 0, gw - 1), gy = std::clamp(static_cast<int>(px(v, 1) / cell), 0, gh - 1);
        grid[static_cast<std::size_t>(gy * gw + gx)].push_back(static_cast<int>(v));
    }
    for (int l = 0; l < kLandmarks; ++l) {
        if (!det.landmarks.visible[static_cast<std::size_t>(l)] || det.landmarks.contour[static_cast<std::size_t>(l)]) continue;
        const Eigen::Vector2d q = det.landmarks.points.row(l).transpose() * s + Eigen::Vector2d::Constant(s > 1 ? 0.5 : 0.0);
        const int gx = static_cast<int>(q.x() / cell), gy = static_cast<int>(q.y() / cell);
        double best = 4.0;  // 2 pixels, squared
        int best_v = -1;
        for (int y = gy - 1; y <= gy + 1; ++y)
            for (int x = gx - 1; x <= gx + 1; ++x) {
                if (x < 0 || y < 0 || x >= gw || y >= gh) continue;
                for (int v : grid[static_cast<std::size_t>(y * gw + x)]) {
                    const double d = (px.row(v).transpose() - q).squaredNorm();
                    if (d < best) best = d, best_v = v;
                }
            }
        if (best_v >= 0) out.row(l) = raw.mesh.V.row(best_v);
    }
    return out;
}

// Rigid fit of the model's landmarks to the lifted points, dropping the worst third once.
std::optional<Eigen::Isometry3d> pose_from_points(const Positions& model_landmarks, const Positions& lifted) {
    std::vector<int> ids;
    for (int l = 0; l < kLandmarks; ++l)
        if (!std::isnan(lifted(l, 0))) ids.push_back(l);
    if (ids.size() < 8) return std::nullopt;
    auto fit = [&](const std::vector<int>& use) {
        Positions a(static_cast<Eigen::Index>(use.size()), 3), b(a.rows(), 3);
        for (std::size_t k = 0; k < use.size(); ++k) a.row(static_cast<Eigen::Index>(k)) = model_landmarks.row(use[k]), b.row(static_cast<Eigen::Index>(k)) = lifted.row(use[k]);
        return rigid_fit(a, b);
    };
    Eigen::Isometry3d T = fit(ids);
    std::vector<double> d;
    for (int l : ids) d.push_back((T * model_landmarks.row(l).transpose() - lifted.row(l).transpose()).norm());
    std::vector<double> sorted = d;
    std::sort(sorted.begin(), sorted.end());
    const double keep_below = sorted[sorted.size() * 2 / 3];
    std::vector<int> kept;
    for (std::size_t k = 0; k < ids.size(); ++k)
        if (d[k] <= keep_below) kept.push_back(ids[k]);
    if (kept.size() >= 6) T = fit(kept);
    return T;
}

// Left-multiplies T by a small rigid update (omega, tau) linearised about `centre`.
Eigen::Isometry3d apply_update(const Eigen::Isometry3d& T, const Eigen::Matrix<double, 6, 1>& x, const Eigen::Vector3d& centre) {
    const Eigen::Vector3d omega = x.head<3>();
    const double angle = omega.norm();
    Eigen::Isometry3d D = Eigen::Isometry3d::Identity();
    if (angle > 0) D.linear() = Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix();
    D.translation() = centre - D.linear() * centre + x.tail<3>();
    return D * T;
}

// The raw vertex nearest a 3D point (brute force: a handful of calls on one scan).
Eigen::Index nearest_vertex(const Positions& V, const Eigen::Vector3d& p) {
    Eigen::Index best = 0;
    (V.rowwise() - p.transpose()).rowwise().squaredNorm().minCoeff(&best);
    return best;
}

Eigen::Vector2d vertex_pixel(const Mesh& m, Eigen::Index v, const ColourImage& c) {
    return {m.uv(v, 0) * c.width - 0.5, (1.0 - m.uv(v, 1)) * c.height - 0.5};
}

// The inner lip corners from the colour image: the lip is redder than the skin around it (Cr), so an
// Otsu split of Cr in a window around the projected corner separates it when the contrast test passes;
// the corner is the lip region's extreme pixel along the mouth line (outwards from the other corner),
// lifted back to the raw vertex whose pixel is nearest. A corner whose lip runs off the window, or
// whose split is weak, keeps its geometric place.
void refine_lip_corners(const ScanMesh& raw, const ColourImage& colour, Positions& landmarks, const AutoLandmarkOptions& o) {
    const Mesh& m = raw.mesh;
    if (m.uv.rows() != m.V.rows() || colour.width < 32 || colour.height < 32 ||
        colour.rgb.size() != static_cast<std::size_t>(colour.width) * static_cast<std::size_t>(colour.height) * 3)
        return;
    static const int right = *base_face().index_of("lip_inner_corner_r"), left = *base_face().index_of("lip_inner_corner_l");
    const cv::Mat rgb(colour.height, colour.width, CV_8UC3, const_cast<std::uint8_t*>(colour.rgb.data()));
    const int w = o.colour_window_px;
    Positions moved = landmarks;
    for (const auto& [l, other] : {std::pair{right, left}, std::pair{left, right}}) {
        const Eigen::Vector3d y = landmarks.row(l).transpose();
        const Eigen::Vector2d p = vertex_pixel(m, nearest_vertex(m.V, y), colour);
        const Eigen::Vector2d po = vertex_pixel(m, nearest_vertex(m.V, landmarks.row(other).transpose()), colour);
        if ((p - po).norm() < 4.0) continue;
        const Eigen::Vector2d dir = (p - po).normalized();
        const cv::Rect box = cv::Rect(static_cast<int>(std::lround(p.x())) - w, static_cast<int>(std::lround(p.y())) - w, 2 * w + 1, 2 * w + 1) &
                             cv::Rect(0, 0, colour.width, colour.height);
        if (box.width < w || box.height < w) continue;
        cv::Mat ycc, cr, mask;
        cv::cvtColor(rgb(box), ycc, cv::COLOR_RGB2YCrCb);
        cv::extractChannel(ycc, cr, 1);
        cv::GaussianBlur(cr, cr, cv::Size(3, 3), 0);
        cv::threshold(cr, mask, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
        const double lip_fraction = cv::countNonZero(mask) / static_cast<double>(box.area());
        if (lip_fraction < 0.05 || lip_fraction > 0.7) continue;
        cv::Mat not_mask;
        cv::bitwise_not(mask, not_mask);
        if (cv::mean(cr, mask)[0] - cv::mean(cr, not_mask)[0] < o.colour_min_contrast) continue;
        // The largest lip blob (specks of redness on the skin are not the lip).
        cv::Mat labels, stats, centroids;
        const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8);
        int best = 0;
        for (int c = 1; c < n; ++c)
            if (best == 0 || stats.at<int>(c, cv::CC_STAT_AREA) > stats.at<int>(best, cv::CC_STAT_AREA)) best = c;
        if (best == 0) continue;
        double reach = -1e9;
        for (int r = 0; r < labels.rows; ++r)
            for (int c = 0; c < labels.cols; ++c)
                if (labels.at<int>(r, c) == best) reach = std::max(reach, (Eigen::Vector2d(box.x + c, box.y + r) - p).dot(dir));
        Eigen::Vector2d q = Eigen::Vector2d::Zero();
        int count = 0;
        bool at_edge = false;
        for (int r = 0; r < labels.rows; ++r)
            for (int c = 0; c < labels.cols; ++c) {
                const Eigen::Vector2d x(box.x + c, box.y + r);
                if (labels.at<int>(r, c) != best || (x - p).dot(dir) < reach - 1.0) continue;
                q += x, ++count;
                at_edge |= r == 0 || c == 0 || r == labels.rows - 1 || c == labels.cols - 1;
            }
        if (at_edge || count == 0) continue;
        q /= count;
        // Back to 3D: the raw vertex nearest that pixel, among those near the landmark.
        double best_d = 4.0;  // 2 pixels, squared
        Eigen::Index best_v = -1;
        for (Eigen::Index v = 0; v < m.V.rows(); ++v) {
            if ((m.V.row(v).transpose() - y).squaredNorm() > 4.0 * o.max_colour_move_mm * o.max_colour_move_mm) continue;
            const double d = (vertex_pixel(m, v, colour) - q).squaredNorm();
            if (d < best_d) best_d = d, best_v = v;
        }
        if (best_v < 0) continue;
        Eigen::Vector3d delta = m.V.row(best_v).transpose() - y;
        if (delta.norm() > o.max_colour_move_mm) delta *= o.max_colour_move_mm / delta.norm();
        moved.row(l) = (y + delta).transpose();
    }
    landmarks = moved;
}

struct Fit {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    Eigen::VectorXd c;  // shape then expression coefficients
};

void check_inputs(const LandmarkModel& model, const ScanMesh& raw, const AutoLandmarkOptions& options) {
    if (options.min_training_subjects < 2 || options.iterations < 0 || options.regularisation < 0 || options.max_pair_mm <= 0 ||
        options.min_cutoff_mm <= 0 || options.review_below < 0 || options.review_below > 1 || options.nonrigid_pairings < 0 ||
        options.nonrigid_point_weight < 0 || options.colour_window_px < 3 || options.colour_window_px > 64 ||
        !(options.colour_min_contrast >= 0) || !(options.max_colour_move_mm > 0) ||
        std::any_of(options.nonrigid_stiffness.begin(), options.nonrigid_stiffness.end(), [](double s) { return !(s > 0); }))
        throw_error(ErrorCode::kInvalidArgument, "automatic landmarks: bad options");
    if (model.subjects() < options.min_training_subjects)
        throw_error(ErrorCode::kInvalidArgument, "automatic landmarks: model has " + std::to_string(model.subjects()) +
                                                     " subjects, needs >= " + std::to_string(options.min_training_subjects));
    const Eigen::Index nv = static_cast<Eigen::Index>(model.vertices.size());
    if (nv < kLandmarks || model.shape.dimension() != 3 * nv || model.triangles.rows() == 0)
        throw_error(ErrorCode::kInvalidArgument, "automatic landmarks: the model is inconsistent");
    const Mesh& scan = raw.mesh;
    if (scan.V.rows() < 500 || scan.F.rows() < 500) throw_error(ErrorCode::kNotFound, "automatic landmarks: no face in the scan (too few points)");
    const Eigen::Vector3d extent = scan.V.colwise().maxCoeff() - scan.V.colwise().minCoeff();
    if (extent.x() < 60 || extent.y() < 60)
        throw_error(ErrorCode::kNotFound, "automatic landmarks: no face in the scan (it spans " + format_mm(extent.x()) + " x " +
                                              format_mm(extent.y()) + " mm)");
}

// What every stage of the fit shares: the scan, the model's span (shape then expression modes, B:
// 3nv x k, with their standard deviations) and the lifted dlib points that pull on the fit.
struct FitProblem {
    const LandmarkModel& model;
    const SurfaceQuery& query;
    const AutoLandmarkOptions& options;
    Eigen::Index nv = 0;
    int k = 0;
    Eigen::MatrixXd B;
    Eigen::VectorXd sigma;
    Eigen::VectorXd mean;
    Positions lifted;             // 48 x 3, NaN where dlib gave no point (all NaN without colour)
    std::vector<int> lifted_ids;  // the landmarks with a lifted point, when the colour seeded the pose
    double lm_weight = 0.0;

    FitProblem(const LandmarkModel& m, const SurfaceQuery& q, const AutoLandmarkOptions& o)
        : model(m), query(q), options(o), nv(static_cast<Eigen::Index>(m.vertices.size())) {
        const int ks = m.shape.modes(), ke = m.expression.modes();
        k = ks + ke;
        B.resize(3 * nv, k);
        B << m.shape.basis, m.expression.basis;
        sigma.resize(k);
        sigma << m.shape.stddev, m.expression.stddev;
        mean = m.shape.mean;
        lifted = Positions::Constant(kLandmarks, 3, std::numeric_limits<double>::quiet_NaN());
        lm_weight = o.landmark_2d_sigma_mm > 0 ? 1.0 / (o.landmark_2d_sigma_mm * o.landmark_2d_sigma_mm) : 0.0;
    }

    // The model surface of coefficients c (model frame, nv x 3).
    Positions surface(const Eigen::VectorXd& c) const {
        const Eigen::VectorXd x = mean + B * c;
        Positions P(nv, 3);
        for (Eigen::Index i = 0; i < nv; ++i) P.row(i) = x.segment<3>(3 * i).transpose();
        return P;
    }
};

// Initial pose: the model's mean nose tip on the scan's, frontal (the training scans' pose); dlib's
// points, when found, decide the rotation.
Fit initial_pose(FitProblem& problem, const ScanMesh& raw, const ColourImage* colour, const Positions& mean_surface,
                 const Eigen::Vector3d& tip, int nose, AutoLandmarks& out) {
    Fit fit;
    fit.c = Eigen::VectorXd::Zero(problem.k);
    fit.T.translation() = tip - mean_surface.row(nose).transpose();
    if (colour && problem.options.use_colour) {
        problem.lifted = lifted_dlib_landmarks(raw, *colour);
        if (const auto T = pose_from_points(mean_surface.topRows(kLandmarks), problem.lifted)) {
            // Trust it only where it agrees with the geometry: the nose within 25 mm, the turn plausible.
            const Eigen::Vector3d moved_tip = *T * mean_surface.row(nose).transpose();
            if ((moved_tip - tip).norm() < 25.0 && rotation_angle_deg(*T) < 60.0) {
                fit.T = *T;
                out.used_colour = true;
                out.colour_landmarks = problem.lifted;
            }
        }
    }
    for (int l = 0; l < kLandmarks; ++l)
        if (out.used_colour && !std::isnan(problem.lifted(l, 0))) problem.lifted_ids.push_back(l);
    return fit;
}

// One Gauss-Newton step of the rigid pose on the point-to-plane residuals (about the centroid of
// the model points, for conditioning), with the lifted dlib points as 3D pairs. Returns the pairs
// it used.
std::vector<Pair> rigid_step(const FitProblem& problem, const Positions& X, Eigen::Isometry3d& T, double max_pair, double cutoff,
                             bool with_points) {
    const Positions Y = transformed(T, X);
    std::vector<Pair> used = pair_up(problem.query, Y, vertex_normals(Y, problem.model.triangles), max_pair, cutoff);
    const Eigen::Vector3d centre = Y.colwise().mean().transpose();
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    for (Eigen::Index i = 0; i < problem.nv; ++i) {
        const Pair& q = used[static_cast<std::size_t>(i)];
        if (q.w <= 0) continue;
        Eigen::Matrix<double, 6, 1> J;
        J << (Y.row(i).transpose() - centre).cross(q.n), q.n;
        H += q.w * J * J.transpose();
        g += q.w * J * q.r;
    }
    if (with_points)
        for (int l : problem.lifted_ids) {
            const Eigen::Vector3d y = Y.row(l).transpose(), e = y - problem.lifted.row(l).transpose();
            for (int a = 0; a < 3; ++a) {
                const Eigen::Vector3d u = Eigen::Vector3d::Unit(a);
                Eigen::Matrix<double, 6, 1> J;
                J << (y - centre).cross(u), u;
                H += problem.lm_weight * J * J.transpose();
                g += problem.lm_weight * J * e(a);
            }
        }
    if (H.trace() > 0) T = apply_update(T, -H.ldlt().solve(g), centre);
    return used;
}

// Without dlib's pose, a coarse search over head turns about the scan's nose tip, then nods about the
// best turn: each candidate gets three rigid steps and the one that matches most of the model wins.
void search_head_turn(const FitProblem& problem, const Positions& mean_surface, const Eigen::Vector3d& tip, Fit& fit) {
    const Eigen::Isometry3d frontal = fit.T;
    constexpr double kDeg = 3.14159265358979323846 / 180.0;
    double best = -1, best_yaw = 0;
    auto consider = [&](double yaw, double pitch) {
        Eigen::Isometry3d T = Eigen::Translation3d(tip) * Eigen::AngleAxisd(yaw * kDeg, Eigen::Vector3d::UnitY()) *
                              Eigen::AngleAxisd(pitch * kDeg, Eigen::Vector3d::UnitX()) * Eigen::Translation3d(-tip) * frontal;
        std::vector<Pair> used;
        for (int it = 0; it < 3; ++it) used = rigid_step(problem, mean_surface, T, problem.options.max_pair_mm, 10.0 * std::pow(0.75, it), false);
        double score = 0;
        for (const Pair& q : used) score += q.w;
        if (score > best) best = score, best_yaw = yaw, fit.T = T;
    };
    for (double yaw : {-30.0, -15.0, 0.0, 15.0, 30.0}) consider(yaw, 0.0);
    const double yaw = best_yaw;
    for (double pitch : {-10.0, 10.0}) consider(yaw, pitch);
}

// Coefficient step: a linear least-squares problem in the model frame with Tikhonov weight
// regularisation / sigma_k^2 (a MAP estimate with 1 mm residual noise).
// The rigid step's pairs serve again (its move is small against the pairs' tangent planes): half
// the closest-point queries.
void coefficient_step(const FitProblem& problem, const std::vector<Pair>& pairs, Fit& fit) {
    const int k = problem.k;
    const Eigen::Matrix3d Rt = fit.T.linear().transpose();
    const Eigen::Isometry3d Tinv = fit.T.inverse();
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(k, k);
    Eigen::VectorXd b = Eigen::VectorXd::Zero(k);
    Eigen::RowVectorXd a(k);
    for (Eigen::Index i = 0; i < problem.nv; ++i) {
        const Pair& q = pairs[static_cast<std::size_t>(i)];
        if (q.w <= 0) continue;
        const Eigen::Vector3d n = Rt * q.n, p = Tinv * q.p;
        a = n.transpose() * problem.B.middleRows(3 * i, 3);
        const double rhs = n.dot(p - problem.mean.segment<3>(3 * i));
        A.noalias() += q.w * a.transpose() * a;
        b += q.w * rhs * a.transpose();
    }
    for (int l : problem.lifted_ids) {
        const Eigen::Vector3d p = Tinv * Eigen::Vector3d(problem.lifted.row(l).transpose());
        const auto Bl = problem.B.middleRows(3 * l, 3);
        A.noalias() += problem.lm_weight * Bl.transpose() * Bl;
        b += problem.lm_weight * Bl.transpose() * (p - problem.mean.segment<3>(3 * l));
    }
    for (int j = 0; j < k; ++j) A(j, j) += problem.options.regularisation / (problem.sigma(j) * problem.sigma(j));
    fit.c = A.ldlt().solve(b);
}

// The fit proper: rigid steps with shrinking pair distances and cut-offs, each followed by a
// coefficient step.
void fit_model(const FitProblem& problem, Fit& fit) {
    const AutoLandmarkOptions& options = problem.options;
    for (int it = 0; it < options.iterations; ++it) {
        const double cutoff = std::max(options.min_cutoff_mm, 10.0 * std::pow(0.75, it));
        const double max_pair = std::max(3.0 * options.min_cutoff_mm, options.max_pair_mm * std::pow(0.85, it));
        const Positions X = problem.surface(fit.c);
        const std::vector<Pair> pairs = rigid_step(problem, X, fit.T, max_pair, cutoff, true);
        if (options.fit_coefficients) coefficient_step(problem, pairs, fit);
    }
}

// Final pairing for the figures: the fitted surface's residual and coverage, and the check that the
// scan held a face at all.
std::vector<Pair> final_pairing(const FitProblem& problem, const Positions& Y, AutoLandmarks& out) {
    const AutoLandmarkOptions& options = problem.options;
    const Eigen::Index nv = problem.nv;
    std::vector<Pair> pairs =
        pair_up(problem.query, Y, vertex_normals(Y, problem.model.triangles), 3.0 * options.min_cutoff_mm, 2.0 * options.min_cutoff_mm);
    double sw = 0, swr = 0;
    int found = 0, inliers = 0;
    for (const Pair& q : pairs) {
        found += q.found;
        inliers += q.w > 0;
        sw += q.w;
        swr += q.w * q.r * q.r;
    }
    out.residual_mm = sw > 0 ? std::sqrt(swr / sw) : 0.0;
    out.coverage = static_cast<double>(found) / static_cast<double>(nv);
    // A face-like scan lets the model settle on most of it; a plane or a ball leaves the nose and the eye
    // sockets without a match.
    // (Not for iterations = 0, the unfitted baseline, which may start far off.)
    if (options.iterations > 0 && static_cast<double>(inliers) < 0.3 * static_cast<double>(nv))
        throw_error(ErrorCode::kNotFound, "automatic landmarks: no face in the scan (the face model matched " +
                                              std::to_string(100 * inliers / nv) + "% of its points)");
    return pairs;
}

// Non-rigid stage: the fitted surface deformed onto the scan where the model's span cannot follow.
// Unknown displacements D (nv x 3) minimise sum_i w_i ((n_i . (y_i + d_i - p_i))^2 + eps |y_i + d_i - p_i|^2)
// + stiffness * sum_edges |d_a - d_b|^2: a 3nv sparse system (1,908 unknowns), factorised per solve.
// Points without a pair follow their neighbours (the membrane's harmonic fill), so holes and the
// missing half of a face keep the model's shape.
Positions deform_onto_scan(const FitProblem& problem, const Positions& Y) {
    const AutoLandmarkOptions& options = problem.options;
    const Eigen::Index nv = problem.nv;
    const auto edges = unique_edges(problem.model.triangles);
    std::vector<Eigen::Triplet<double>> membrane;
    for (Eigen::Index e = 0; e < edges.rows(); ++e) {
        const int a = edges(e, 0), b = edges(e, 1);
        for (int c = 0; c < 3; ++c) {
            membrane.emplace_back(3 * a + c, 3 * a + c, 1.0);
            membrane.emplace_back(3 * b + c, 3 * b + c, 1.0);
            membrane.emplace_back(3 * a + c, 3 * b + c, -1.0);
            membrane.emplace_back(3 * b + c, 3 * a + c, -1.0);
        }
    }
    Eigen::SparseMatrix<double> L(3 * nv, 3 * nv);
    L.setFromTriplets(membrane.begin(), membrane.end());
    Positions D = Positions::Zero(nv, 3);
    const double eps = options.nonrigid_point_weight;
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver;
    bool analysed = false;
    for (double stiffness : options.nonrigid_stiffness) {
        for (int pass = 0; pass < options.nonrigid_pairings; ++pass) {
            const Positions Ycur = Y + D;
            const std::vector<Pair> q = pair_up(problem.query, Ycur, vertex_normals(Ycur, problem.model.triangles), 3.0 * options.min_cutoff_mm,
                                                2.0 * options.min_cutoff_mm);
            std::vector<Eigen::Triplet<double>> data;
            Eigen::VectorXd rhs = Eigen::VectorXd::Zero(3 * nv);
            for (Eigen::Index i = 0; i < nv; ++i) {
                const Pair& p = q[static_cast<std::size_t>(i)];
                // A tiny pull towards no displacement keeps every block positive definite.
                Eigen::Matrix3d H = 1e-4 * Eigen::Matrix3d::Identity();
                Eigen::Vector3d g = Eigen::Vector3d::Zero();
                if (p.w > 0) {
                    const Eigen::Matrix3d M = p.w * (p.n * p.n.transpose() + eps * Eigen::Matrix3d::Identity());
                    H += M;
                    g = M * (p.p - Y.row(i).transpose());
                }
                for (int r = 0; r < 3; ++r)
                    for (int c = 0; c < 3; ++c) data.emplace_back(3 * static_cast<int>(i) + r, 3 * static_cast<int>(i) + c, H(r, c));
                rhs.segment<3>(3 * i) = g;
            }
            Eigen::SparseMatrix<double> A(3 * nv, 3 * nv);
            A.setFromTriplets(data.begin(), data.end());
            A += stiffness * L;
            if (!analysed) solver.analyzePattern(A), analysed = true;
            solver.factorize(A);
            if (solver.info() != Eigen::Success) break;
            const Eigen::VectorXd x = solver.solve(rhs);
            for (Eigen::Index i = 0; i < nv; ++i) D.row(i) = x.segment<3>(3 * i).transpose();
        }
    }
    return Y + D;
}

// Local refinement of each landmark: its patch of the fitted surface translated onto the scan.
Positions refine_landmarks(const FitProblem& problem, const Positions& Yd) {
    const AutoLandmarkOptions& options = problem.options;
    Positions refined = Yd.topRows(kLandmarks);
    if (!(options.refine_radius_mm > 0 && options.refine_iterations > 0)) return refined;
    const Positions N = vertex_normals(Yd, problem.model.triangles);
    const double r2 = options.refine_radius_mm * options.refine_radius_mm;
    for (int l = 0; l < kLandmarks; ++l) {
        std::vector<Eigen::Index> patch;
        for (Eigen::Index i = 0; i < problem.nv; ++i)
            if ((Yd.row(i) - Yd.row(l)).squaredNorm() <= r2) patch.push_back(i);
        Eigen::Vector3d delta = Eigen::Vector3d::Zero();
        for (int it = 0; it < options.refine_iterations; ++it) {
            Eigen::Matrix3d H = options.refine_prior * Eigen::Matrix3d::Identity();
            Eigen::Vector3d g = options.refine_prior * delta;
            for (Eigen::Index i : patch) {
                const Eigen::Vector3d y = Yd.row(i).transpose() + delta;
                const auto hit = problem.query.closest_point(y, 3.0 * options.min_cutoff_mm);
                if (!hit || hit->normal.dot(N.row(i).transpose()) < 0.5) continue;
                const Eigen::Vector3d d = y - hit->point;
                const double r = hit->normal.dot(d);
                if ((d - r * hit->normal).norm() > 1.0 + 0.1 * std::abs(r)) continue;
                const double w = tukey(r / (2.0 * options.min_cutoff_mm));
                H += w * hit->normal * hit->normal.transpose();
                g += w * hit->normal * r;
            }
            delta -= H.ldlt().solve(g);
            if (delta.norm() > options.max_refine_mm) delta *= options.max_refine_mm / delta.norm();
        }
        refined.row(l) += delta.transpose();
    }
    return refined;
}

// Landmarks on the scan's surface, with their confidence from the fit around them. Returns how many
// are unsure (confidence below 0.3).
int place_with_confidence(const FitProblem& problem, const Positions& refined, const std::vector<Pair>& pairs, const Positions& mean_shape,
                          AutoLandmarks& out) {
    const AutoLandmarkOptions& options = problem.options;
    out.positions.resize(kLandmarks, 3);
    out.confidence.assign(kLandmarks, 0.0);
    const double pose_factor =
        out.head_turn_deg <= options.max_head_turn_deg ? 1.0 : std::exp(-std::pow((out.head_turn_deg - options.max_head_turn_deg) / 10.0, 2));
    int low = 0;
    for (int l = 0; l < kLandmarks; ++l) {
        const Eigen::Vector3d y = refined.row(l).transpose();
        // Always on the scan (correspondence needs its landmarks there); how far it had to move is part
        // of its confidence.
        const auto hit = problem.query.closest_point(y);
        out.positions.row(l) = hit ? hit->point.transpose() : y.transpose();
        const double snap = hit ? (hit->point - y).norm() : 1e9;
        int near = 0, matched = 0;
        double r2 = 0, w = 0;
        for (Eigen::Index i = 0; i < problem.nv; ++i) {
            if ((mean_shape.row(i) - mean_shape.row(l)).squaredNorm() > 20.0 * 20.0) continue;
            ++near;
            const Pair& q = pairs[static_cast<std::size_t>(i)];
            if (q.w > 0) ++matched, r2 += q.w * q.r * q.r, w += q.w;
        }
        const double cover = near > 0 ? static_cast<double>(matched) / near : 0.0;
        const double res = w > 0 ? std::sqrt(r2 / w) : 10.0;
        const double conf = cover * cover * std::exp(-std::pow(res / 2.0, 2)) * std::exp(-std::pow(snap / 3.0, 2)) * pose_factor;
        out.confidence[static_cast<std::size_t>(l)] = std::clamp(conf, 0.0, 1.0);
        low += conf < 0.3;
    }
    double sum = 0;
    for (double c : out.confidence) sum += c;
    out.overall_confidence = sum / kLandmarks;
    return low;
}

// Why an operator should look at the fit: a turned head, a missing side, a poor residual, many unsure
// landmarks or a low overall confidence.
void review_reasons(const FitProblem& problem, const std::vector<Pair>& pairs, const Positions& mean_shape, int nose, int low,
                    AutoLandmarks& out) {
    const AutoLandmarkOptions& options = problem.options;
    if (out.head_turn_deg > options.max_head_turn_deg) out.review_reasons.push_back("head turned " + format_mm(out.head_turn_deg) + " deg");
    // Coverage per side of the face (model frame +x is the subject's left).
    for (int side = 0; side < 2; ++side) {
        int n = 0, m = 0;
        for (Eigen::Index i = 0; i < problem.nv; ++i) {
            const double x = mean_shape(i, 0) - mean_shape(nose, 0);
            if (side == 0 ? x < 25.0 : x > -25.0) continue;
            ++n;
            m += pairs[static_cast<std::size_t>(i)].w > 0;
        }
        if (n > 0 && m < 0.6 * n) out.review_reasons.push_back(std::string(side == 0 ? "left" : "right") + " side of the face missing");
    }
    if (out.residual_mm > 2.0) out.review_reasons.push_back("fit residual " + format_mm(out.residual_mm) + " mm");
    // Border landmarks (jaw angles, temples) often lie where the scan thins out; a quarter of them unsure
    // is a bad fit.
    if (low > kLandmarks / 4) out.review_reasons.push_back(std::to_string(low) + " landmarks with low confidence");
    if (out.overall_confidence < options.review_below)
        out.review_reasons.push_back("overall confidence " + format_mm(100 * out.overall_confidence) + "%");
    out.needs_review = !out.review_reasons.empty();
}

}  // namespace

AutoLandmarks place_landmarks_automatically(const LandmarkModel& model, const ScanMesh& raw, const ColourImage* colour,
                                            const AutoLandmarkOptions& options) {
    const auto t0 = std::chrono::steady_clock::now();
    check_inputs(model, raw, options);
    const SurfaceQuery query(raw.mesh.V, raw.mesh.F);
    FitProblem problem(model, query, options);
    const int nose = *base_face().index_of("nose_tip");

    AutoLandmarks out;
    const Positions mean_surface = problem.surface(Eigen::VectorXd::Zero(problem.k));
    const Eigen::Vector3d tip = nose_tip_of(raw.mesh.V);
    Fit fit = initial_pose(problem, raw, colour, mean_surface, tip, nose, out);
    if (!out.used_colour && options.iterations > 0) search_head_turn(problem, mean_surface, tip, fit);
    fit_model(problem, fit);

    const Positions Y = transformed(fit.T, problem.surface(fit.c));
    out.pose = fit.T;
    out.head_turn_deg = rotation_angle_deg(fit.T);
    const std::vector<Pair> pairs = final_pairing(problem, Y, out);
    const bool nonrigid = !options.nonrigid_stiffness.empty() && options.iterations > 0 && options.fit_coefficients;
    Positions refined = refine_landmarks(problem, nonrigid ? deform_onto_scan(problem, Y) : Y);
    if (colour && options.colour_features && options.iterations > 0) refine_lip_corners(raw, *colour, refined, options);

    const Positions mean_shape = problem.surface(Eigen::VectorXd::Zero(problem.k));
    const int low = place_with_confidence(problem, refined, pairs, mean_shape, out);
    review_reasons(problem, pairs, mean_shape, nose, low, out);
    out.milliseconds = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return out;
}

}  // namespace facestation::processing
