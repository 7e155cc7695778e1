// What a Vivid-style range scanner delivers: the organized range image and the registered colour
// image. Shared vocabulary of the simulator, the device layer and processing (none of which may
// depend on the others for it).
//
// Scanner frame (mm): camera pinhole at the origin looking along -z, +x to the image's right, +y up
// (so z < 0 in front of the scanner, as in the FRGC .abs files of this scanner family); the laser
// origin is at (0, baseline, 0). Image row 0 is the top row.
#pragma once

#include <cstdint>
#include <vector>

namespace facestation {

// The organized range image: one sample per pixel of the range grid (640 x 480 FINE, 320 x 240 FAST).
struct RangeImage {
    int width = 0;
    int height = 0;
    std::vector<float> xyz;           // width x height x 3, mm, scanner frame; 0 where invalid
    std::vector<std::uint8_t> valid;  // width x height, 1 = measured

    std::size_t pixel(int row, int col) const {
        return static_cast<std::size_t>(row) * static_cast<std::size_t>(width) + static_cast<std::size_t>(col);
    }
    std::size_t valid_count() const;
};

// 24-bit colour image, row-major RGB, row 0 at the top.
struct ColourImage {
    int width = 0;
    int height = 0;
    std::vector<std::uint8_t> rgb;  // width x height x 3
};

}  // namespace facestation
