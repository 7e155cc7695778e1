// The 2D camera: formats, streaming, a frame with a deadline, exposure and white
// balance. Backends: V4L2 (make_v4l2_camera) and the simulated camera (sim_camera.h), chosen by
// device_factory.h. Frames are always converted to 8-bit BGR, whatever the wire format.
//
// Failures are facestation::Error: kNotFound (no such device node), kUnsupported (not a capture
// device, or no 640 x 480 YUYV/MJPEG), kTimeout (no frame before the deadline: the camera stopped
// delivering), kDisconnected (the device went away), kIo, kCorrupt (a frame that does not decode).
// Threads: one thread at a time.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace facestation::drivers {

enum class PixelFormat : std::uint8_t { kYuyv, kMjpeg };
std::string_view pixel_format_name(PixelFormat format);

struct CameraFormat {
    PixelFormat pixel_format = PixelFormat::kYuyv;
    int width = 640;
    int height = 480;
    bool operator==(const CameraFormat&) const = default;
};

struct CameraFrame {
    int width = 0;
    int height = 0;
    std::vector<std::uint8_t> bgr;  // width x height x 3, row 0 at the top
    std::uint64_t sequence = 0;     // counts delivered frames since start()
};

class Camera {
public:
    virtual ~Camera() = default;
    virtual std::string name() const = 0;
    virtual std::vector<CameraFormat> formats() = 0;
    // Negotiates `format` (throws kUnsupported if the device cannot) and starts streaming.
    virtual void start(const CameraFormat& format = {}) = 0;
    virtual void stop() = 0;
    // The next frame, waiting at most deadline_ms. Precondition: started.
    virtual CameraFrame grab(int deadline_ms) = 0;
    // nullopt: automatic.
    virtual void set_exposure(std::optional<double> exposure_ms) = 0;
    virtual void set_white_balance(std::optional<int> kelvin) = 0;
};

struct V4l2CameraOptions {
    std::string device = "/dev/video0";
    int buffers = 4;  // mmap buffers (at least 3: one being filled, one queued, one with the host)
};
// Opens the device node and checks it (VIDIOC_QUERYCAP). Throws as above.
std::unique_ptr<Camera> make_v4l2_camera(const V4l2CameraOptions& options = {});

}  // namespace facestation::drivers
