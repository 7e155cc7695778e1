// A regular resampling of a surface: an orthographic "scan" along -z on a square grid, triangulated
// between neighbouring samples. Gives a raw-scan-like mesh with a tessellation unrelated to the
// source's, and per sample the source triangle and barycentric coordinates it came from (ground truth).
#pragma once

#include <vector>

#include "facestation/core/mesh.h"

namespace facestation::sim {

struct ResamplingOptions {
    double spacing_mm = 0.75;        // grid step in x and y
    double max_depth_step_mm = 4.0;  // neighbours further apart in z are not joined (silhouettes)
};

struct ResampledSurface {
    Mesh mesh;                          // mm, same frame as the source; triangles face +z
    std::vector<int> source_triangle;   // per vertex
    Positions barycentric;              // per vertex: weights of the source triangle's corners (sum 1)
};

// Samples `V, F` (any frame with the face towards +z). Throws Error(kInvalidArgument) for a spacing <= 0.
ResampledSurface resample_regular(const Positions& V, const Triangles& F, const ResamplingOptions& options = {});

// Resamples a surface on a regular grid in its texture domain: grid point (i, j) at uv = (i, j) / n is
// mapped to 3D through the triangle whose texture triangle contains it; neighbouring samples form two
// triangles per cell. Unlike the frontal resampling this leaves no holes where the surface turns away
// (under the nose, the sides of the face), only where the surface itself has them. `UV` is #UV x 2 and
// `FUV` gives each triangle's corner uv ids (a single chart, as the ICT face area is). Triangles are
// oriented like the source's.
ResampledSurface resample_in_texture_space(const Positions& V, const Triangles& F, const TexCoords& UV,
                                           const Triangles& FUV, int grid_cells_per_unit);

}  // namespace facestation::sim
