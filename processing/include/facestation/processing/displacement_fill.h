// Reliable displacements: a reliability per vertex of a displacement matrix from what the
// correspondence already knows, and the unreliable vertices' displacements filled from their reliable
// neighbours. A vertex is unreliable where its projection fell back (a hole or a miss), where it lies
// off its scan (over a dropout hole the subdivided position is kept), where the scan is hit at a
// grazing angle (a nostril wall, an eyelid's edge), where its displacement jumps against its neighbours'
// or against the Loop subdivision of the coarser level's displacements (a projection that landed on
// another sheet of surface), and, partly, at the 48 landmarks (clicked separately in each scan). The
// fill minimises a confidence-weighted graph Laplacian with the reliable vertices fixed, so a projection
// jump never reaches an animation, and the filled matrix equals the raw one wherever the raw one is
// trusted. Pure computation on the 9,648-vertex corresponded mesh (any mesh for the fill itself).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/processing/mesh_quality.h"
#include "facestation/processing/surface_query.h"

namespace facestation::processing {

// Why a vertex is not trusted (bits of VertexReliability::reasons).
enum class UnreliableReason : std::uint8_t {
    kFallback = 1,          // its projection fell back (correspondence or refinement flag), in either scan
    kHole = 2,              // farther than hole_distance_mm from its scan, in either scan
    kGrazing = 4,           // the scan's normal under it turns more than grazing_angle_deg from the mesh's
    kNeighbourJump = 8,     // its displacement differs from its neighbours' mean by more than neighbour_jump_mm (+ relative)
    kSubdivisionJump = 16,  // ... from the Loop subdivision of the coarser level's by more than subdivision_jump_mm (+ relative)
    kLandmark = 32,         // one of the 48 clicked landmarks (partly trusted)
    kNearUnreliable = 64,   // within grow_rings of an untrusted vertex (partly trusted)
    kFold = 128,            // a corner of a triangle the fill still found folded (fill_displacements)
};
inline constexpr int kUnreliableReasonCount = 8;

struct ReliabilityOptions {
    double hole_distance_mm = 0.5;
    double grazing_angle_deg = 60.0;
    double neighbour_jump_mm = 1.0;
    double subdivision_jump_mm = 1.5;
    // Both jump thresholds grow by this share of the vertex's own displacement: a smooth motion's second
    // differences scale with it (a lip corner moving 16 mm bends more), a projection jump does not.
    double relative_jump = 0.1;
    double landmark_confidence = 0.5;
    int grow_rings = 1;
    double near_confidence = 0.5;
};

// What one corresponded scan tells about its vertices. Every pointer may be null (that test is skipped).
struct ScanEvidence {
    const Positions* V = nullptr;                 // the corresponded mesh, #V x 3, its scan's frame
    const std::vector<char>* fallback = nullptr;  // per vertex: 1 where the projection fell back
    const SurfaceQuery* scan = nullptr;           // the raw scan the mesh was projected onto (same frame)
};

struct VertexReliability {
    Eigen::VectorXd confidence;          // per vertex, 0 (untrusted) .. 1 (trusted)
    std::vector<std::uint8_t> reasons;   // per vertex: UnreliableReason bits
    int untrusted = 0;                   // vertices with confidence 0
    int partly = 0;                      // vertices with 0 < confidence < 1
    std::array<int, kUnreliableReasonCount> per_reason{};  // vertices per reason, in bit order
};

// `displacement` is the raw matrix (#V x 3, mm, the neutral's frame) on topology F. The jump tests use
// the Loop subdivision of the 9,648-vertex corresponded mesh and need it; on other meshes they use the
// neighbours only. Throws Error(kInvalidArgument) for shapes that differ or options out of range.
VertexReliability vertex_reliability(const Triangles& F, const Positions& displacement, const ScanEvidence& neutral,
                                     const ScanEvidence& expression, const ReliabilityOptions& options = {});

struct FillOptions {
    // A partly trusted vertex (0 < c < 1) is held to its own displacement with weight
    // data_weight * c / (1 - c) against its neighbours' pull (1 per edge).
    double data_weight = 1.0;
    // After a fill, the corners of triangles still folded against the neutral and fold_rings rings
    // around them (one ring more each pass) are untrusted and the fill runs again, at most this many
    // more times.
    int fold_passes = 6;
    int fold_rings = 1;
    MeshQualityOptions quality;
};

struct FilledDisplacements {
    Positions D;                    // #V x 3, the filled matrix
    VertexReliability reliability;  // as given, plus the kFold vertices of the extra passes
    int filled = 0;                 // vertices whose displacement the fill set (confidence < 1)
    int passes = 0;                 // fills run (1 + fold passes used)
};

// Fills the untrusted and partly trusted vertices of D from their neighbours; trusted vertices keep
// their rows exactly. `neutral` (#V x 3) is the face D displaces, for the fold passes. Throws
// Error(kInvalidArgument) for shapes that differ or a negative option.
FilledDisplacements fill_displacements(const Positions& neutral, const Triangles& F, const Positions& D,
                                       const VertexReliability& reliability, const FillOptions& options = {});

struct FoldRepairOptions {
    int passes = 6;  // fills at most
    int rings = 1;   // rings around a fold's corners refilled in the first pass; one more each pass
    MeshQualityOptions quality;
};

struct FoldRepair {
    Positions D;            // #V x 3, the repaired matrix (D itself where nothing folded)
    int folded_before = 0;  // folded triangles of neutral + D
    int folded_after = 0;   // ... of neutral + the repaired matrix
    int added_before = 0;   // those of them not in `keep`
    int added_after = 0;
    int passes = 0;         // fills run
    int filled = 0;         // vertices refilled
};

// The same fold passes on a matrix with no reliability of its own (a transfer's): where neutral + D
// folds, the folds' corners and rings around them are filled from the rest of D by the cotangent
// Laplacian on the neutral; every other row stays exactly. Folds of the triangles in `keep`
// (increasing ids: the base pose's own folds, which its transfer onto itself must give back) are left
// alone. Throws Error(kInvalidArgument) for shapes that differ, an index out of range, `keep` not
// increasing or a negative option.
FoldRepair repair_folds(const Positions& neutral, const Triangles& F, const Positions& D, const FoldRepairOptions& options = {},
                        const std::vector<int>& keep = {});

}  // namespace facestation::processing
