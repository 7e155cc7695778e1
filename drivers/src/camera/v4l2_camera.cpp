// The V4L2 backend of Camera, through libv4l2 (which also emulates formats some webcams lack):
// VIDIOC_QUERYCAP, VIDIOC_S_FMT for YUYV or MJPEG at 640 x 480, mmap streaming with >= 3 buffers,
// poll() with the caller's deadline, conversion to BGR with OpenCV. errno becomes the error family in
// throw_errno() only.
#include <fcntl.h>
#include <libv4l2.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>

#include "facestation/core/error.h"
#include "frame_conversion.h"

namespace facestation::drivers {

namespace {

[[noreturn]] void throw_errno(const std::string& what, int err) {
    const std::string message = what + ": " + std::strerror(err);
    switch (err) {
        case ENOENT:
        case ENXIO: throw_error(ErrorCode::kNotFound, message);
        case ENODEV: throw_error(ErrorCode::kDisconnected, message);
        case EBUSY: throw_error(ErrorCode::kBusy, message);
        case EINVAL:
        case ENOTTY: throw_error(ErrorCode::kUnsupported, message);
        default: throw_error(ErrorCode::kIo, message);
    }
}

int xioctl(int fd, unsigned long request, void* arg) {
    int r;
    do r = v4l2_ioctl(fd, request, arg);
    while (r == -1 && errno == EINTR);
    return r;
}

std::uint32_t fourcc(PixelFormat f) { return f == PixelFormat::kYuyv ? V4L2_PIX_FMT_YUYV : V4L2_PIX_FMT_MJPEG; }

class V4l2Camera final : public Camera {
public:
    explicit V4l2Camera(const V4l2CameraOptions& options) : options_(options) {
        if (options_.buffers < 3) throw_error(ErrorCode::kInvalidArgument, "camera: at least 3 mmap buffers");
        fd_ = v4l2_open(options_.device.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
        if (fd_ < 0) throw_errno("camera " + options_.device, errno);
        v4l2_capability cap{};
        if (xioctl(fd_, VIDIOC_QUERYCAP, &cap) != 0) {
            const int err = errno;
            v4l2_close(fd_);
            throw_errno("camera " + options_.device + ": VIDIOC_QUERYCAP", err);
        }
        const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
        if (!(caps & V4L2_CAP_VIDEO_CAPTURE) || !(caps & V4L2_CAP_STREAMING)) {
            v4l2_close(fd_);
            throw_error(ErrorCode::kUnsupported, "camera " + options_.device + ": not a streaming capture device");
        }
        card_ = reinterpret_cast<const char*>(cap.card);
    }

    ~V4l2Camera() override {
        stop();
        v4l2_close(fd_);
    }

    std::string name() const override { return options_.device + " (" + card_ + ")"; }

    std::vector<CameraFormat> formats() override {
        std::vector<CameraFormat> out;
        for (std::uint32_t i = 0;; ++i) {
            v4l2_fmtdesc d{};
            d.index = i;
            d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
            if (xioctl(fd_, VIDIOC_ENUM_FMT, &d) != 0) break;
            if (d.pixelformat == V4L2_PIX_FMT_YUYV) out.push_back({PixelFormat::kYuyv, 640, 480});
            if (d.pixelformat == V4L2_PIX_FMT_MJPEG) out.push_back({PixelFormat::kMjpeg, 640, 480});
        }
        return out;
    }

    void start(const CameraFormat& format) override {
        stop();
        v4l2_format f{};
        f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        f.fmt.pix.width = static_cast<std::uint32_t>(format.width);
        f.fmt.pix.height = static_cast<std::uint32_t>(format.height);
        f.fmt.pix.pixelformat = fourcc(format.pixel_format);
        f.fmt.pix.field = V4L2_FIELD_NONE;
        if (xioctl(fd_, VIDIOC_S_FMT, &f) != 0) throw_errno("camera " + options_.device + ": VIDIOC_S_FMT", errno);
        // The driver may substitute: only an exact match is what was asked for.
        if (f.fmt.pix.pixelformat != fourcc(format.pixel_format) || static_cast<int>(f.fmt.pix.width) != format.width ||
            static_cast<int>(f.fmt.pix.height) != format.height)
            throw_error(ErrorCode::kUnsupported, "camera " + options_.device + ": no " +
                                                     std::string(pixel_format_name(format.pixel_format)) + " " +
                                                     std::to_string(format.width) + " x " + std::to_string(format.height));
        format_ = format;
        v4l2_requestbuffers req{};
        req.count = static_cast<std::uint32_t>(options_.buffers);
        req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        req.memory = V4L2_MEMORY_MMAP;
        if (xioctl(fd_, VIDIOC_REQBUFS, &req) != 0) throw_errno("camera " + options_.device + ": VIDIOC_REQBUFS", errno);
        if (req.count < 3) throw_error(ErrorCode::kUnsupported, "camera " + options_.device + ": fewer than 3 buffers");
        for (std::uint32_t i = 0; i < req.count; ++i) {
            v4l2_buffer b{};
            b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
            b.memory = V4L2_MEMORY_MMAP;
            b.index = i;
            if (xioctl(fd_, VIDIOC_QUERYBUF, &b) != 0) throw_errno("camera " + options_.device + ": VIDIOC_QUERYBUF", errno);
            void* p = v4l2_mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, b.m.offset);
            if (p == MAP_FAILED) throw_errno("camera " + options_.device + ": mmap", errno);
            buffers_.push_back({p, b.length});
            if (xioctl(fd_, VIDIOC_QBUF, &b) != 0) throw_errno("camera " + options_.device + ": VIDIOC_QBUF", errno);
        }
        v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        if (xioctl(fd_, VIDIOC_STREAMON, &type) != 0) throw_errno("camera " + options_.device + ": VIDIOC_STREAMON", errno);
        streaming_ = true;
        sequence_ = 0;
    }

