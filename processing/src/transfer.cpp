// Transfer of poses to a neutral-only face and the average-expression base (see transfer.h).
#include "facestation/processing/transfer.h"

#include <algorithm>
#include <string>

#include "facestation/core/error.h"
#include "facestation/processing/correspondence.h"
#include "facestation/processing/face_regions.h"
#include "facestation/processing/rigid_alignment.h"

namespace facestation::processing {

namespace {

[[noreturn]] void invalid(const std::string& message) { throw_error(ErrorCode::kInvalidArgument, message); }

Positions rows_of(const Positions& V, const std::vector<int>& ids) {
    Positions out(static_cast<Eigen::Index>(ids.size()), 3);
    for (std::size_t i = 0; i < ids.size(); ++i) out.row(static_cast<Eigen::Index>(i)) = V.row(ids[i]);
    return out;
}

// The rotation of T applied to every row of a displacement matrix (vectors: no translation).
Positions rotated(const Eigen::Matrix3d& R, const Positions& M) { return M * R.transpose(); }

Positions scaled(const Positions& M, const Eigen::Vector3d& s) {
    Positions out = M;
    out.col(0) *= s.x();
    out.col(1) *= s.y();
    out.col(2) *= s.z();
    return out;
}

// The fold repair of every transferred pose on the target's neutral (the corresponded mesh only: other
// meshes come without their triangles). The base pose's own folds are kept: the repair removes what the
// transfer added, and a face transferred onto itself stays itself.
void repair(const PoseBasis& base, const TransferOptions& options, TransferResult& r) {
    r.folded_before_repair.clear();
    if (r.target.neutral.rows() != kTableOne[4].vertices) return;
    const Triangles& F = corresponded_triangles();
    for (std::size_t k = 0; k < r.target.displacements.size(); ++k) {
        Positions& M = r.target.displacements[k];
        // The base's folds, the triangles it turns nearly as far, and their neighbours: around a fold of
        // its own a pose may fold one triangle more or less after a transfer that is exact up to rounding
        // (or up to the sliver guard).
        MeshQualityOptions near = options.fold_repair.quality;
        near.fold_angle_deg = std::max(1.0, near.fold_angle_deg - 10.0);
        const std::vector<int> folded = measure_mesh_quality(base.neutral, base.neutral + base.displacements[k], F, near).folded_ids;
        std::vector<char> corner(static_cast<std::size_t>(base.neutral.rows()), 0);
        for (const int f : folded)
            for (int c = 0; c < 3; ++c) corner[static_cast<std::size_t>(F(f, c))] = 1;
        std::vector<int> own;
        for (Eigen::Index f = 0; f < F.rows(); ++f)
            if (corner[static_cast<std::size_t>(F(f, 0))] || corner[static_cast<std::size_t>(F(f, 1))] || corner[static_cast<std::size_t>(F(f, 2))])
                own.push_back(static_cast<int>(f));
        FoldRepair fixed = repair_folds(r.target.neutral, F, M, options.fold_repair, own);
        r.folded_before_repair.push_back(fixed.folded_before);
        M = std::move(fixed.D);
    }
}

// The average base's fold repair on its mean neutral (the corresponded mesh only). The mean of the
// people's displacements folds where their slivers disagree (no one's skin folds there: 12 folds in the
// worst average-base joy carried onto the target, which a transfer keeps as the base's own). A fold that
// at least half the subjects make in that pose on their own neutrals (turned nearly as far, as in
// repair() above) is the face's: the lids of exact simulated people closing fold their slivers, and
// the mean must keep that motion. Those triangles and their neighbours are kept.
void repair_average(const std::vector<PoseBasis>& subjects, const AverageBaseOptions& options, PoseBasis& avg) {
    if (avg.neutral.rows() != kTableOne[4].vertices || options.fold_repair.passes == 0) return;
    const Triangles& F = corresponded_triangles();
    MeshQualityOptions near = options.fold_repair.quality;
    near.fold_angle_deg = std::max(1.0, near.fold_angle_deg - 10.0);
    for (std::size_t k = 0; k < avg.names.size(); ++k) {
        std::vector<int> folding(static_cast<std::size_t>(F.rows()), 0);  // per triangle: subjects folding it
        for (const PoseBasis& s : subjects) {
            const std::size_t j = static_cast<std::size_t>(std::find(s.names.begin(), s.names.end(), avg.names[k]) - s.names.begin());
            for (const int f : measure_mesh_quality(s.neutral, s.neutral + s.displacements[j], F, near).folded_ids) ++folding[static_cast<std::size_t>(f)];
        }
        std::vector<char> corner(static_cast<std::size_t>(avg.neutral.rows()), 0);
        for (Eigen::Index f = 0; f < F.rows(); ++f)
            if (2 * folding[static_cast<std::size_t>(f)] >= static_cast<int>(subjects.size()))
                for (int c = 0; c < 3; ++c) corner[static_cast<std::size_t>(F(f, c))] = 1;
        std::vector<int> shared;
        for (Eigen::Index f = 0; f < F.rows(); ++f)
            if (corner[static_cast<std::size_t>(F(f, 0))] || corner[static_cast<std::size_t>(F(f, 1))] || corner[static_cast<std::size_t>(F(f, 2))])
                shared.push_back(static_cast<int>(f));
        avg.displacements[k] = repair_folds(avg.neutral, F, avg.displacements[k], options.fold_repair, shared).D;
    }
}

}  // namespace

Eigen::Vector3d bounding_box_extent(const Positions& V) {
    if (V.rows() == 0) return Eigen::Vector3d::Zero();
    return (V.colwise().maxCoeff() - V.colwise().minCoeff()).transpose();
}

Eigen::Vector3d box_scale(const Eigen::Vector3d& base, const Eigen::Vector3d& target, BoxRatio ratio) {
    if (!(base.minCoeff() > 0.0) || !(target.minCoeff() > 0.0))
        invalid("transfer: bounding boxes must have positive extent on every axis");
    switch (ratio) {
        case BoxRatio::kNone: return Eigen::Vector3d::Ones();
        // Reading A of the paper's equations (4)-(6), the one kept as default: a face scaled by s makes
        // expressions whose
        // displacements are also scaled by s, so a bigger target needs bigger displacements (and a
        // uniformly scaled copy is reproduced exactly). Against simulated people's own expressions
        // (transfer_accuracy_test, mean mm over 90 pairs) where expressions scale with the face: A 0.149,
        // unscaled 0.222, B 0.360, A first for every pose; B, shrinking displacements for a bigger face,
        // is worse than not scaling at all. With personal expression styles on top all three err by
        // ~1.4 mm (the style, not the size, dominates) and A is still first (1.392 / 1.393 / 1.423).
        case BoxRatio::kTargetOverBase: return target.cwiseQuotient(base);
        // Reading B (the equations as the text extraction prints them), kept for the comparison.
        case BoxRatio::kBaseOverTarget: return base.cwiseQuotient(target);
    }
    return Eigen::Vector3d::Ones();
}

Eigen::Isometry3d fit_corresponded(const Positions& moving, const Positions& fixed, FitVertices fit) {
    if (moving.rows() != fixed.rows())
        invalid("rigid fit of corresponded faces: " + std::to_string(moving.rows()) + " and " +
                std::to_string(fixed.rows()) + " vertices");
    if (fit == FitVertices::kAll) return rigid_fit(moving, fixed);
    if (moving.rows() != kTableOne[4].vertices)
        invalid("rigid fit on the stable regions needs the " + std::to_string(kTableOne[4].vertices) +
                "-vertex corresponded mesh, got " + std::to_string(moving.rows()) + " vertices");
    // Forehead, temples and nose bridge: what a not-quite-relaxed neutral (lips apart, a slight smile)
    // leaves in place. Between true neutrals of different people it fits as well as all vertices do
    // (transfer_accuracy_test: 0.149 against 0.147 mm, 1.392 against 1.396 mm with personal styles).
    static const std::vector<int> stable = stable_vertices();
    return rigid_fit(rows_of(moving, stable), rows_of(fixed, stable));
}

std::optional<TransferMethod> parse_transfer_method(std::string_view name) {
    if (name == "box") return TransferMethod::kBoundingBox;
    if (name == "deformation") return TransferMethod::kDeformation;
    return std::nullopt;
}

const char* transfer_method_name(TransferMethod method) {
    return method == TransferMethod::kDeformation ? "deformation" : "box";
}

TransferResult transfer_poses(const PoseBasis& base, const Positions& target_neutral, const TransferOptions& options) {
    validate_pose_basis(base);
    if (target_neutral.rows() != base.neutral.rows())
        invalid("transfer: the target has " + std::to_string(target_neutral.rows()) + " vertices, the base " +
                std::to_string(base.neutral.rows()) + " (both must be in the same correspondence)");
    TransferResult r;
    r.target_to_base = fit_corresponded(target_neutral, base.neutral, options.fit);
    // Extents in the base frame after alignment: measured in the target's own frame a turned head would
    // inflate them (the paper's alignment order, step 3).
    r.scale = box_scale(bounding_box_extent(base.neutral),
                        bounding_box_extent(transformed(r.target_to_base, target_neutral)), options.ratio);
    // The displacements live in the base frame; scale them there, then turn them into the target's
    // frame (R^T), so that the target's neutral needs no move and keeps its own frame and texture.
    const Eigen::Matrix3d to_target = r.target_to_base.linear().transpose();
    r.target.neutral = target_neutral;
    r.target.names = base.names;
    r.target.displacements.reserve(base.displacements.size());
    if (options.method == TransferMethod::kBoundingBox) {
        for (const Positions& M : base.displacements) r.target.displacements.push_back(rotated(to_target, scaled(M, r.scale)));
        repair(base, options, r);
        return r;
    }
    if (target_neutral.rows() != kTableOne[4].vertices)
        invalid("deformation transfer needs the " + std::to_string(kTableOne[4].vertices) + "-vertex corresponded mesh, got " +
                std::to_string(target_neutral.rows()) + " vertices");
    // Everything in the base's frame: the gradients are the base's; the stable vertices (which barely
    // move) fix the translation the gradients leave free, with the box-scaled displacement there.
    static const std::vector<int> anchors = stable_vertices();
    const DeformationTransfer dt(base.neutral, transformed(r.target_to_base, target_neutral), corresponded_triangles(), anchors,
                                 options.deformation);
    for (const Positions& M : base.displacements) {
        const Positions anchored = scaled(rows_of(M, anchors), r.scale);
        r.target.displacements.push_back(rotated(to_target, dt.transfer(M, anchored)));
    }
    repair(base, options, r);
    return r;
}

ProcrustesMean procrustes_mean(const std::vector<Positions>& faces, FitVertices fit, int iterations) {
    if (faces.empty()) invalid("average: no faces");
    for (std::size_t s = 1; s < faces.size(); ++s)
        if (faces[s].rows() != faces[0].rows())
            invalid("average: face " + std::to_string(s) + " has " + std::to_string(faces[s].rows()) +
                    " vertices, face 0 " + std::to_string(faces[0].rows()));
    ProcrustesMean pm;
    pm.mean = faces[0];
    pm.face_to_mean.assign(faces.size(), Eigen::Isometry3d::Identity());
    for (int it = 0; it < std::max(1, iterations); ++it) {
        Positions sum = Positions::Zero(faces[0].rows(), 3);
        for (std::size_t s = 0; s < faces.size(); ++s) {
            pm.face_to_mean[s] = fit_corresponded(faces[s], pm.mean, fit);
            sum += transformed(pm.face_to_mean[s], faces[s]);
        }
        pm.mean = sum / static_cast<double>(faces.size());
    }
    // Each iteration may shift the mean a little; put it back into faces[0]'s frame so callers know
    // where it is.
    const Eigen::Isometry3d to_first = fit_corresponded(pm.mean, faces[0], fit);
    pm.mean = transformed(to_first, pm.mean);
    for (auto& T : pm.face_to_mean) T = to_first * T;
    return pm;
}

PoseBasis average_pose_basis(const std::vector<PoseBasis>& subjects, const AverageBaseOptions& options) {
    if (subjects.empty()) invalid("average base: no subjects");
    std::vector<Positions> neutrals;
    for (std::size_t s = 0; s < subjects.size(); ++s) {
        validate_pose_basis(subjects[s]);
        neutrals.push_back(subjects[s].neutral);
    }
    const ProcrustesMean pm = procrustes_mean(neutrals, options.fit, options.procrustes_iterations);
    const Eigen::Vector3d common = bounding_box_extent(pm.mean);
    std::vector<Eigen::Vector3d> scale(subjects.size());
    for (std::size_t s = 0; s < subjects.size(); ++s)
        scale[s] = box_scale(bounding_box_extent(transformed(pm.face_to_mean[s], neutrals[s])), common, options.ratio);
    PoseBasis avg;
    avg.neutral = pm.mean;
    for (const std::string& name : subjects[0].names) {
        Positions sum = Positions::Zero(pm.mean.rows(), 3);
        for (std::size_t s = 0; s < subjects.size(); ++s) {
            const auto& names = subjects[s].names;
            const auto it = std::find(names.begin(), names.end(), name);
            if (it == names.end()) invalid("average base: subject " + std::to_string(s) + " has no pose '" + name + "'");
            const Positions& M = subjects[s].displacements[static_cast<std::size_t>(it - names.begin())];
            // Into the mean's frame, then from this subject's box to the common one (the same reading
            // of the box ratio as a transfer from the subject to a face of the mean's size).
            sum += scaled(rotated(pm.face_to_mean[s].linear(), M), scale[s]);
        }
        avg.names.push_back(name);
        avg.displacements.push_back(sum / static_cast<double>(subjects.size()));
    }
    repair_average(subjects, options, avg);
    return avg;
}

}  // namespace facestation::processing
