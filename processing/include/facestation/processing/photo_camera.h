// A colour image's view of a scan, for what works on photos (reconstruction.h, the simulator's photo
// data): the pinhole camera (frame: the scanner's, looking along -z, +y up; p maps to (cx + f p.x / -p.z,
// cy - f p.y / -p.z) pixels, row 0 at the top), fitted to point/pixel pairs, and where a mesh's vertices
// fall in an image registered with a raw scan. Geometry only: no photo library.
#pragma once

#include <Eigen/Core>

#include "facestation/core/mesh.h"
#include "facestation/processing/landmarks_2d.h"

namespace facestation::processing {

struct PinholeCamera {
    int width = 0;
    int height = 0;
    double focal_px = 0.0;
    double cx = 0.0;
    double cy = 0.0;

    Eigen::Vector2d project(const Eigen::Vector3d& p) const;  // p in the camera frame, z < 0
};

// Where each of V's vertices falls in a colour image registered with a raw scan whose uv are the
// registration (sim/scan.h, scan_mesh.h): the uv of the closest raw-surface point, as pixels. The
// station does not store the camera's intrinsics; the uv carry the registration. #V x 2.
// Throws Error(kInvalidArgument) when the raw mesh has no uv.
Pixels registered_pixels(const Mesh& raw_with_uv, const Positions& V, int image_width, int image_height);
// The pixels of texture coordinates (v up, row 0 of the image at v = 1) in an image of that size:
// registered_pixels of a mesh whose uv were already computed (texture_coordinates.h). #uv x 2.
Pixels uv_pixels(const TexCoords& uv, int image_width, int image_height);

// The pinhole camera that best explains 3D -> 2D pairs (linear least squares in f, cx, cy). Throws
// Error(kInvalidArgument) for fewer than 6 pairs or points behind the camera.
PinholeCamera fit_pinhole(const Positions& points, const Pixels& pixels, int width, int height);

}  // namespace facestation::processing
