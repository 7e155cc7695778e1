// encode_png(), write_png(), read_png() on OpenCV's imgcodecs.
#include "facestation/core/image_io.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"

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

}  // namespace

ColourImage decode_png(const std::string& bytes, const std::string& source_name) {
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
    cv::Mat bgr;
    try {
        bgr = cv::imread(path.string(), cv::IMREAD_COLOR);
    } catch (const cv::Exception& e) {
        throw_error(ErrorCode::kCorrupt, path.string() + ": " + e.what());
    }
    if (bgr.empty()) throw_error(ErrorCode::kCorrupt, path.string() + ": not a readable image");
    return rgb_of(bgr);
}

}  // namespace facestation
