// align_pose_to_neutral() and displacement_matrix().
#include "facestation/processing/pose_alignment.h"

#include "facestation/core/error.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/face_regions.h"

namespace facestation::processing {

namespace {
// Landmarks that the six expressions move least: forehead, temples, nose bridge, inner eye corners.
// The first 48 corresponded vertices descend from the landmarks (old vertices keep their ids).
std::vector<int> stable_landmarks() {
    std::vector<int> ids;
    const auto& face = base_face();
    for (int i = 0; i < BaseFace::kLandmarkCount; ++i) {
        const auto& n = face.landmarks[static_cast<std::size_t>(i)].name;
        if (landmark_region(i) == FaceRegion::kForehead || n == "nose_bridge" || n.rfind("eye_inner_corner", 0) == 0)
            ids.push_back(i);
    }
    return ids;
}

Positions rows_of(const Positions& P, const std::vector<int>& ids) {
    Positions out(static_cast<Eigen::Index>(ids.size()), 3);
    for (std::size_t i = 0; i < ids.size(); ++i) out.row(static_cast<Eigen::Index>(i)) = P.row(ids[i]);
    return out;
}
}  // namespace

std::vector<int> alignment_mask(const PoseAlignmentOptions& options, Eigen::Index vertex_count) {
    std::vector<int> mask;
    if (options.mask == AlignmentMask::kWholeFace) {
        mask.resize(static_cast<std::size_t>(vertex_count));
        for (std::size_t i = 0; i < mask.size(); ++i) mask[i] = static_cast<int>(i);
        return mask;
    }
    if (vertex_count != static_cast<Eigen::Index>(landmark_weights(4).rows()))
        throw_error(ErrorCode::kInvalidArgument, "pose alignment: the stable mask needs the full 9,648-vertex correspondence");
    if (options.mask == AlignmentMask::kLandmarkRegions) return stable_vertices(options.stable_threshold, 4);
    return least_moving_vertices(options.expression, options.stable_vertex_count);
}

PoseAlignment align_pose_to_neutral(const Positions& expression, const Positions& neutral, const Mesh& neutral_scan,
                                    const PoseAlignmentOptions& options) {
    if (expression.rows() != neutral.rows() || expression.rows() < BaseFace::kLandmarkCount)
        throw_error(ErrorCode::kInvalidArgument, "pose alignment: the expression has " + std::to_string(expression.rows()) +
                                                     " vertices and the neutral " + std::to_string(neutral.rows()));
    PoseAlignment out;
    const auto landmarks = stable_landmarks();
    const Positions moving_lm = rows_of(expression, landmarks), fixed_lm = rows_of(neutral, landmarks);
    const Eigen::Isometry3d start = rigid_fit(moving_lm, fixed_lm);
    out.landmark_fit_rms_mm = std::sqrt((transformed(start, moving_lm) - fixed_lm).rowwise().squaredNorm().mean());
    const std::vector<int> mask = alignment_mask(options, expression.rows());
    const Positions moving = rows_of(expression, mask);
    const IcpResult icp = options.method == IcpMethod::kRobust ? icp_point_to_plane_robust(moving, neutral_scan, start, options.robust_icp)
                                                               : icp_point_to_plane(moving, neutral_scan, start, options.icp);
    out.expression_to_neutral = icp.transform;
    out.icp_rms_mm = icp.rms_mm;
    out.converged = icp.converged;
    out.mask_vertices = static_cast<int>(mask.size());
    return out;
}

Positions displacement_matrix(const Positions& expression, const Positions& neutral, const Eigen::Isometry3d& expression_to_neutral) {
    if (expression.rows() != neutral.rows())
        throw_error(ErrorCode::kInvalidArgument, "displacement matrix: " + std::to_string(expression.rows()) + " vs " +
                                                     std::to_string(neutral.rows()) + " vertices");
    return transformed(expression_to_neutral, expression) - neutral;
}

}  // namespace facestation::processing
