// Geometry value types shared by every module (STYLE.md section 4): plain Eigen aggregates, one row
// per element, no hidden caches. Units and frame are stated where a mesh is produced.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

namespace facestation {

using Positions = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;    // #V x 3
using Triangles = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;       // #F x 3 vertex ids
using TexCoords = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;    // #V x 2 (u, v)
using Colours = Eigen::Matrix<std::uint8_t, Eigen::Dynamic, 3, Eigen::RowMajor>; // #V x 3 RGB

// A triangle mesh. V and F are required; per-vertex colours and texture coordinates are optional
// (empty, or exactly one row per vertex). Triangles are counter-clockwise seen from outside.
struct Mesh {
    Positions V;
    Triangles F;
    Colours colours;  // empty or #V x 3
    TexCoords uv;     // empty or #V x 2

    Eigen::Index vertex_count() const { return V.rows(); }
    Eigen::Index triangle_count() const { return F.rows(); }
};

// Area-weighted vertex normals (unit length; zero for isolated vertices). #V x 3.
Positions vertex_normals(const Positions& V, const Triangles& F);

// Unit normal of every triangle (zero for degenerate ones). #F x 3.
Positions face_normals(const Positions& V, const Triangles& F);

// Undirected edges, each once as (smaller id, larger id), sorted. #E x 2.
Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor> unique_edges(const Triangles& F);

// Edges used by exactly one triangle, as they are directed in that triangle. #B x 2.
Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor> boundary_edges(const Triangles& F);

// The boundary edges chained into closed loops of vertex ids (each loop in triangle orientation).
// Loops come out longest first, ties broken by smallest vertex id, so the order is deterministic.
std::vector<std::vector<int>> boundary_loops(const Triangles& F);

// Number of undirected edges shared by more than two triangles (0 for a manifold mesh).
std::size_t non_manifold_edge_count(const Triangles& F);

// Mean length of all undirected edges (0 for a mesh without edges).
double mean_edge_length(const Positions& V, const Triangles& F);

}  // namespace facestation
