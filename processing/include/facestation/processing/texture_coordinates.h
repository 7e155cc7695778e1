// Texture coordinates of a corresponded mesh into its scan's registered colour image, computed once
// when the scan is corresponded and stored with the mesh, so that nothing downstream meshes a raw scan
// again to texture a face. Each vertex is projected through the scanner's camera, which the organized
// range image itself gives (every valid pixel's point lies on that pixel's ray); only a vertex the
// camera cannot see takes the closest raw-scan point's uv.
#pragma once

#include <Eigen/Core>

#include "facestation/core/mesh.h"
#include "facestation/core/range_image.h"

namespace facestation::processing {

// The camera of a scan and of its registered colour image, in texture coordinates: a pinhole at the
// scanner's origin looking along -z (+x right, +y up: the scanner frame of scan_images.h), u = u0 + fu
// x / -z, v = v0 + fv y / -z, with u to the right and v up across [0, 1] (the convention of the raw
// mesh's per-pixel uv, scan_mesh.h). Free of resolution: the colour image covers the range grid's field
// of view whatever its pixel count (FINE 640 x 480 over 640 x 480, FAST over 320 x 240).
struct ScanCamera {
    double fu = 0.0, fv = 0.0, u0 = 0.5, v0 = 0.5;

    Eigen::Vector2d project(const Eigen::Vector3d& p) const;  // p in the scanner frame, z < 0
};

// The camera an organized range image was measured through: (fu, u0) fitted to the pixel columns and
// (fv, v0) to the rows by linear least squares over the valid pixels (exact for a pinhole device: the
// range noise slides a point along its ray). Throws Error(kInvalidArgument) for fewer than 6 valid
// pixels in front of the camera, or pixels that span no width or height.
ScanCamera scan_camera(const RangeImage& range);

struct ProjectionOptions {
    // A vertex is hidden from the camera where the range pixel it projects to holds a point nearer the
    // camera by more than this (the nose wing in front of a nostril's inside, mm).
    double occlusion_mm = 3.0;
};

// Per vertex of `V` (#V x 3, mm, the scan's frame), its projection through `camera` (from `range`,
// scan_camera), so that a vertex over a laser dropout (dark brows, whose colour the camera still sees)
// takes the colour under it rather than that of the dropout's edge. A vertex hidden from the camera
// (options) takes the closest point's uv on `raw` instead (the overload below). Throws
// Error(kInvalidArgument) when `raw` has no uv or a vertex lies behind the camera.
TexCoords texture_coordinates(const ScanCamera& camera, const RangeImage& range, const Mesh& raw, const Positions& V,
                              const ProjectionOptions& options = {});

// Per vertex of `V` (points on or near `raw`), the uv of the closest point on `raw` interpolated in
// that raw triangle. `raw` must carry one uv per vertex (scan_mesh.h gives every range pixel the uv of
// its centre in the registered colour image). Throws Error(kInvalidArgument) when it has none. Over a
// dropout hole the closest point is on the hole's edge: the vertex takes the edge's colour (what broke
// the brows into dashes before texturing by projection).
TexCoords texture_coordinates(const Mesh& raw, const Positions& V);

}  // namespace facestation::processing
