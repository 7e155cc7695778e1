// Correspondence by subdivision and projection (the paper): the 48 landmarks placed on a raw
// scan form the base mesh (74 triangles); two linear then two Loop subdivisions follow, and after each
// step every vertex the step created or moved is projected onto the scan along its vertex normal.
// The result has 9,648 vertices and 18,944 triangles in the same order for every face, so vertex i
// is the same facial point on every subject and expression (Table I of the paper).
#pragma once

#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/core/stats.h"
#include "facestation/processing/subdivision.h"
#include "facestation/processing/surface_query.h"

namespace facestation::processing {

struct CorrespondenceOptions {
    // Steps after the base mesh; the paper's sequence is linear, linear, Loop, Loop. `levels` takes the
    // first N of them (0 to 4).
    int levels = 4;
    std::vector<SubdivisionScheme> schedule{SubdivisionScheme::kLinear, SubdivisionScheme::kLinear,
                                            SubdivisionScheme::kLoop, SubdivisionScheme::kLoop};
    // The projection line reaches ray_bound_factor x (mean length of the vertex's edges) each way, and
    // for a vertex the Loop rule moved, at least smoothing_bound_factor x that move: long enough to
    // cross the subdivision's chordal error, short enough that a line beside the nose does not jump to
    // another wall (measured on the face model). Measured on simulated scans of three people in six
    // expressions
    // (exact landmarks): factor 1.5 gives a nose error of 1.2 mm mean, 4.0 gave 4.4 mm.
    double ray_bound_factor = 1.5;
    double smoothing_bound_factor = 2.0;
    double min_ray_bound_mm = 1.0;  // also the reach of a landmark's line at level 0 (at least 2 mm)
    // A hit whose surface normal turns more than this from the vertex normal is not the same sheet
    // of surface (a nostril wall, the far side of a fold) and is skipped.
    double max_normal_angle_deg = 70.0;
    // Where the line misses (a hole), the closest scan point is used if it lies within this many local
    // edge lengths; otherwise the vertex keeps its subdivided position. Either way it is flagged. 0:
    // always the subdivided position. A closest point on the hole's rim pulls the vertex sideways, by a
    // different amount in each scan; in the reference conditions (processing/README.md) 1.0 gave
    // 0.925 mm mean, 0 gave 0.855 (nose 1.08 -> 0.77, brows 0.89 -> 0.73).
    double fallback_radius_factor = 1.0;
    // The outer contour's vertices project along their normals like the interior's (a miss keeps the
    // subdivided position); the mouth opening's go to the closest point (a line along their one-sided
    // normal passes through the gap between the lips). false: both loops to the closest point, which
    // pulls a contour vertex beyond the scan's edge onto the edge (jaw 0.87 against 0.75 mm).
    bool contour_along_normal = false;
    // Level 0: a landmark within this distance of the scan goes to its closest point (a click lands on
    // the surface); one farther off moves along the base mesh's normal onto the scan within
    // min_ray_bound_mm, and one whose line misses stays where it was placed, flagged: it lies over a
    // hole (brows, whose hair the laser does not see; lid margins; the jaw beyond the scan's edge), and
    // the hole's rim is not where it is. Snapping every landmark to the closest point put the brows
    // 1.40 mm off in the reference conditions, against 0.89 this way.
    double landmark_snap_mm = 1000.0;
    // A landmark farther than this from the scan is a placement error, not clicking noise.
    double max_landmark_distance_mm = 5.0;
};

// The three projection rules measured better at the method's reference (processing/README.md): a
// landmark off the surface moves along the normal (snap within 0.5 mm), a miss keeps the subdivided
// position, the outer contour projects along the normal. The defaults above are still the rules
// before them, because the refinements' and the station's accuracy bounds were measured with those;
// `eval-correspondence --reference` and the reference test use these until they are re-measured.
inline CorrespondenceOptions with_reference_rules(CorrespondenceOptions options) {
    options.landmark_snap_mm = 0.5;
    options.fallback_radius_factor = 0.0;
    options.contour_along_normal = true;
    return options;
}

struct LevelReport {
    int level = 0;
    int vertices = 0;
    int triangles = 0;
    DistanceStats projection_mm;  // how far projection moved the vertices it moved at this level
    int fallbacks = 0;            // vertices whose line missed the scan (closest point used or kept)
};

struct CorrespondenceResult {
    Mesh mesh;                          // V: #V x 3 mm in the scan's frame; F: the refined base mesh
    std::vector<char> fallback;         // per vertex: 1 if its last projection fell back
    std::vector<LevelReport> levels;    // level 0 (landmarks snapped to the scan) .. levels
};

// Vertex and triangle counts of every level of the paper's Table I (level 0..4).
struct LevelCounts {
    int vertices;
    int triangles;
};
inline constexpr LevelCounts kTableOne[5] = {{48, 74}, {170, 296}, {636, 1184}, {2456, 4736}, {9648, 18944}};

// Runs the correspondence against a scan whose BVH is already built. `landmarks` is 48 x 3 (mm, the
// scan's frame, base-face order). Throws Error(kInvalidArgument) for bad options or a landmark farther
// than max_landmark_distance_mm from the scan (named).
CorrespondenceResult correspond(const SurfaceQuery& scan, const Positions& landmarks,
                                const CorrespondenceOptions& options = {});

// Same, building the BVH from the mesh (validated first: see validate_mesh).
CorrespondenceResult correspond(const Mesh& scan, const Positions& landmarks,
                                const CorrespondenceOptions& options = {});

}  // namespace facestation::processing
