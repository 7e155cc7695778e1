// Rigid alignment (FACTS.md 8.4, 8.5): the closed-form fit between corresponding points, and
// point-to-plane ICP of points against a surface (PCL). Transforms map the moving set onto the fixed
// one: fixed ~ T * moving (rotation then translation; no scale, the paper's ICP is rigid).
#pragma once

#include <Eigen/Geometry>

#include "facestation/core/mesh.h"

namespace facestation::processing {

// The rotation and translation that best map `moving` onto `fixed` (row i onto row i) in the least
// squares sense (Umeyama without scale, as Eigen implements it). Throws Error(kInvalidArgument) for
// fewer than 3 pairs or mismatched sizes.
Eigen::Isometry3d rigid_fit(const Positions& moving, const Positions& fixed);

struct IcpOptions {
    int max_iterations = 50;
    double max_correspondence_mm = 4.0;   // pairs farther apart are ignored (outliers, holes)
    double transformation_epsilon = 1e-10;
    double fitness_epsilon = 1e-8;
};

struct IcpResult {
    Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();  // fixed ~ transform * moving
    double rms_mm = 0.0;                                          // of the pairs within the threshold
    bool converged = false;
};

// Point-to-plane ICP (Chen & Medioni) of the points `moving` against the surface `fixed` (its vertices
// and area-weighted normals), from `initial`. Throws Error(kInvalidArgument) for empty input.
IcpResult icp_point_to_plane(const Positions& moving, const Mesh& fixed, const Eigen::Isometry3d& initial,
                             const IcpOptions& options = {});

// Angle of a rotation in degrees, and the distance a transform moves the point p: for error figures.
double rotation_angle_deg(const Eigen::Isometry3d& T);

}  // namespace facestation::processing
