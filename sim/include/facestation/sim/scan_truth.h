// The ground truth of one simulated scan: where every raw vertex really came from on the face model,
// the head pose during the sweep, and why each pixel is or is not measured. Only the simulator and
// evaluation (sim/eval) may read it; nothing in processing/ or capture/ does (STYLE.md section 2).
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "facestation/core/mesh.h"

namespace facestation::sim {

// Why a range pixel holds no sample (kMeasured when it does).
enum class PixelStatus : std::uint8_t {
    kMeasured = 0,
    kMiss,          // the camera ray meets no surface
    kBackFace,      // the camera sees the inside of a surface
    kOutOfRange,    // depth outside the working range
    kGrazingCamera, // surface seen too obliquely by the camera
    kGrazingLaser,  // lit too obliquely by the laser
    kLaserShadow,   // the camera sees it, the laser cannot reach it (the vertical baseline: under nose, chin)
    kDark,          // return below the detection threshold (brows, hair, dark iris)
    kSpecular,      // saturated or mislocated peak (cornea, sclera)
};

// The head's motion during the sweep: pose(t) = drift(t) * pose0, drift(t) a rotation of
// |omega| t about omega through `pivot` followed by translation velocity t (scanner frame).
struct HeadMotion {
    Eigen::Isometry3d pose0 = Eigen::Isometry3d::Identity();  // model frame -> scanner frame at t = 0
    Eigen::Vector3d velocity = Eigen::Vector3d::Zero();       // mm/s
    Eigen::Vector3d omega = Eigen::Vector3d::Zero();          // rad/s, axis x angle rate
    Eigen::Vector3d pivot = Eigen::Vector3d::Zero();          // scanner frame, mm

    Eigen::Isometry3d pose_at(double t_seconds) const;        // model frame -> scanner frame
};

struct ScanTruth {
    // Per raw vertex (same order as Scan::raw.V): the face-model triangle (row of FaceModel::triangles)
    // and the barycentric weights of its three corners (sum 1) of the material point measured.
    std::vector<int> vertex_triangle;
    Positions vertex_barycentric;
    // Per range pixel: why it is (not) measured, and for every pixel whose camera ray met the surface,
    // the model triangle (-1 otherwise).
    std::vector<PixelStatus> pixel_status;
    std::vector<int> pixel_triangle;
    HeadMotion motion;
    double row_time_s = 0.0;    // time between successive range rows (the sweep runs top to bottom)
    double colour_time_s = 0.0; // when the colour image was taken
    // Camera intrinsics of the range grid, to find the row (hence the time) of a point.
    double pixel_pitch_mm = 0.0, image_distance_mm = 0.0;
    int width = 0, height = 0;

    // Pose at the time range row `row` was swept.
    Eigen::Isometry3d pose_at_row(double row) const { return motion.pose_at((row + 0.5) * row_time_s); }
    // The range row a scanner-frame point projects to (may lie outside [0, height)).
    double row_of(const Eigen::Vector3d& p_scanner) const;
    // Model-frame position of a scanner-frame point measured in this scan (uses the pose of its row).
    Eigen::Vector3d to_model(const Eigen::Vector3d& p_scanner) const;
    // Scanner-frame position a model-frame point has when the sweep reaches it (fixed-point on the row).
    Eigen::Vector3d to_scanner(const Eigen::Vector3d& p_model) const;
};

}  // namespace facestation::sim
