// The paper's steps 4 and 5: each expression's corresponded mesh is rigidly
// aligned to the neutral's, then differenced vertex by vertex into its displacement matrix.
// Alignment: a closed-form fit on landmarks that expressions barely move, then point-to-plane ICP of
// the expression's vertices in a mask against the neutral raw scan. The default mask is the stable
// regions: the vertices the expression moves least by the measured table (face_regions.h; its own
// column when the caller says which expression, else all six pooled), fitted by the robust ICP, since
// even there a person's expression moves some skin. The whole face is the comparison the issue asks for.
#pragma once

#include "facestation/core/mesh.h"
#include "facestation/processing/face_regions.h"
#include "facestation/processing/rigid_alignment.h"

namespace facestation::processing {

// kStableRegions: the least-moving vertices; kLandmarkRegions: the forehead, temple and nose-bridge
// landmarks' vertices (stable_vertices(); raised brows move them); kWholeFace: all 9,648.
enum class AlignmentMask { kStableRegions, kWholeFace, kLandmarkRegions };
enum class IcpMethod { kRobust, kPcl };

struct PoseAlignmentOptions {
    AlignmentMask mask = AlignmentMask::kStableRegions;
    std::optional<Pose> expression;            // the scan's pose, when known (enrolment prompts it)
    int stable_vertex_count = 1000;            // kStableRegions: this many least-moving vertices
    double stable_threshold = 0.6;             // kLandmarkRegions: see stable_vertices()
    IcpMethod method = IcpMethod::kRobust;
    IcpOptions icp;                            // kPcl
    RobustIcpOptions robust_icp;               // kRobust
};

struct PoseAlignment {
    Eigen::Isometry3d expression_to_neutral = Eigen::Isometry3d::Identity();
    double landmark_fit_rms_mm = 0.0;  // of the stable landmarks after the closed-form fit
    double icp_rms_mm = 0.0;
    bool converged = false;
    int mask_vertices = 0;
};

// The masked vertex ids align_pose_to_neutral() fits with these options (9,648-vertex correspondence).
std::vector<int> alignment_mask(const PoseAlignmentOptions& options, Eigen::Index vertex_count);

// `expression`, `neutral`: corresponded meshes' vertices (9,648 x 3, mm, each in its own scan frame);
// `neutral_scan`: the neutral's raw scan. Throws Error(kInvalidArgument) for sizes that differ, and
// for a stable or landmark mask on anything but the full 9,648-vertex correspondence.
PoseAlignment align_pose_to_neutral(const Positions& expression, const Positions& neutral, const Mesh& neutral_scan,
                                    const PoseAlignmentOptions& options = {});

// Displacement matrix M = T(expression) - neutral: #V x 3 (rows: vertices; columns: dx, dy, dz in mm, in
// the neutral's frame). Throws Error(kInvalidArgument) for sizes that differ.
Positions displacement_matrix(const Positions& expression, const Positions& neutral,
                              const Eigen::Isometry3d& expression_to_neutral);

}  // namespace facestation::processing
