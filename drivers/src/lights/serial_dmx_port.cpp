// The kernel serial device backend of DmxPort (an Enttec DMX USB Pro appears as /dev/ttyUSBn through
// the ftdi_sio driver). POSIX errors become the error family here and only here.
#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "facestation/core/error.h"
#include "facestation/drivers/dmx_port.h"

namespace facestation::drivers {

namespace {

[[noreturn]] void throw_errno(const std::string& what, int err) {
    const std::string message = what + ": " + std::strerror(err);
    switch (err) {
        case ENOENT:
        case ENODEV:
        case ENXIO: throw_error(ErrorCode::kNotFound, message);
        case EBUSY: throw_error(ErrorCode::kBusy, message);
        case EIO:
        case EPIPE: throw_error(ErrorCode::kDisconnected, message);
        default: throw_error(ErrorCode::kIo, message);
    }
}

class SerialDmxPort final : public DmxPort {
public:
    explicit SerialDmxPort(const std::string& path) : path_(path) {
        fd_ = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
        if (fd_ < 0) throw_errno("DMX widget " + path, errno);
        termios tio{};
        if (::tcgetattr(fd_, &tio) != 0) {
            const int err = errno;
            ::close(fd_);
            throw_errno("DMX widget " + path + ": not a serial device", err);
        }
        ::cfmakeraw(&tio);
        ::cfsetispeed(&tio, B115200);
        ::cfsetospeed(&tio, B115200);
        tio.c_cflag |= CLOCAL | CREAD;
        tio.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | CRTSCTS);
        if (::tcsetattr(fd_, TCSANOW, &tio) != 0) {
            const int err = errno;
            ::close(fd_);
            throw_errno("DMX widget " + path + ": cannot configure", err);
        }
    }
    ~SerialDmxPort() override { ::close(fd_); }

    void write(std::span<const std::uint8_t> bytes) override {
        std::size_t done = 0;
        while (done < bytes.size()) {
            const auto n = ::write(fd_, bytes.data() + done, bytes.size() - done);
            if (n < 0) {
                if (errno == EAGAIN || errno == EINTR) {
                    pollfd p{fd_, POLLOUT, 0};
                    ::poll(&p, 1, 100);
                    continue;
                }
                throw_errno("DMX widget " + path_ + ": write", errno);
            }
            done += static_cast<std::size_t>(n);
        }
    }

    std::vector<std::uint8_t> read(int timeout_ms) override {
        pollfd p{fd_, POLLIN, 0};
        const int r = ::poll(&p, 1, timeout_ms);
        if (r < 0) throw_errno("DMX widget " + path_ + ": poll", errno);
        if (r == 0) return {};
        if (p.revents & (POLLHUP | POLLERR)) throw_error(ErrorCode::kDisconnected, "DMX widget " + path_ + ": gone");
        std::vector<std::uint8_t> buffer(1024);
        const auto n = ::read(fd_, buffer.data(), buffer.size());
        if (n < 0) {
            if (errno == EAGAIN || errno == EINTR) return {};
            throw_errno("DMX widget " + path_ + ": read", errno);
        }
        buffer.resize(static_cast<std::size_t>(n));
        return buffer;
    }

    std::string name() const override { return path_; }

private:
    std::string path_;
    int fd_ = -1;
};

}  // namespace

std::unique_ptr<DmxPort> open_serial_dmx_port(const std::string& path) { return std::make_unique<SerialDmxPort>(path); }

}  // namespace facestation::drivers
