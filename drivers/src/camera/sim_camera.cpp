// The simulated camera (see sim_camera.h): frames paced by the clock, rendered from the frame source.
#include "facestation/drivers/sim_camera.h"

#include <chrono>
#include <thread>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "facestation/core/error.h"
#include "frame_conversion.h"

namespace facestation::drivers {

namespace {

using Clock = std::chrono::steady_clock;

class SimCamera final : public Camera {
public:
    SimCamera(SimCameraOptions options, std::shared_ptr<SimCameraFaults> faults)
        : options_(std::move(options)), faults_(faults ? std::move(faults) : std::make_shared<SimCameraFaults>()) {
        if (!options_.source) options_.source = make_synthetic_head_source();
    }

    std::string name() const override { return "sim-camera"; }
    std::vector<CameraFormat> formats() override { return {{PixelFormat::kYuyv, 640, 480}, {PixelFormat::kMjpeg, 640, 480}}; }

    void start(const CameraFormat& format) override {
        if (format.width != 640 || format.height != 480)
            throw_error(ErrorCode::kUnsupported, "sim-camera: only 640 x 480, not " + std::to_string(format.width) + " x " +
                                                     std::to_string(format.height));
        format_ = format;
        streaming_ = true;
        sequence_ = 0;
        next_frame_ = Clock::now();
    }

    void stop() override { streaming_ = false; }

    CameraFrame grab(int deadline_ms) override {
        if (!streaming_) throw_error(ErrorCode::kInvalidArgument, "sim-camera: grab() before start()");
        const auto deadline = Clock::now() + std::chrono::milliseconds(deadline_ms);
        if (faults_->stalled || next_frame_ > deadline) {
            std::this_thread::sleep_until(deadline);
            throw_error(ErrorCode::kTimeout, "sim-camera: no frame within " + std::to_string(deadline_ms) + " ms");
        }
        std::this_thread::sleep_until(next_frame_);
        next_frame_ = std::max(next_frame_, Clock::now()) +
                      std::chrono::duration_cast<Clock::duration>(
                          std::chrono::duration<double>(options_.time_scale / options_.frame_rate_hz));
        FrameRequest request;
        request.config.mode = ScanMode::kFast;  // the range grid is not used; the colour image is 640 x 480
        request.lamp_levels = options_.lamp_levels ? options_.lamp_levels() : std::vector<double>{1.0, 1.0};
        request.scan_id = static_cast<std::uint32_t>(sequence_);
        const auto images = options_.source(request);
        // RGB -> BGR, with the exposure gain, then through the wire format and back.
        cv::Mat rgb(images.colour.height, images.colour.width, CV_8UC3, const_cast<std::uint8_t*>(images.colour.rgb.data()));
        cv::Mat bgr;
        cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
        if (bgr.cols != 640 || bgr.rows != 480) cv::resize(bgr, bgr, cv::Size(640, 480));
        if (exposure_ms_) bgr.convertTo(bgr, -1, *exposure_ms_ / 16.0);
        const auto wire = detail::from_bgr(format_.pixel_format, std::span(bgr.data, bgr.total() * 3), 640, 480);
        CameraFrame frame;
        frame.width = 640;
        frame.height = 480;
        frame.bgr = detail::to_bgr(format_.pixel_format, wire, 640, 480);
        frame.sequence = ++sequence_;
        return frame;
    }

    void set_exposure(std::optional<double> exposure_ms) override { exposure_ms_ = exposure_ms; }
    void set_white_balance(std::optional<int> kelvin) override { white_balance_ = kelvin; }

private:
    SimCameraOptions options_;
    std::shared_ptr<SimCameraFaults> faults_;
    CameraFormat format_;
    bool streaming_ = false;
    std::uint64_t sequence_ = 0;
    Clock::time_point next_frame_{};
    std::optional<double> exposure_ms_;
    std::optional<int> white_balance_;
};

}  // namespace

std::unique_ptr<Camera> make_sim_camera(const SimCameraOptions& options, std::shared_ptr<SimCameraFaults> faults) {
    return std::make_unique<SimCamera>(options, std::move(faults));
}

}  // namespace facestation::drivers
