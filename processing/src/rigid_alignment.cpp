// Rigid fits: Eigen's Umeyama for known pairs, PCL's point-to-plane ICP against a surface, and the
// robust ICP. PCL stays inside this file (its headers are slow to compile and must not reach any public
// header). The robust ICP is written here because PCL's registration pairs nearest vertices and has
// only hard rejection cut-offs and fixed per-point weights, no M-estimator reweighting, which is what
// keeps the moving parts of an expression out of the fit. Its pairs come from Embree (SurfaceQuery) and its 6 x 6 solve
// from Eigen.
#include "facestation/processing/rigid_alignment.h"

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>

#include <Eigen/Cholesky>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "facestation/core/error.h"
#include "facestation/processing/surface_query.h"

namespace facestation::processing {

Positions transformed(const Eigen::Isometry3d& T, const Positions& V) {
    Positions out = V * T.linear().transpose();
    out.rowwise() += T.translation().transpose();
    return out;
}

Eigen::Isometry3d rigid_fit(const Positions& moving, const Positions& fixed) {
    if (moving.rows() != fixed.rows() || moving.rows() < 3)
        throw_error(ErrorCode::kInvalidArgument, "rigid fit needs at least 3 pairs of points, got " +
                                                     std::to_string(moving.rows()) + " and " + std::to_string(fixed.rows()));
    const Eigen::Matrix4d T = Eigen::umeyama(moving.transpose(), fixed.transpose(), false);
    Eigen::Isometry3d out;
    out.matrix() = T;
    return out;
}

IcpResult icp_point_to_plane(const Positions& moving, const Mesh& fixed, const Eigen::Isometry3d& initial,
                             const IcpOptions& options) {
    if (moving.rows() < 3 || fixed.V.rows() < 3 || fixed.F.rows() == 0)
        throw_error(ErrorCode::kInvalidArgument, "ICP needs at least 3 moving points and a surface");
    using Point = pcl::PointNormal;
    pcl::PointCloud<Point>::Ptr source(new pcl::PointCloud<Point>), target(new pcl::PointCloud<Point>);
    source->resize(static_cast<std::size_t>(moving.rows()));
    for (Eigen::Index i = 0; i < moving.rows(); ++i) {
        auto& p = (*source)[static_cast<std::size_t>(i)];
        p.x = static_cast<float>(moving(i, 0));
        p.y = static_cast<float>(moving(i, 1));
        p.z = static_cast<float>(moving(i, 2));
        p.normal_x = p.normal_y = p.normal_z = 0.0f;
    }
    const Positions N = vertex_normals(fixed.V, fixed.F);
    target->resize(static_cast<std::size_t>(fixed.V.rows()));
    for (Eigen::Index i = 0; i < fixed.V.rows(); ++i) {
        auto& p = (*target)[static_cast<std::size_t>(i)];
        p.x = static_cast<float>(fixed.V(i, 0));
        p.y = static_cast<float>(fixed.V(i, 1));
        p.z = static_cast<float>(fixed.V(i, 2));
        p.normal_x = static_cast<float>(N(i, 0));
        p.normal_y = static_cast<float>(N(i, 1));
        p.normal_z = static_cast<float>(N(i, 2));
    }
    pcl::IterativeClosestPointWithNormals<Point, Point, float> icp;
    icp.setInputSource(source);
    icp.setInputTarget(target);
    icp.setMaximumIterations(options.max_iterations);
    icp.setMaxCorrespondenceDistance(options.max_correspondence_mm);
    icp.setTransformationEpsilon(options.transformation_epsilon);
    icp.setEuclideanFitnessEpsilon(options.fitness_epsilon);
    pcl::PointCloud<Point> aligned;
    icp.align(aligned, initial.matrix().cast<float>());
    IcpResult result;
    result.converged = icp.hasConverged();
    result.transform.matrix() = icp.getFinalTransformation().cast<double>();
    // Re-orthonormalise: the float estimate drifts from a pure rotation by ~1e-7.
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(result.transform.linear(), Eigen::ComputeFullU | Eigen::ComputeFullV);
    result.transform.linear() = svd.matrixU() * svd.matrixV().transpose();
    result.rms_mm = std::sqrt(icp.getFitnessScore(options.max_correspondence_mm));
    return result;
}

IcpResult icp_point_to_plane_robust(const Positions& moving, const Mesh& fixed, const Eigen::Isometry3d& initial,
                                    const RobustIcpOptions& options) {
    if (moving.rows() < 6 || fixed.V.rows() < 3 || fixed.F.rows() == 0)
        throw_error(ErrorCode::kInvalidArgument, "robust ICP needs at least 6 moving points and a surface");
    const SurfaceQuery surface(fixed.V, fixed.F);
    const Eigen::Index n = moving.rows();
    std::vector<Eigen::Vector3d> p(static_cast<std::size_t>(n)), normal(static_cast<std::size_t>(n));
    std::vector<double> r(static_cast<std::size_t>(n)), abs_r;
    std::vector<char> paired(static_cast<std::size_t>(n));
    IcpResult result;
    result.transform = initial;
    double cutoff = std::numeric_limits<double>::infinity();
    for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
        abs_r.clear();
        for (Eigen::Index i = 0; i < n; ++i) {
            const auto k = static_cast<std::size_t>(i);
            p[k] = result.transform * moving.row(i).transpose();
            const auto hit = surface.closest_point(p[k], options.max_correspondence_mm);
            paired[k] = hit.has_value();
            if (!hit) continue;
            normal[k] = hit->normal;
            r[k] = hit->normal.dot(p[k] - hit->point);
            abs_r.push_back(std::abs(r[k]));
        }
        if (abs_r.size() < 6) break;
        const auto mid = abs_r.begin() + static_cast<std::ptrdiff_t>(abs_r.size() / 2);
        std::nth_element(abs_r.begin(), mid, abs_r.end());
        cutoff = std::max(options.min_cutoff_mm, std::min(cutoff * options.cutoff_shrink, options.tukey_k * 1.4826 * *mid));
        // Normal equations of the linearised residual r + n.(omega x (p - c) + t), omega a small rotation
        // about the centroid c (about the scanner's origin, a metre away, rotation and translation mix).
        Eigen::Vector3d c = Eigen::Vector3d::Zero();
        for (const auto& q : p) c += q;
        c /= static_cast<double>(p.size());
        Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
        Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
        double ss = 0.0, weight_sum = 0.0;
        int inliers = 0;
        for (std::size_t k = 0; k < p.size(); ++k) {
            if (!paired[k]) continue;
            const double u = r[k] / cutoff;
            if (std::abs(u) >= 1.0) continue;
            const double w = (1.0 - u * u) * (1.0 - u * u);
            Eigen::Matrix<double, 6, 1> J;
            J << (p[k] - c).cross(normal[k]), normal[k];
            A.noalias() += w * J * J.transpose();
            b.noalias() += w * r[k] * J;
            ss += r[k] * r[k];
            weight_sum += w;
            ++inliers;
        }
        if (inliers < 6 || weight_sum <= 0.0) break;
        result.rms_mm = std::sqrt(ss / inliers);
        const Eigen::Matrix<double, 6, 1> x = A.ldlt().solve(-b);
        const double angle = x.head<3>().norm();
        Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
        if (angle > 0.0) step.linear() = Eigen::AngleAxisd(angle, x.head<3>() / angle).toRotationMatrix();
        step.translation() = c + x.tail<3>() - step.linear() * c;
        result.transform = step * result.transform;
        if (angle * 180.0 / 3.14159265358979323846 < options.min_step_deg && x.tail<3>().norm() < options.min_step_mm) {
            result.converged = true;
            break;
        }
    }
    return result;
}

double rotation_angle_deg(const Eigen::Isometry3d& T) {
    return Eigen::AngleAxisd(T.rotation()).angle() * 180.0 / 3.14159265358979323846;
}

}  // namespace facestation::processing
