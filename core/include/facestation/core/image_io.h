// PNG reading and writing for colour images (scanner, camera, renders, contact sheets) (OpenCV's codecs,
// kept out of this header; OpenCV exceptions become facestation::Error here).
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

#include "facestation/core/range_image.h"

namespace facestation {

// PNG bytes of an RGB image. Throws Error(kInvalidArgument) for an empty or inconsistent image.
std::string encode_png(const ColourImage& image);

// Writes a PNG atomically. Throws Error(kIo) naming the path.
void write_png(const std::filesystem::path& path, const ColourImage& image);

// Limits of the decoder, checked on the header before anything is decoded (the station's camera is
// 640 x 480; a 24-megapixel photo fits).
inline constexpr std::uint64_t kMaxImageSide = 16384;
inline constexpr std::uint64_t kMaxImagePixels = 40'000'000;
inline constexpr std::size_t kMaxImageFileBytes = std::size_t{256} << 20;  // 256 MiB

// Decodes PNG or JPEG bytes to RGB. Throws Error(kCorrupt) naming `source_name` for another format or a
// damaged image, Error(kInvalidArgument) for one larger than the limits.
ColourImage decode_png(const std::string& bytes, const std::string& source_name);

// Reads a PNG (any channel count, converted to RGB). Throws Error(kNotFound/kCorrupt) naming the path.
ColourImage read_png(const std::filesystem::path& path);

}  // namespace facestation
