// The paper's step 4 and 5 (FACTS.md 1.2, 2.2): each expression's corresponded mesh is rigidly
// aligned to the neutral's, then differenced vertex by vertex into its displacement matrix.
// Alignment: a closed-form fit on landmarks that expressions barely move, then point-to-plane ICP of
// the expression's vertices in a mask against the neutral raw scan. The default mask is the stable
// regions (forehead, temples, nose bridge); the whole face is the comparison the issue asks for.
#pragma once

#include "facestation/core/mesh.h"
#include "facestation/processing/rigid_alignment.h"

namespace facestation::processing {

enum class AlignmentMask { kStableRegions, kWholeFace };

struct PoseAlignmentOptions {
    AlignmentMask mask = AlignmentMask::kStableRegions;
    double stable_threshold = 0.6;  // see stable_vertices()
    IcpOptions icp;
};

struct PoseAlignment {
    Eigen::Isometry3d expression_to_neutral = Eigen::Isometry3d::Identity();
    double landmark_fit_rms_mm = 0.0;  // of the stable landmarks after the closed-form fit
    double icp_rms_mm = 0.0;
    bool converged = false;
    int mask_vertices = 0;
};

// `expression`, `neutral`: corresponded meshes' vertices (9,648 x 3, mm, each in its own scan frame);
// `neutral_scan`: the neutral's raw scan. Throws Error(kInvalidArgument) for sizes that differ.
PoseAlignment align_pose_to_neutral(const Positions& expression, const Positions& neutral, const Mesh& neutral_scan,
                                    const PoseAlignmentOptions& options = {});

// Displacement matrix M = T(expression) - neutral: #V x 3 (rows: vertices; columns: dx, dy, dz in mm, in
// the neutral's frame). Throws Error(kInvalidArgument) for sizes that differ.
Positions displacement_matrix(const Positions& expression, const Positions& neutral,
                              const Eigen::Isometry3d& expression_to_neutral);

}  // namespace facestation::processing
