// VideoWriter: a short H.264 MP4 checked with ffprobe (frame count, codec, pixel format, size), odd sizes
// padded, and the failures: ffmpeg missing (kNotFound), ffmpeg failing (kIo with its message), a frame of
// the wrong size; no partial file is ever left behind. ffprobe missing is a failure, never a skip.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>

#include "facestation/core/error.h"
#include "facestation/core/video_writer.h"

using namespace facestation;
namespace fs = std::filesystem;

namespace {

class VideoWriterTest : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() / ("facestation-video-" + std::to_string(std::random_device{}()));
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }
    std::size_t files_in_dir() const {
        return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()));
    }
    fs::path dir_;
};

// A moving gradient, so the encoder has real content and every frame differs.
ColourImage frame(int w, int h, int t) {
    ColourImage f;
    f.width = w;
    f.height = h;
    f.rgb.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3);
    for (int r = 0; r < h; ++r)
        for (int c = 0; c < w; ++c) {
            auto* p = &f.rgb[(static_cast<std::size_t>(r) * static_cast<std::size_t>(w) + static_cast<std::size_t>(c)) * 3];
            p[0] = static_cast<std::uint8_t>((c * 4 + t * 10) & 255);
            p[1] = static_cast<std::uint8_t>((r * 4) & 255);
            p[2] = static_cast<std::uint8_t>((t * 25) & 255);
        }
    return f;
}

// ffprobe's view of the first video stream (counting decoded frames); fails the test if it cannot run.
nlohmann::json probe(const fs::path& file) {
    const std::string cmd = "ffprobe -v error -count_frames -select_streams v:0 -show_entries "
                            "stream=codec_name,pix_fmt,width,height,nb_read_frames,avg_frame_rate -of json '" +
                            file.string() + "' 2>&1";
    FILE* p = ::popen(cmd.c_str(), "r");
    if (!p) return {};
    std::string out;
    char buf[4096];
    std::size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
    const int status = ::pclose(p);
    if (WIFEXITED(status) && WEXITSTATUS(status) == 127) {
        ADD_FAILURE() << "ffprobe is not installed (Debian package ffmpeg): run scripts/setup";
        return {};
    }
    auto j = nlohmann::json::parse(out, nullptr, false);
    if (j.is_discarded() || !j.contains("streams") || j["streams"].empty()) {
        ADD_FAILURE() << "ffprobe gave no video stream for " << file << ": " << out;
        return {};
    }
    return j["streams"][0];
}

}  // namespace

TEST_F(VideoWriterTest, WritesH264Mp4WithEveryFrame) {
    const fs::path file = dir_ / "clip.mp4";
    VideoOptions opt;
    opt.fps = 12;
    opt.preset = "ultrafast";
    {
        VideoWriter w(file, 64, 48, opt);
        EXPECT_FALSE(fs::exists(file));  // only complete videos appear
        for (int t = 0; t < 17; ++t) w.write(frame(64, 48, t));
        EXPECT_EQ(w.frames_written(), 17);
        w.finish();
    }
    ASSERT_TRUE(fs::exists(file));
    EXPECT_EQ(files_in_dir(), 1u);  // no temporary left over
    const auto s = probe(file);
    ASSERT_FALSE(s.is_null());
    EXPECT_EQ(s.value("codec_name", ""), "h264");
    EXPECT_EQ(s.value("pix_fmt", ""), "yuv420p");
    EXPECT_EQ(s.value("width", 0), 64);
    EXPECT_EQ(s.value("height", 0), 48);
    EXPECT_EQ(s.value("nb_read_frames", ""), "17");
    EXPECT_EQ(s.value("avg_frame_rate", ""), "12/1");
}

