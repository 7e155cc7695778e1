// The two refinement steps of the method: linear (midpoint) and Loop (Loop 1987) subdivision.
// Both split each triangle 1-to-4 and give V' = V + E, F' = 4F. Old vertices keep their ids; the new
// vertex of edge e gets id V + e (edges sorted by their vertex ids), so equal input gives equal output.
//
// Both schemes are linear in the positions, so a step is a sparse stencil matrix S with V' = S V that
// depends only on the topology. The station subdivides the same base topology for every face, so the
// stencils are built once and reused (see correspondence.cpp).
#pragma once

#include <Eigen/SparseCore>

#include "facestation/core/mesh.h"

namespace facestation::processing {

enum class SubdivisionScheme { kLinear, kLoop };

struct SubdivisionStencil {
    Triangles F;                                              // #F' = 4 #F triangles
    Eigen::SparseMatrix<double, Eigen::RowMajor> S;           // #V' x #V: V' = S * V
    Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor> parents;  // parent edge of each vertex; -1 for old ones
};

// The stencil of one step on topology F over vertex_count vertices.
// Linear: new vertices at edge midpoints, old vertices unchanged.
// Loop (Loop 1987, the rules of OpenMesh's LoopT, which the tests compare against): interior edge
// 3/8-3/8-1/8-1/8, boundary edge midpoint, interior vertex (1 - alpha) v + alpha/n sum q with
// alpha = (40 - (3 + 2 cos(2 pi / n))^2) / 64, boundary vertex 1/8-6/8-1/8 along the boundary.
// Throws Error(kInvalidArgument) for a non-manifold topology.
SubdivisionStencil subdivision_stencil(const Triangles& F, Eigen::Index vertex_count, SubdivisionScheme scheme);

struct SubdividedMesh {
    Positions V;
    Triangles F;
    Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor> parents;
};

// One step applied to a mesh (builds the stencil each call).
SubdividedMesh linear_subdivide(const Positions& V, const Triangles& F);
SubdividedMesh loop_subdivide(const Positions& V, const Triangles& F);

}  // namespace facestation::processing
