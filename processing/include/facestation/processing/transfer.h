// Transfer of a face's poses to another face given only its neutral (the paper's equations (4)-(6)), and the
// paper's future-work average-expression base. Both faces must be in
// correspondence (same vertex order, e.g. the 9,648-vertex corresponded mesh): the target neutral is
// rigidly fitted to the base neutral in closed form (no ICP needed when every vertex has its partner),
// the base displacements are scaled per axis by the two bounding boxes measured in the base frame, and
// rotated back into the target's own frame.
#pragma once

#include <Eigen/Geometry>
#include <optional>
#include <string_view>
#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/processing/animation.h"
#include "facestation/processing/deformation_transfer.h"
#include "facestation/processing/displacement_fill.h"

namespace facestation::processing {

// Which vertices the rigid fit between two different people's neutrals uses.
enum class FitVertices {
    kStableRegions,  // forehead, temples, nose bridge (stable_vertices()); needs the 9,648-vertex mesh
    kAll,            // every vertex
};

// How the per-axis bounding-box ratio of the paper's equations (4)-(6) is read.
enum class BoxRatio {
    kNone,            // displacements copied unchanged (the naive baseline)
    kTargetOverBase,  // reading A (the paper's prose): factor = X_target / X_base
    kBaseOverTarget,  // reading B (the equations as extracted): factor = X_base / X_target
};

// How the base's displacements become the target's.
enum class TransferMethod {
    kBoundingBox,  // the paper's: displacements scaled per axis by the two bounding boxes (`ratio`)
    kDeformation,  // deformation transfer (deformation_transfer.h): the base's per-triangle deformation
                   // gradients fitted on the target's own triangles; the stable vertices are anchored to
                   // their box-scaled displacements. Needs the 9,648-vertex corresponded mesh.
};

struct TransferOptions {
    BoxRatio ratio = BoxRatio::kTargetOverBase;
    FitVertices fit = FitVertices::kStableRegions;
    TransferMethod method = TransferMethod::kBoundingBox;
    DeformationTransferOptions deformation;
    // Where a transferred pose folds on the target's own neutral (its eye slivers and nostrils are not
    // the base's), the folds are refilled from the rest of the pose (displacement_fill.h,
    // repair_folds); only on the 9,648-vertex corresponded mesh. passes = 0 keeps the raw transfer.
    FoldRepairOptions fold_repair;
};

// "box" or "deformation"; nullopt for anything else.
std::optional<TransferMethod> parse_transfer_method(std::string_view name);
const char* transfer_method_name(TransferMethod method);

// Per-axis extent (max - min) of the rows of V: (X, Y, Z) in V's units.
Eigen::Vector3d bounding_box_extent(const Positions& V);

// The per-axis displacement factor for a transfer from a face of extent `base` to one of `target`.
// Throws Error(kInvalidArgument) for a non-positive extent.
Eigen::Vector3d box_scale(const Eigen::Vector3d& base, const Eigen::Vector3d& target, BoxRatio ratio);

// The rigid motion taking `moving` onto `fixed` (corresponded, same vertex count): fixed ~ T * moving.
// Throws Error(kInvalidArgument) for mismatched sizes, or kStableRegions on a mesh that is not the
// 9,648-vertex corresponded mesh.
Eigen::Isometry3d fit_corresponded(const Positions& moving, const Positions& fixed, FitVertices fit);

struct TransferResult {
    PoseBasis target;  // the target's neutral (its own frame) and the transferred displacements (same frame)
    Eigen::Isometry3d target_to_base = Eigen::Isometry3d::Identity();  // base ~ T * target
    Eigen::Vector3d scale{1, 1, 1};  // per-axis factor applied to the base displacements (base frame)
    std::vector<int> folded_before_repair;  // per pose, the folds of the transfer before options.fold_repair
};

// The base's poses on `target_neutral` (#V x 3 mm, any frame, in correspondence with base.neutral).
// Bounding box: for pose k, M_target = R^T (scale (.) M_base), with R the rotation of target_to_base, so
// that target_neutral + a M_target is the target making the pose, in its own frame. Deformation: the
// same R^T applied to the displacements deformation transfer finds in the base's frame (the target's
// system factorised once, one solve per pose). Throws Error(kInvalidArgument) for an invalid basis, a
// vertex count that differs, or kDeformation on another mesh than the 9,648-vertex corresponded one.
TransferResult transfer_poses(const PoseBasis& base, const Positions& target_neutral, const TransferOptions& options = {});

struct AverageBaseOptions {
    BoxRatio ratio = BoxRatio::kTargetOverBase;  // how each subject's displacements go to the common box
    FitVertices fit = FitVertices::kStableRegions;
    int procrustes_iterations = 3;  // alignments to the running mean (generalised Procrustes)
    // Where the mean pose folds on the mean neutral (the people's slivers disagree there), its folds are
    // refilled from the rest of the pose (repair_folds), all but those at least half the subjects fold in
    // that pose (and their neighbours); only on the 9,648-vertex corresponded mesh. passes = 0 keeps the
    // plain mean.
    FoldRepairOptions fold_repair;
};

// The average-expression base: the subjects' neutrals rigidly aligned to their mean (in subjects[0]'s
// frame), the mean neutral, and per pose the mean of every subject's displacements rotated into that
// frame and scaled from its own bounding box to the mean neutral's, its folds repaired (options). Poses are those of subjects[0]; every
// subject must have each of them. Throws Error(kInvalidArgument) for no subjects, differing vertex
// counts, or a subject missing a pose (named).
PoseBasis average_pose_basis(const std::vector<PoseBasis>& subjects, const AverageBaseOptions& options = {});

// The subjects' faces aligned to their mean by generalised Procrustes (rigid), and the mean: the mean is
// in faces[0]'s frame. Throws Error(kInvalidArgument) for no faces or differing vertex counts.
struct ProcrustesMean {
    Positions mean;                                  // #V x 3
    std::vector<Eigen::Isometry3d> face_to_mean;     // per face: mean frame ~ T * face
};
ProcrustesMean procrustes_mean(const std::vector<Positions>& faces, FitVertices fit, int iterations = 3);

}  // namespace facestation::processing
