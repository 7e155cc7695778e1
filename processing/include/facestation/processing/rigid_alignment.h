// Rigid alignment (Kabsch 1976, Umeyama 1991): the closed-form fit between corresponding points, and
// point-to-plane ICP of points against a surface: PCL's, and a robust one (Tukey-weighted, against the
// closest point of the surface) for point sets that partly moved. Transforms map the moving set onto the fixed
// one: fixed ~ T * moving (rotation then translation; no scale, the paper's ICP is rigid).
#pragma once

#include <Eigen/Geometry>

#include "facestation/core/mesh.h"

namespace facestation::processing {

// The rotation and translation that best map `moving` onto `fixed` (row i onto row i) in the least
// squares sense (Umeyama without scale, as Eigen implements it). Throws Error(kInvalidArgument) for
// fewer than 3 pairs or mismatched sizes.
Eigen::Isometry3d rigid_fit(const Positions& moving, const Positions& fixed);

// T applied to every row of V (rows are points).
Positions transformed(const Eigen::Isometry3d& T, const Positions& V);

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

struct RobustIcpOptions {
    int max_iterations = 50;
    double max_correspondence_mm = 4.0;  // pairs farther apart get no weight (holes, the scan's edge)
    double tukey_k = 4.685;              // Tukey biweight cut-off in robust sigmas (95% efficient on Gaussian noise)
    // The cut-off also shrinks by this factor per iteration, down to min_cutoff_mm: when a third of the
    // points moved coherently, the robust scale of the compromise fit keeps them all in, and the shrinking
    // cut-off is what lets the fit leave the compromise for the points that stayed.
    double cutoff_shrink = 0.85;
    double min_cutoff_mm = 1.0;          // about 3 x the scanner's depth noise on skin at 1.2 m
    // Converged when an update turns less than this and moves less than that: on a raw scan, pairs hop
    // between noisy triangles and the fit jitters by ~0.003 deg / 0.002 mm per step without end.
    double min_step_deg = 0.01;
    double min_step_mm = 0.005;
};

// Point-to-plane ICP by iteratively reweighted least squares: each moving point pairs with the closest
// point of the surface `fixed` (not its nearest vertex), residual = distance along that triangle's
// normal, weight = Tukey's biweight of residual / (k x robust scale), so that points which moved (an
// expression's brows) drop out instead of pulling the fit. rms_mm is over the pairs with weight > 0;
// converged: the last update was below the step limits.
// Throws Error(kInvalidArgument) for fewer than 6 moving points or no surface.
IcpResult icp_point_to_plane_robust(const Positions& moving, const Mesh& fixed, const Eigen::Isometry3d& initial,
                                    const RobustIcpOptions& options = {});

// Angle of a rotation in degrees, and the distance a transform moves the point p: for error figures.
double rotation_angle_deg(const Eigen::Isometry3d& T);

}  // namespace facestation::processing