TEST_F(VideoWriterTest, MuxesAnAudioFileAsAacFromTheFirstFrame) {
    // A 1 s tone made by ffmpeg itself, outside the test's folder count.
    const fs::path wav = dir_.parent_path() / (dir_.filename().string() + "-tone.wav");
    ASSERT_EQ(std::system(("ffmpeg -v error -y -f lavfi -i sine=frequency=440:duration=1 -ar 22050 '" + wav.string() + "'").c_str()), 0);
    const fs::path file = dir_ / "talk.mp4";
    VideoOptions opt;
    opt.fps = 10;
    opt.preset = "ultrafast";
    opt.audio = wav;
    {
        VideoWriter w(file, 64, 48, opt);
        for (int t = 0; t < 10; ++t) w.write(frame(64, 48, t));
        w.finish();
    }
    fs::remove(wav);
    EXPECT_EQ(probe(file).value("nb_read_frames", ""), "10");
    const std::string cmd = "ffprobe -v error -select_streams a:0 -show_entries stream=codec_name,start_time,duration -of json '" +
                            file.string() + "'";
    FILE* p = ::popen(cmd.c_str(), "r");
    ASSERT_NE(p, nullptr);
    std::string out;
    char buf[512];
    while (const std::size_t n = std::fread(buf, 1, sizeof buf, p)) out.append(buf, n);
    ::pclose(p);
    const auto streams = nlohmann::json::parse(out, nullptr, false)["streams"];
    ASSERT_EQ(streams.size(), 1u) << out;
    EXPECT_EQ(streams[0].value("codec_name", ""), "aac");
    EXPECT_NEAR(std::stod(streams[0].value("duration", "0")), 1.0, 0.05);
    EXPECT_NEAR(std::stod(streams[0].value("start_time", "1")), 0.0, 0.03);
}

TEST_F(VideoWriterTest, PadsOddSizesToEven) {
    const fs::path file = dir_ / "odd.mp4";
    VideoOptions opt;
    opt.preset = "ultrafast";
    VideoWriter w(file, 33, 21, opt);
    for (int t = 0; t < 3; ++t) w.write(frame(33, 21, t));
    w.finish();
    const auto s = probe(file);
    ASSERT_FALSE(s.is_null());
    EXPECT_EQ(s.value("width", 0), 34);
    EXPECT_EQ(s.value("height", 0), 22);
    EXPECT_EQ(s.value("nb_read_frames", ""), "3");
}

TEST_F(VideoWriterTest, MissingFfmpegIsNotFoundAndSaysHowToInstall) {
    VideoOptions opt;
    opt.ffmpeg = "facestation-no-such-ffmpeg";
    try {
        VideoWriter w(dir_ / "x.mp4", 16, 16, opt);
        ADD_FAILURE() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::kNotFound);
        EXPECT_NE(std::string(e.what()).find("install the Debian package ffmpeg"), std::string::npos) << e.what();
    }
    EXPECT_EQ(files_in_dir(), 0u);
}

TEST_F(VideoWriterTest, FailingFfmpegIsIoWithItsMessage) {
    // The output folder does not exist, so ffmpeg cannot open its output and exits.
    const fs::path file = dir_ / "missing-folder" / "x.mp4";
    try {
        VideoWriter w(file, 16, 16);
        for (int t = 0; t < 200; ++t) w.write(frame(16, 16, t));
        w.finish();
        ADD_FAILURE() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::kIo) << e.what();
        // ffmpeg's own words about the output it could not open, not just ours.
        EXPECT_NE(std::string(e.what()).find("No such file or directory"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(file));
}

TEST_F(VideoWriterTest, WrongFrameSizeIsRejectedAndAbandonedVideoLeavesNothing) {
    const fs::path file = dir_ / "x.mp4";
    {
        VideoWriter w(file, 32, 32);
        w.write(frame(32, 32, 0));
        try {
            w.write(frame(16, 32, 1));
            ADD_FAILURE() << "no error";
        } catch (const Error& e) {
            EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
        }
        // Destroyed without finish(): ffmpeg is stopped and the partial file removed.
    }
    EXPECT_EQ(files_in_dir(), 0u);
    EXPECT_THROW(VideoWriter(file, 0, 10), Error);
    VideoOptions bad;
    bad.fps = 0;
    EXPECT_THROW(VideoWriter(file, 10, 10, bad), Error);
}
