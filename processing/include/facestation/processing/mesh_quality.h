// Mesh quality as a measured property: how many triangles of a posed mesh turn over (their normal more
// than fold_angle_deg from the same triangle's normal in the neutral) or collapse (area under
// collapse_area_ratio of the neutral's), in total and per face region. Any pose the station writes (an
// own expression, a transfer, a blend, a speech frame, a caricature, a photo avatar's pose) is judged
// against the neutral it was made from, so a count above the truth's own is a defect of the method,
// not of the face.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/processing/face_regions.h"

namespace facestation::processing {

struct MeshQualityOptions {
    double fold_angle_deg = 90.0;      // a triangle whose normal turned more than this is folded
    double collapse_area_ratio = 0.1;  // a triangle whose area fell under this share of the neutral's is collapsed
};

struct RegionQuality {
    int triangles = 0;
    int folded = 0;
    int collapsed = 0;
};

// The counts of one posed mesh. A triangle may be both folded and collapsed; triangles of (nearly)
// zero area in the neutral (under a millionth of the mean: no normal to compare) count as neither.
struct MeshQuality {
    int triangles = 0;
    int folded = 0;
    int collapsed = 0;
    // face_regions.h order (FaceRegion); a triangle belongs to the region most of its corners are in.
    // All zero unless the mesh is the 9,648-vertex corresponded mesh.
    std::array<RegionQuality, kFaceRegionCount> per_region{};
    std::vector<int> folded_ids;  // the folded triangles' ids, increasing
};

// Throws Error(kInvalidArgument) when the two vertex sets differ in shape, a triangle index is out of
// range, or an option is outside 0 < fold_angle_deg < 180, 0 <= collapse_area_ratio < 1.
MeshQuality measure_mesh_quality(const Positions& neutral, const Positions& posed, const Triangles& F,
                                 const MeshQualityOptions& options = {});

// Per triangle of F (on the 9,648-vertex corresponded mesh), its face region: the region most of its
// corners are in (three different: the first corner's).
std::vector<FaceRegion> triangle_regions(const Triangles& F);

// The JSON form kept with a matrix's provenance and printed in reports:
// {"triangles":N,"folded":N,"collapsed":N,"per_region":{"eyes":{"folded":N,"collapsed":N},...}}
// (regions with neither left out).
std::string mesh_quality_json(const MeshQuality& quality);

}  // namespace facestation::processing
