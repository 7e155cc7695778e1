// The two refinement steps of the method (FACTS.md 8.1, 8.2): linear (midpoint) and Loop subdivision.
// Both split each triangle 1-to-4 and give V' = V + E, F' = 4F. Old vertices keep their ids; the new
// vertex of edge e gets id V + e, edges in a deterministic order, so equal input gives equal output.
#pragma once

#include "facestation/core/mesh.h"

namespace facestation::processing {

struct SubdividedMesh {
    Positions V;   // #V' x 3, same units and frame as the input
    Triangles F;   // #F' x 3, orientation kept
    // Endpoints of the parent edge of every new vertex (rows V..V'-1 of V); -1, -1 for old vertices.
    Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor> parents;
};

// Midpoint subdivision: new vertices at edge midpoints, old vertices unchanged.
SubdividedMesh linear_subdivide(const Positions& V, const Triangles& F);

// Loop subdivision with boundary rules (Loop 1987, as implemented by OpenMesh's LoopT): interior edge
// 3/8-3/8-1/8-1/8, boundary edge midpoint, interior vertex (1 - n beta) v + beta sum, boundary vertex
// 1/8-6/8-1/8 along the boundary. Both boundary loops of the base face use the boundary rules.
SubdividedMesh loop_subdivide(const Positions& V, const Triangles& F);

}  // namespace facestation::processing
