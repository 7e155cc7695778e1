// What a simulated VIVID 910-style scan gives, and nothing more: the organized range image, the
// registered colour image and the triangulated raw mesh. Exactly what the real device would hand to
// capture/processing; the truth behind it is in scan_truth.h, kept apart.
//
// Scanner frame (mm): camera pinhole at the origin looking along -z, +x to the image's right, +y up
// (so z < 0 in front of the scanner, as in the FRGC .abs files of this scanner family); the laser
// origin is at (0, baseline, 0). Image row 0 is the top row.
#pragma once

#include <cstdint>
#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/core/range_image.h"

namespace facestation::sim {

// The range and colour images are the core vocabulary types (the device layer and processing use them).
using RangeImage = facestation::RangeImage;
using ColourImage = facestation::ColourImage;

struct Scan {
    RangeImage range;
    ColourImage colour;
    // Raw mesh of the face region: one vertex per valid range sample on the face (scanner frame, mm),
    // triangles between grid neighbours (counter-clockwise seen from the scanner), per-vertex colour from
    // the colour image and uv = ((col + 0.5) / width, 1 - (row + 0.5) / height) into it.
    Mesh raw;
    std::vector<int> raw_pixel;      // per raw vertex: its range pixel (row * width + col)
};

}  // namespace facestation::sim
