// VideoWriter: ffmpeg started with posix_spawnp, frames sent over a socket pair as its standard input and
// its messages collected in an unlinked temporary file. A socket rather than a pipe because send() with
// MSG_NOSIGNAL reports a dead ffmpeg as EPIPE without raising SIGPIPE, so no process-wide signal setting
// is touched; a file rather than a pipe for stderr so a chatty ffmpeg can never block on it while we
// block on its stdin.
#include "facestation/core/video_writer.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <random>
#include <sstream>
#include <vector>

#include "facestation/core/error.h"

extern char** environ;

namespace facestation {

namespace {

std::string errno_text(int err) { return std::strerror(err); }

// The last lines (at most ~1,500 bytes) of what ffmpeg printed.
std::string read_tail(int fd) {
    if (fd < 0) return {};
    const off_t end = ::lseek(fd, 0, SEEK_END);
    if (end <= 0) return {};
    const off_t start = end > 1500 ? end - 1500 : 0;
    std::string text(static_cast<std::size_t>(end - start), '\0');
    const ssize_t n = ::pread(fd, text.data(), text.size(), start);
    text.resize(n > 0 ? static_cast<std::size_t>(n) : 0);
    if (start > 0) {
        const auto nl = text.find('\n');
        if (nl != std::string::npos) text.erase(0, nl + 1);
    }
    while (!text.empty() && (text.back() == '\n' || text.back() == '\r' || text.back() == ' ')) text.pop_back();
    for (auto& ch : text)
        if (ch == '\n') ch = ';';  // one line in an error message
    return text;
}

}  // namespace

VideoWriter::VideoWriter(std::filesystem::path path, int width, int height, const VideoOptions& options)
    : path_(std::move(path)), width_(width), height_(height) {
    if (width < 1 || height < 1 || width > 8192 || height > 8192)
        throw_error(ErrorCode::kInvalidArgument, "video " + path_.string() + ": frame size must be 1..8192 pixels");
    if (!(options.fps > 0) || !std::isfinite(options.fps))
        throw_error(ErrorCode::kInvalidArgument, "video " + path_.string() + ": fps must be positive");
    if (options.crf < 0 || options.crf > 51)
        throw_error(ErrorCode::kInvalidArgument, "video " + path_.string() + ": crf must be 0..51");

    const auto dir = path_.has_parent_path() ? path_.parent_path() : std::filesystem::path(".");
    std::random_device rd;
    temp_path_ = dir / ("." + path_.filename().string() + ".tmp" + std::to_string(rd() % 1000000));

    char stderr_template[] = "/tmp/facestation-ffmpeg-XXXXXX";
    if (const char* tmpdir = std::getenv("TMPDIR"); tmpdir && *tmpdir) {
        // Respect TMPDIR like other tools; fall back to /tmp when the path does not fit.
        const std::string t = std::string(tmpdir) + "/facestation-ffmpeg-XXXXXX";
        if (t.size() < sizeof(stderr_template)) std::strcpy(stderr_template, t.c_str());
    }
    stderr_fd_ = ::mkostemp(stderr_template, O_CLOEXEC);
    if (stderr_fd_ < 0) throw_error(ErrorCode::kIo, "video " + path_.string() + ": cannot create a temporary file: " + errno_text(errno));
    ::unlink(stderr_template);

    int sv[2];
    if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0) {
        const int err = errno;
        ::close(stderr_fd_);
        stderr_fd_ = -1;
        throw_error(ErrorCode::kIo, "video " + path_.string() + ": socketpair: " + errno_text(err));
    }
    // Frames are large; a bigger send buffer means fewer context switches per frame.
    const int buf = 4 << 20;
    ::setsockopt(sv[0], SOL_SOCKET, SO_SNDBUF, &buf, sizeof(buf));
    ::shutdown(sv[0], SHUT_RD);

