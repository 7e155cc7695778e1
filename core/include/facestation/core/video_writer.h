// Writing an animation as an H.264 MP4 by piping raw RGB frames to the ffmpeg program (Debian package
// ffmpeg; libx264, yuv420p so every player plays it), optionally with an audio file muxed in as AAC. The video appears at its path only when finish()
// succeeds: ffmpeg writes a temporary file beside it, renamed into place at the end.
//
// Not thread-safe: one thread feeds one writer.
#pragma once

#include <filesystem>
#include <string>
#include <sys/types.h>

#include "facestation/core/range_image.h"

namespace facestation {

struct VideoOptions {
    double fps = 30.0;                 // > 0
    int crf = 18;                      // x264 constant rate factor: 0 lossless .. 51 worst; 18 looks lossless
    std::string preset = "medium";     // x264 speed/size trade-off ("ultrafast" .. "veryslow")
    std::string ffmpeg = "ffmpeg";     // program name (looked up on PATH) or path
    // An audio file (WAV, ...) to mux in as an AAC track starting with the first frame; empty: no audio.
    // The video keeps its own length (frames / fps); write enough frames to cover the audio.
    std::filesystem::path audio;
    int audio_kbps = 128;
};

class VideoWriter {
public:
    // Starts ffmpeg for frames of width x height (odd sizes are padded by one pixel, as yuv420p needs even
    // ones). Throws Error(kInvalidArgument) for a size outside 1..8192 or fps <= 0, Error(kNotFound) when
    // the ffmpeg program is missing (saying how to install it), Error(kIo) when it cannot be started.
    VideoWriter(std::filesystem::path path, int width, int height, const VideoOptions& options = {});
    // Without a successful finish(), stops ffmpeg and removes the partial file.
    ~VideoWriter();
    VideoWriter(const VideoWriter&) = delete;
    VideoWriter& operator=(const VideoWriter&) = delete;

    // Appends one frame. Throws Error(kInvalidArgument) for a frame of another size, Error(kIo) with the
    // tail of ffmpeg's messages when ffmpeg has stopped.
    void write(const ColourImage& frame);

    // Ends the stream, waits for ffmpeg and moves the video into place. Throws Error(kIo) with the tail of
    // ffmpeg's messages when it failed (or Error(kInvalidArgument) when no frame was written).
    void finish();

    int frames_written() const { return frames_; }

private:
    [[noreturn]] void fail_with_ffmpeg_output(const std::string& what);
    int wait_for_ffmpeg();
    void abort() noexcept;

    std::filesystem::path path_, temp_path_;
    int width_ = 0, height_ = 0;
    int frames_ = 0;
    int stdin_fd_ = -1;   // our end of ffmpeg's standard input
    int stderr_fd_ = -1;  // unlinked temporary file that collects ffmpeg's messages
    pid_t pid_ = -1;
    int exit_status_ = -1;  // of ffmpeg, once waited for
    bool finished_ = false;
};

}  // namespace facestation
