// The organized range image's lossless file format (.fsr, "FaceStation range"), shared by the simulator,
// the catalogue's raw capture files and the CLI; little-endian:
//   bytes 0-7   magic "FSRANGE1"
//   uint32      width, height
//   float32     x, y, z per pixel, row-major from the top row (width x height x 3), mm, scanner frame;
//               0 where invalid
//   uint8       validity per pixel (width x height), 1 = measured
// Floats are stored bit-exact, so a round trip gives the same bytes.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>

#include "facestation/core/range_image.h"

namespace facestation {

// The largest side a file may declare; the body must then hold exactly 16 + 13 * width * height bytes,
// checked before anything is allocated.
inline constexpr std::size_t kMaxRangeImageSide = 16384;

std::string encode_range_image(const RangeImage& image);
// Throws Error(kCorrupt) for a bad magic, size or truncated body.
RangeImage decode_range_image(const std::string& bytes, const std::string& source_name);

// Atomic write; throws Error(kIo).
void write_range_image(const std::filesystem::path& path, const RangeImage& image);
// Throws Error(kNotFound) or Error(kCorrupt), naming the path.
RangeImage read_range_image(const std::filesystem::path& path);

}  // namespace facestation