    void stop() override {
        if (streaming_) {
            v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
            xioctl(fd_, VIDIOC_STREAMOFF, &type);
            streaming_ = false;
        }
        for (auto& b : buffers_) v4l2_munmap(b.start, b.length);
        buffers_.clear();
    }

    CameraFrame grab(int deadline_ms) override {
        if (!streaming_) throw_error(ErrorCode::kInvalidArgument, "camera: grab() before start()");
        pollfd p{fd_, POLLIN, 0};
        const int r = ::poll(&p, 1, deadline_ms);
        if (r < 0) throw_errno("camera " + options_.device + ": poll", errno);
        if (r == 0) throw_error(ErrorCode::kTimeout, "camera " + options_.device + ": no frame within " + std::to_string(deadline_ms) + " ms");
        if (p.revents & (POLLERR | POLLHUP)) throw_error(ErrorCode::kDisconnected, "camera " + options_.device + ": gone");
        v4l2_buffer b{};
        b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        b.memory = V4L2_MEMORY_MMAP;
        if (xioctl(fd_, VIDIOC_DQBUF, &b) != 0) throw_errno("camera " + options_.device + ": VIDIOC_DQBUF", errno);
        CameraFrame frame;
        try {
            frame.bgr = detail::to_bgr(format_.pixel_format,
                                       std::span(static_cast<const std::uint8_t*>(buffers_.at(b.index).start), b.bytesused),
                                       format_.width, format_.height);
        } catch (...) {
            xioctl(fd_, VIDIOC_QBUF, &b);
            throw;
        }
        if (xioctl(fd_, VIDIOC_QBUF, &b) != 0) throw_errno("camera " + options_.device + ": VIDIOC_QBUF", errno);
        frame.width = format_.width;
        frame.height = format_.height;
        frame.sequence = ++sequence_;
        return frame;
    }

    void set_exposure(std::optional<double> exposure_ms) override {
        set_control(V4L2_CID_EXPOSURE_AUTO, exposure_ms ? V4L2_EXPOSURE_MANUAL : V4L2_EXPOSURE_APERTURE_PRIORITY);
        // V4L2_CID_EXPOSURE_ABSOLUTE is in 100 us units.
        if (exposure_ms) set_control(V4L2_CID_EXPOSURE_ABSOLUTE, static_cast<int>(*exposure_ms * 10.0));
    }

    void set_white_balance(std::optional<int> kelvin) override {
        set_control(V4L2_CID_AUTO_WHITE_BALANCE, kelvin ? 0 : 1);
        if (kelvin) set_control(V4L2_CID_WHITE_BALANCE_TEMPERATURE, *kelvin);
    }

private:
    void set_control(std::uint32_t id, int value) {
        v4l2_control c{};
        c.id = id;
        c.value = value;
        if (xioctl(fd_, VIDIOC_S_CTRL, &c) != 0) throw_errno("camera " + options_.device + ": VIDIOC_S_CTRL", errno);
    }

    struct Buffer {
        void* start;
        std::size_t length;
    };
    V4l2CameraOptions options_;
    int fd_ = -1;
    std::string card_;
    CameraFormat format_;
    std::vector<Buffer> buffers_;
    bool streaming_ = false;
    std::uint64_t sequence_ = 0;
};

}  // namespace

std::unique_ptr<Camera> make_v4l2_camera(const V4l2CameraOptions& options) { return std::make_unique<V4l2Camera>(options); }

}  // namespace facestation::drivers
