// The .fsr reader and writer (layout in range_image_io.h).
#include "facestation/core/range_image_io.h"

#include <bit>
#include <cstring>
#include <fstream>
#include <sstream>

#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"
#include "facestation/core/file_read.h"

namespace facestation {

static_assert(std::endian::native == std::endian::little, "the .fsr writer assumes a little-endian host");

namespace {
constexpr char kMagic[8] = {'F', 'S', 'R', 'A', 'N', 'G', 'E', '1'};
}

std::string encode_range_image(const RangeImage& im) {
    const std::size_t n = static_cast<std::size_t>(im.width) * static_cast<std::size_t>(im.height);
    if (im.width <= 0 || im.height <= 0 || im.xyz.size() != 3 * n || im.valid.size() != n)
        throw_error(ErrorCode::kInvalidArgument, "range image: buffers do not match its size");
    std::string out(8 + 8 + 12 * n + n, '\0');
    std::memcpy(out.data(), kMagic, 8);
    const auto w = static_cast<std::uint32_t>(im.width), h = static_cast<std::uint32_t>(im.height);
    std::memcpy(out.data() + 8, &w, 4);
    std::memcpy(out.data() + 12, &h, 4);
    std::memcpy(out.data() + 16, im.xyz.data(), 12 * n);
    std::memcpy(out.data() + 16 + 12 * n, im.valid.data(), n);
    return out;
}

RangeImage decode_range_image(const std::string& bytes, const std::string& source) {
    if (bytes.size() < 16 || std::memcmp(bytes.data(), kMagic, 8) != 0) throw_error(ErrorCode::kCorrupt, source + ": not a FaceStation range image");
    std::uint32_t w = 0, h = 0;
    std::memcpy(&w, bytes.data() + 8, 4);
    std::memcpy(&h, bytes.data() + 12, 4);
    if (w == 0 || h == 0 || w > kMaxRangeImageSide || h > kMaxRangeImageSide)
        throw_error(ErrorCode::kCorrupt, source + ": bad range image size " + std::to_string(w) + " x " + std::to_string(h) + " (at most " +
                                             std::to_string(kMaxRangeImageSide) + " a side)");
    const std::size_t n = static_cast<std::size_t>(w) * h;  // at most 2^28: no overflow below
    if (bytes.size() != 16 + 13 * n)
        throw_error(ErrorCode::kCorrupt, source + ": range image of " + std::to_string(w) + " x " + std::to_string(h) + " needs " +
                                             std::to_string(16 + 13 * n) + " bytes, the file holds " + std::to_string(bytes.size()));
    RangeImage im;
    im.width = static_cast<int>(w);
    im.height = static_cast<int>(h);
    im.xyz.resize(3 * n);
    im.valid.resize(n);
    std::memcpy(im.xyz.data(), bytes.data() + 16, 12 * n);
    std::memcpy(im.valid.data(), bytes.data() + 16 + 12 * n, n);
    for (std::uint8_t v : im.valid)
        if (v > 1) throw_error(ErrorCode::kCorrupt, source + ": validity byte other than 0 or 1");
    return im;
}

void write_range_image(const std::filesystem::path& path, const RangeImage& image) { write_file_atomically(path, encode_range_image(image)); }

RangeImage read_range_image(const std::filesystem::path& path) {
    std::error_code ec;
    const auto size = std::filesystem::file_size(path, ec);
    if (!ec && size > 16 + 13 * kMaxRangeImageSide * kMaxRangeImageSide)
        throw_error(ErrorCode::kCorrupt, path.string() + ": " + std::to_string(size) + " bytes, larger than any range image");
    return decode_range_image(read_whole_file(path, path.string() + ": no such range image"), path.string());
}

}  // namespace facestation
