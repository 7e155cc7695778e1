// From what the scanner delivers to the raw face mesh that correspondence works on:
// the organized range image is triangulated between grid neighbours (two triangles per cell whose edges
// are short against the pixel footprint, as PCL's OrganizedFastMesh does with its adaptive cut), then
// cleaned: isolated spikes removed, the largest connected piece kept, and cropped to a sphere around
// the nose tip (the point nearest the scanner) so that neck, shoulders and hair fall away.
#pragma once

#include <functional>
#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/core/range_image.h"

namespace facestation::processing {

struct ScanMeshOptions {
    double max_edge_factor = 10.0;     // an edge longer than this many pixel footprints spans a depth jump
                                       // (the face's sides at 70 degrees stretch edges about 3x; a silhouette far more)
    double spike_factor = 6.0;         // a vertex this many footprints off its neighbours' median is a spike
    double crop_radius_mm = 130.0;     // around the nose tip; 0 keeps everything
    int min_component_vertices = 200;  // the largest piece must have at least this many vertices
};

struct ScanMesh {
    Mesh mesh;               // mm, scanner frame; per-vertex colour and uv into the colour image when given
    std::vector<int> pixel;  // per vertex: its range pixel (row * width + col)
    int spikes_removed = 0;
    int vertices_before_crop = 0;
};

// The grid triangulation alone: two triangles per 2 x 2 cell whose corners all have a vertex
// (vertex_of_pixel[p] >= 0) and whose edges are all no longer than max_edge(first corner's pixel), in
// vertex ids, counter-clockwise seen from the scanner. Shared with the simulator's raw mesh.
Triangles triangulate_range_grid(const RangeImage& range, const std::vector<int>& vertex_of_pixel,
                                 const std::function<double(std::size_t pixel)>& max_edge);

// Throws Error(kInvalidArgument) for an inconsistent image, Error(kCorrupt) when no face-sized piece is
// left (an empty or all-invalid range image).
ScanMesh mesh_from_range_image(const RangeImage& range, const ColourImage* colour = nullptr,
                               const ScanMeshOptions& options = {});

}  // namespace facestation::processing
