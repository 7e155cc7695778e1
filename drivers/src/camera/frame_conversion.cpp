// YUYV / MJPEG <-> BGR with OpenCV; OpenCV exceptions become Error(kCorrupt) here.
#include "frame_conversion.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "facestation/core/error.h"

namespace facestation::drivers {

std::string_view pixel_format_name(PixelFormat format) { return format == PixelFormat::kYuyv ? "YUYV" : "MJPEG"; }

namespace detail {

std::vector<std::uint8_t> to_bgr(PixelFormat format, std::span<const std::uint8_t> bytes, int width, int height) {
    std::vector<std::uint8_t> out(static_cast<std::size_t>(width) * height * 3);
    cv::Mat dst(height, width, CV_8UC3, out.data());
    try {
        if (format == PixelFormat::kYuyv) {
            if (bytes.size() < static_cast<std::size_t>(width) * height * 2)
                throw_error(ErrorCode::kCorrupt, "camera: short YUYV frame (" + std::to_string(bytes.size()) + " bytes)");
            const cv::Mat src(height, width, CV_8UC2, const_cast<std::uint8_t*>(bytes.data()));
            cv::cvtColor(src, dst, cv::COLOR_YUV2BGR_YUYV);
        } else {
            const cv::Mat buf(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<std::uint8_t*>(bytes.data()));
            const cv::Mat decoded = cv::imdecode(buf, cv::IMREAD_COLOR);
            if (decoded.empty() || decoded.cols != width || decoded.rows != height)
                throw_error(ErrorCode::kCorrupt, "camera: MJPEG frame does not decode to " + std::to_string(width) + " x " +
                                                     std::to_string(height));
            decoded.copyTo(dst);
        }
    } catch (const cv::Exception& e) {
        throw_error(ErrorCode::kCorrupt, std::string("camera: frame conversion failed: ") + e.what());
    }
    return out;
}

std::vector<std::uint8_t> from_bgr(PixelFormat format, std::span<const std::uint8_t> bgr, int width, int height) {
    const cv::Mat src(height, width, CV_8UC3, const_cast<std::uint8_t*>(bgr.data()));
    if (format == PixelFormat::kMjpeg) {
        std::vector<std::uint8_t> jpeg;
        cv::imencode(".jpg", src, jpeg, {cv::IMWRITE_JPEG_QUALITY, 90});
        return jpeg;
    }
    // BGR -> YUV 4:4:4, then 4:2:2 packed Y0 U Y1 V (U, V of the pair averaged).
    cv::Mat yuv;
    cv::cvtColor(src, yuv, cv::COLOR_BGR2YUV);
    std::vector<std::uint8_t> out(static_cast<std::size_t>(width) * height * 2);
    for (int r = 0; r < height; ++r) {
        const auto* p = yuv.ptr<cv::Vec3b>(r);
        auto* o = out.data() + static_cast<std::size_t>(r) * width * 2;
        for (int c = 0; c + 1 < width; c += 2) {
            o[2 * c + 0] = p[c][0];
            o[2 * c + 1] = static_cast<std::uint8_t>((p[c][1] + p[c + 1][1] + 1) / 2);
            o[2 * c + 2] = p[c + 1][0];
            o[2 * c + 3] = static_cast<std::uint8_t>((p[c][2] + p[c + 1][2] + 1) / 2);
        }
    }
    return out;
}

}  // namespace detail
}  // namespace facestation::drivers
