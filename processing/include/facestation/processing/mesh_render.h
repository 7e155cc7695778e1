// Offscreen rendering of a face mesh to an RGB image, for the PNG figures and the MP4 frames of the
// animation exports (the paper's Fig. 3-5 and 8): a fixed frontal pinhole camera framing a box, Lambert
// shading with a little Blinn-Phong specular, optional per-vertex colours (heat maps of displacement
// magnitude via colour_map) and optional 3D line segments drawn over the surface (displacement vectors).
// Primary rays are cast with Embree 3 (kept inside src/); lines and PNGs use OpenCV.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "facestation/core/mesh.h"
#include "facestation/core/range_image.h"

namespace facestation::processing {

using Rgb = std::array<std::uint8_t, 3>;

// 3D segments drawn over the render, from[i] -> to[i] (same frame and units as the mesh). A segment is
// drawn only where its start point is visible (not hidden behind the surface), so vectors on the far
// side of a nose do not show through it.
struct LineSegments {
    Positions from;        // #S x 3
    Positions to;          // #S x 3
    Rgb colour{20, 20, 20};
    double width_px = 1.0;
    double head_px = 0.0;  // > 0: an arrowhead this long (pixels, at most half the segment) at each `to` end
};

struct RenderOptions {
    int width = 640;
    int height = 480;
    // The box the camera frames (mesh frame): give the same box to every frame of an animation so the
    // camera stays put; default: the mesh's bounding box.
    std::optional<Eigen::AlignedBox3d> framing;
    double margin = 0.08;              // extra room around the box, as a fraction of its size
    double vertical_fov_deg = 25.0;
    // The camera looks along -z from +z (frontal: the face model's and glTF's +z points out of the face).
    Rgb background{235, 235, 238};
    Rgb base_colour{205, 160, 140};    // surface colour where the mesh has no per-vertex colours
    Eigen::Vector3d light_direction{-0.4, 0.5, 1.0};  // towards the key light, camera frame (normalised)
    double ambient = 0.25;
    double diffuse = 0.75;
    double specular = 0.15;
    double shininess = 40.0;
    int threads = 2;                   // rows are split among this many threads (>= 1)
};

// Renders `mesh` (uses mesh.colours when it has #V rows). Throws Error(kInvalidArgument) for an empty
// mesh, an out-of-range triangle index, colours that are neither empty nor #V rows, a size outside
// 1..8192, a degenerate framing box, or segments whose from/to differ in shape.
ColourImage render_mesh(const Mesh& mesh, const RenderOptions& options = {}, const LineSegments& lines = {});

// Colours for scalar values, linearly mapped from [lo, hi] (clamped) through OpenCV's Turbo colour map
// (blue = lo, red = hi). #values x 3. Throws Error(kInvalidArgument) unless hi > lo.
Colours colour_map(const Eigen::VectorXd& values, double lo, double hi);

// Heat-map colours of displacement magnitude per vertex (|row| of a #V x 3 displacement matrix), from 0
// to max_mm (<= 0: the largest magnitude, so the map uses its full range).
Colours displacement_colours(const Positions& displacement, double max_mm = 0.0);

// PNG files of renders: core/image_io.h (encode_png, write_png).

}  // namespace facestation::processing