    std::ostringstream fps;
    fps.precision(10);
    fps << options.fps;
    std::vector<std::string> args = {
        options.ffmpeg, "-hide_banner", "-loglevel", "error", "-y",
        "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", std::to_string(width) + "x" + std::to_string(height),
        "-r", fps.str(), "-i", "pipe:0"};
    if (options.audio.empty()) {
        args.emplace_back("-an");
    } else {
        // Both streams start at 0, so the audio is in sync with frame 0; AAC from ffmpeg's native encoder.
        for (const char* a : {"-i", options.audio.c_str(), "-map", "0:v:0", "-map", "1:a:0", "-c:a", "aac", "-b:a"}) args.emplace_back(a);
        args.push_back(std::to_string(options.audio_kbps) + "k");
    }
    for (const std::string& a : {std::string("-vf"), std::string("pad=ceil(iw/2)*2:ceil(ih/2)*2"), std::string("-c:v"), std::string("libx264"),
                                 std::string("-preset"), options.preset, std::string("-crf"), std::to_string(options.crf), std::string("-pix_fmt"),
                                 std::string("yuv420p"), std::string("-movflags"), std::string("+faststart"), std::string("-f"), std::string("mp4"),
                                 temp_path_.string()})
        args.push_back(a);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);

    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, sv[1], 0);
    posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_adddup2(&actions, stderr_fd_, 2);
    const int rc = ::posix_spawnp(&pid_, options.ffmpeg.c_str(), &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    ::close(sv[1]);
    if (rc != 0) {
        ::close(sv[0]);
        ::close(stderr_fd_);
        stderr_fd_ = -1;
        pid_ = -1;
        if (rc == ENOENT)
            throw_error(ErrorCode::kNotFound, "video " + path_.string() + ": the ffmpeg program ('" + options.ffmpeg +
                                                  "') was not found: install the Debian package ffmpeg (scripts/setup does)");
        throw_error(ErrorCode::kIo, "video " + path_.string() + ": cannot start " + options.ffmpeg + ": " + errno_text(rc));
    }
    stdin_fd_ = sv[0];
}

VideoWriter::~VideoWriter() {
    if (!finished_) abort();
}

void VideoWriter::abort() noexcept {
    if (stdin_fd_ >= 0) ::close(stdin_fd_);
    stdin_fd_ = -1;
    if (pid_ > 0) {
        ::kill(pid_, SIGTERM);
        int status = 0;
        while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
        }
        pid_ = -1;
    }
    if (stderr_fd_ >= 0) ::close(stderr_fd_);
    stderr_fd_ = -1;
    std::error_code ec;
    std::filesystem::remove(temp_path_, ec);
    finished_ = true;
}

int VideoWriter::wait_for_ffmpeg() {
    int status = 0;
    pid_t r;
    while ((r = ::waitpid(pid_, &status, 0)) < 0 && errno == EINTR) {
    }
    pid_ = -1;
    if (r < 0) exit_status_ = -1;
    else if (WIFEXITED(status)) exit_status_ = WEXITSTATUS(status);
    else exit_status_ = 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
    return exit_status_;
}

void VideoWriter::fail_with_ffmpeg_output(const std::string& what) {
    if (stdin_fd_ >= 0) ::close(stdin_fd_);
    stdin_fd_ = -1;
    if (pid_ > 0) wait_for_ffmpeg();
    const int status = exit_status_;
    std::string tail = read_tail(stderr_fd_);
    abort();
    if (tail.empty()) tail = "(no message)";
    throw_error(ErrorCode::kIo, "video " + path_.string() + ": " + what + " (ffmpeg exit status " + std::to_string(status) + "): " + tail);
}

void VideoWriter::write(const ColourImage& frame) {
    if (finished_) throw_error(ErrorCode::kInvalidArgument, "video " + path_.string() + ": write after finish");
    const std::size_t bytes = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_) * 3;
    if (frame.width != width_ || frame.height != height_ || frame.rgb.size() != bytes)
        throw_error(ErrorCode::kInvalidArgument, "video " + path_.string() + ": frame is " + std::to_string(frame.width) + "x" +
                                                     std::to_string(frame.height) + ", the video is " + std::to_string(width_) +
                                                     "x" + std::to_string(height_));
    std::size_t done = 0;
    while (done < bytes) {
        const ssize_t n = ::send(stdin_fd_, frame.rgb.data() + done, bytes - done, MSG_NOSIGNAL);
        if (n < 0) {
            if (errno == EINTR) continue;
            fail_with_ffmpeg_output("ffmpeg stopped reading frames at frame " + std::to_string(frames_));
        }
        done += static_cast<std::size_t>(n);
    }
    ++frames_;
}

void VideoWriter::finish() {
    if (finished_) throw_error(ErrorCode::kInvalidArgument, "video " + path_.string() + ": finish called twice");
    if (frames_ == 0) {
        abort();
        throw_error(ErrorCode::kInvalidArgument, "video " + path_.string() + ": no frames were written");
    }
    ::close(stdin_fd_);
    stdin_fd_ = -1;
    const int status = wait_for_ffmpeg();
    if (status != 0) fail_with_ffmpeg_output("ffmpeg failed");
    std::error_code ec;
    std::filesystem::rename(temp_path_, path_, ec);
    if (ec) {
        abort();
        throw_error(ErrorCode::kIo, "video " + path_.string() + ": cannot move the finished video into place: " + ec.message());
    }
    ::close(stderr_fd_);
    stderr_fd_ = -1;
    finished_ = true;
}

}  // namespace facestation
