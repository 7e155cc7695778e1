// PNG reading and writing for colour images (scanner, camera, renders, contact sheets) (OpenCV's codecs,
// kept out of this header; OpenCV exceptions become facestation::Error here).
#pragma once

#include <filesystem>
#include <string>

#include "facestation/core/range_image.h"

namespace facestation {

// PNG bytes of an RGB image. Throws Error(kInvalidArgument) for an empty or inconsistent image.
std::string encode_png(const ColourImage& image);

// Writes a PNG atomically. Throws Error(kIo) naming the path.
void write_png(const std::filesystem::path& path, const ColourImage& image);

// Decodes PNG (or any format OpenCV reads) bytes to RGB. Throws Error(kCorrupt) naming `source_name`.
ColourImage decode_png(const std::string& bytes, const std::string& source_name);

// Reads a PNG (any channel count, converted to RGB). Throws Error(kNotFound/kCorrupt) naming the path.
ColourImage read_png(const std::filesystem::path& path);

}  // namespace facestation
