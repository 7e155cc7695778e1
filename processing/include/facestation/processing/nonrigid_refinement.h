// Non-rigid refinement of an expression's correspondence: the subdivision result slides
// tangentially where skin stretches (measured on the face model), so the subject's corresponded neutral is
// deformed
// smoothly onto the raw expression scan instead, by optimal-step non-rigid ICP in the manner of Amberg,
// Romdhani and Vetter (CVPR 2007): one affine transform per template vertex, a stiffness schedule from
// stiff to loose, the 48 landmarks as a term, robust weights and a point-to-plane distance to the scan.
// Vertices over holes of the scan keep their subdivision positions and are flagged.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/core/stats.h"
#include "facestation/processing/correspondence.h"
#include "facestation/processing/surface_query.h"

namespace facestation::processing {

// Which refinement follows the correspondence of an expression (`correspond --refine`).
enum class RefineMethod { kNone, kNicp, kFlow, kBoth };
std::string_view refine_method_name(RefineMethod method);  // "none", "nicp", "flow", "both"
std::optional<RefineMethod> parse_refine_method(std::string_view name);
// Whether the method reads the scans' colour images (kFlow, kBoth).
constexpr bool refine_method_uses_colour(RefineMethod method) { return method == RefineMethod::kFlow || method == RefineMethod::kBoth; }

// The sparse factorisation of the 4n x 4n normal equations.
enum class SparseSolver { kSimplicialLdlt, kCholmodSupernodal, kConjugateGradient };

struct NonrigidOptions {
    // Stiffness alpha per level, stiff to loose (Amberg's schedule), in units of the data term's weight
    // per vertex; coordinates are centred and scaled by 100 mm inside, so the values do not depend on
    // where the face sits in the scanner frame.
    std::vector<double> stiffness{20.0, 5.0, 1.0};
    int iterations_per_level = 2;
    // Weight of the translational part of the affine transforms against the linear part (G = diag(1,1,1,gamma)).
    double gamma = 1.0;
    // Landmark term weight, per landmark in units of one vertex's data weight. Amberg et al. let it fall
    // with the stiffness (landmark_decay: beta = landmark_weight x alpha / alpha_0); here the landmark
    // targets come from the same subdivision as the template's, so they are held at full weight.
    double landmark_weight = 3000.0;
    bool landmark_decay = false;
    // The bare result as a prior: a point-to-point term to each placed vertex's subdivision position,
    // with this weight per vertex. Without it (0) the scan term alone does not say where along the
    // surface a vertex belongs, and on simulated scans the fit slid further than the bare method
    // (joy, exact landmarks: 2.3 mm mean against 1.45); with it the refinement smooths the bare
    // method's sliding with the neutral's shape as the template.
    double prior_weight = 1.0;
    // Robust weights: a scan point farther than max_distance_mm, whose normal turns more than
    // max_normal_angle_deg from the deformed template's, or that lies on the scan's border (its
    // offset not along the scan normal) gets weight 0; the others 1 / (1 + (d / robust_scale_mm)^2).
    double max_distance_mm = 4.0;
    double max_normal_angle_deg = 60.0;
    double robust_scale_mm = 1.0;
    // Put the deformed template finally onto the scan (closest point), as the subdivision's vertices
    // are. Off by default: on simulated scans snapping folded more triangles in the lips (closest
    // points jump across a rolled lip) and was 0.002-0.006 mm worse; unsnapped vertices lie within the
    // point-to-plane residual (data_mm, about 0.1-0.2 mm) of the scan.
    bool snap_to_scan = false;
    // Conjugate gradients warm-started from the previous solve: on the 38,592 x 38,592 system (9,648
    // vertices) one Cholesky factorisation took 0.95 s (SimplicialLDLT, 5.0 M non-zeros in L) or 1.2 s
    // (CHOLMOD supernodal on Debian's reference BLAS); a whole refinement took 0.97 s of CPU with CG,
    // 4.7 s with SimplicialLDLT and 4.4 s with CHOLMOD, for the same result (processing_bench).
    // Tolerance 1e-4 takes 0.15 s but lost the per-expression win on joy and anger.
    SparseSolver solver = SparseSolver::kConjugateGradient;
    double cg_tolerance = 1e-6;  // relative residual
};

// Throws Error(kInvalidArgument) naming the bad parameter.
void validate_nonrigid_options(const NonrigidOptions& options);

struct NonrigidResult {
    Positions V;                 // #V x 3 mm, the expression scan's frame; same order as the bare result
    std::vector<char> kept;      // per vertex: 1 if it kept its bare position (a hole of the scan, or a fallback)
    int kept_count = 0;
    int levels = 0;
    int iterations = 0;
    DistanceStats data_mm;       // point-to-plane residual of the weighted vertices after the last solve
    DistanceStats landmark_mm;   // deformed landmark vertices against their targets after the last solve
    DistanceStats moved_mm;      // how far the refinement moved the vertices from the bare result
    double factorise_ms = 0.0;   // time in the sparse factorisations
    double total_ms = 0.0;
};

// Refines `bare` (the subdivision correspondence of an expression scan; vertices in the scan's frame)
// by deforming `neutral_V` (the same subject's corresponded neutral, its own frame, same topology `F`)
// onto `scan` (the raw expression scan's BVH). The landmark targets are the bare result's first 48
// vertices (the landmarks after the same snapping and subdivision as the neutral's). Throws
// Error(kInvalidArgument) for bad options or sizes that do not match.
NonrigidResult refine_nonrigid(const Positions& neutral_V, const Triangles& F, const CorrespondenceResult& bare,
                               const SurfaceQuery& scan, const NonrigidOptions& options = {});

}  // namespace facestation::processing
