// Deformation transfer (Sumner and Popovic 2004) between two faces in correspondence (same vertex
// order and triangles, e.g. the 9,648-vertex corresponded mesh): each pose of the base is read as one
// deformation gradient per triangle, Q = [e1' e2' n'] [e1 e2 n]^-1 (edges and scaled normal of the
// posed and the neutral triangle), and the target's posed vertices x are the least-squares fit of
// those gradients on the target's own triangles: minimise sum_t area_t |(X_t - Q_t E_t) E_t^+|^2 over
// the target's edges E_t, a cotangent-Laplacian system with a handful of anchor vertices fixing the
// translation. The matrix depends only on the target's neutral, so it is factorised once per target and
// each pose costs one sparse solve with three right-hand sides. Both neutrals must be in one frame
// (transfer.h aligns them); results are in that frame.
#pragma once

#include <memory>
#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/processing/nonrigid_refinement.h"

namespace facestation::processing {

struct DeformationTransferOptions {
    // Weight of each anchor vertex on its given displacement, in units of the gradient term's (which is
    // dimensionless: a cotangent weight per edge is about 1). Small: anchors only fix the translation,
    // which the gradients leave free; the gradients decide the shape.
    double anchor_weight = 0.01;
    SparseSolver solver = SparseSolver::kSimplicialLdlt;  // kSimplicialLdlt or kCholmodSupernodal
    // A base triangle whose shape quality (4 sqrt(3) area / sum of squared edges; 1 equilateral, the
    // corresponded mesh's typical 0.6-0.9) is under this is a sliver (a lid margin, a fallback): its own
    // gradient would blow the scan's noise up (single scanned bases gave 59 mm mean errors without the
    // guard), so it borrows its neighbours' mean gradient. 0 keeps every triangle's own (exact on itself).
    double sliver_shape = 0.1;
};

class DeformationTransfer {
public:
    // `base_neutral` and `target_neutral` (#V x 3 mm, one frame) on triangles F; `anchors`: vertex ids
    // whose displacement each transfer is given (at least one). Factorises the target's system. Throws
    // Error(kInvalidArgument) for shapes that differ, an index out of range, no anchors, a bad option,
    // and Error(kInternal) if the factorisation fails.
    DeformationTransfer(const Positions& base_neutral, const Positions& target_neutral, const Triangles& F, std::vector<int> anchors,
                        const DeformationTransferOptions& options = {});
    ~DeformationTransfer();
    DeformationTransfer(DeformationTransfer&&) noexcept;
    DeformationTransfer& operator=(DeformationTransfer&&) noexcept;

    // The target's displacement (#V x 3, the neutrals' frame) for the base's `base_displacement`
    // (#V x 3, same frame); `anchor_displacement` (#anchors x 3) is what the anchors should move.
    // Throws Error(kInvalidArgument) for shapes that differ.
    Positions transfer(const Positions& base_displacement, const Positions& anchor_displacement) const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace facestation::processing
