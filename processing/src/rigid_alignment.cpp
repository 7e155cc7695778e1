// Rigid fits: Eigen's Umeyama for known pairs, PCL's point-to-plane ICP against a surface. PCL stays
// inside this file (its headers are slow to compile and must not reach any public header).
#include "facestation/processing/rigid_alignment.h"

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>

#include <Eigen/SVD>
#include <cmath>

#include "facestation/core/error.h"

namespace facestation::processing {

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

double rotation_angle_deg(const Eigen::Isometry3d& T) {
    return Eigen::AngleAxisd(T.rotation()).angle() * 180.0 / 3.14159265358979323846;
}

}  // namespace facestation::processing
