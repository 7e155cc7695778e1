// encode_png(), write_png(), read_png() on OpenCV's imgcodecs.
#include "facestation/core/image_io.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"
#include "facestation/core/file_read.h"

namespace facestation {

std::string encode_png(const ColourImage& image) {
    if (image.width <= 0 || image.height <= 0 ||
        image.rgb.size() != static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height) * 3)
        throw_error(ErrorCode::kInvalidArgument, "PNG: image is empty or its pixel buffer does not match its size");
    try {
        const cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.rgb.data()));
        cv::Mat bgr;
        cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
        std::vector<unsigned char> bytes;
        if (!cv::imencode(".png", bgr, bytes)) throw_error(ErrorCode::kInternal, "PNG: encoding failed");
        return {bytes.begin(), bytes.end()};
    } catch (const cv::Exception& e) {
        throw_error(ErrorCode::kInternal, std::string("PNG: OpenCV: ") + e.what());
    }
}

void write_png(const std::filesystem::path& path, const ColourImage& image) { write_file_atomically(path, encode_png(image)); }

namespace {

ColourImage rgb_of(const cv::Mat& bgr) {
    cv::Mat rgb;
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    ColourImage out;
    out.width = rgb.cols;
    out.height = rgb.rows;
    out.rgb.assign(rgb.data, rgb.data + static_cast<std::size_t>(rgb.cols) * static_cast<std::size_t>(rgb.rows) * 3);
    return out;
}

// The width and height an image's header declares, read before OpenCV sees the bytes: OpenCV allocates
// the whole picture from the header before it finds that the data is missing.
std::pair<std::uint64_t, std::uint64_t> declared_size(const std::string& bytes, const std::string& source) {
    const auto byte = [&](std::size_t i) { return static_cast<std::uint64_t>(static_cast<unsigned char>(bytes[i])); };
    static const char kPng[8] = {'\x89', 'P', 'N', 'G', '\r', '\n', '\x1a', '\n'};
    if (bytes.size() >= 8 && bytes.compare(0, 8, kPng, 8) == 0) {
        if (bytes.size() < 24 || bytes.compare(12, 4, "IHDR") != 0) throw_error(ErrorCode::kCorrupt, source + ": PNG without its IHDR header");
        const auto be32 = [&](std::size_t i) { return byte(i) << 24 | byte(i + 1) << 16 | byte(i + 2) << 8 | byte(i + 3); };
        return {be32(16), be32(20)};
    }
    if (bytes.size() >= 3 && byte(0) == 0xFF && byte(1) == 0xD8) {
        // JPEG: walk the marker segments to the first start-of-frame (SOF0-SOF15 but DHT, JPG, DAC).
        std::size_t i = 2;
        while (i + 9 < bytes.size()) {
            if (byte(i) != 0xFF) break;
            const auto marker = byte(i + 1);
            const auto length = byte(i + 2) << 8 | byte(i + 3);
            if (marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC)
                return {byte(i + 7) << 8 | byte(i + 8), byte(i + 5) << 8 | byte(i + 6)};
            if (length < 2) break;
            i += 2 + length;
        }
        throw_error(ErrorCode::kCorrupt, source + ": JPEG without a readable frame header");
    }
    throw_error(ErrorCode::kCorrupt, source + ": not a PNG or JPEG image");
}

}  // namespace

ColourImage decode_png(const std::string& bytes, const std::string& source_name) {
    if (bytes.size() > kMaxImageFileBytes)
        throw_error(ErrorCode::kInvalidArgument, source_name + ": " + std::to_string(bytes.size()) + " bytes, more than the image file limit of " +
                                                     std::to_string(kMaxImageFileBytes));
    const auto [w, h] = declared_size(bytes, source_name);
    if (w == 0 || h == 0) throw_error(ErrorCode::kCorrupt, source_name + ": image declares a size of " + std::to_string(w) + " x " + std::to_string(h));
    if (w > kMaxImageSide || h > kMaxImageSide || w * h > kMaxImagePixels)
        throw_error(ErrorCode::kInvalidArgument, source_name + ": image declares " + std::to_string(w) + " x " + std::to_string(h) +
                                                     " pixels, more than the limit of " + std::to_string(kMaxImageSide) + " a side and " +
                                                     std::to_string(kMaxImagePixels) + " in all");
    cv::Mat bgr;
    try {
        const cv::Mat raw(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data()));
        if (!bytes.empty()) bgr = cv::imdecode(raw, cv::IMREAD_COLOR);
    } catch (const cv::Exception& e) {
        throw_error(ErrorCode::kCorrupt, source_name + ": " + e.what());
    }
    if (bgr.empty()) throw_error(ErrorCode::kCorrupt, source_name + ": not a readable image");
    return rgb_of(bgr);
}

ColourImage read_png(const std::filesystem::path& path) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) throw_error(ErrorCode::kNotFound, path.string() + ": no such image");
    const auto size = std::filesystem::file_size(path, ec);
    if (!ec && size > kMaxImageFileBytes)
        throw_error(ErrorCode::kInvalidArgument, path.string() + ": " + std::to_string(size) + " bytes, more than the image file limit of " +
                                                     std::to_string(kMaxImageFileBytes));
    return decode_png(read_whole_file(path, path.string() + ": no such image"), path.string());
}

}  // namespace facestation
