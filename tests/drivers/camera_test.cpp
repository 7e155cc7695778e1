// The simulated camera: formats, YUYV and MJPEG through the shared conversion, frame pacing, a camera
// that stops delivering, and lamp light in the picture.
#include <gtest/gtest.h>

#include <numeric>

#include "test_support.h"

namespace facestation::drivers {
namespace {

using test::describe;
using test::expect_error;
using test::fast_station;
using test::sim_options;

double mean(const CameraFrame& f) { return std::accumulate(f.bgr.begin(), f.bgr.end(), 0.0) / static_cast<double>(f.bgr.size()); }

TEST(SimCamera, OffersYuyvAndMjpegAt640x480) {
    auto camera = make_camera(sim_options(fast_station()));
    const auto formats = camera->formats();
    EXPECT_EQ(formats.size(), 2u);
    EXPECT_EQ(formats[0], (CameraFormat{PixelFormat::kYuyv, 640, 480}));
    EXPECT_EQ(formats[1], (CameraFormat{PixelFormat::kMjpeg, 640, 480}));
    EXPECT_EQ(expect_error([&] { camera->start({PixelFormat::kYuyv, 1920, 1080}); }).code(), ErrorCode::kUnsupported);
}

TEST(SimCamera, YuyvAndMjpegGiveTheSamePicture) {
    auto camera = make_camera(sim_options(fast_station()));
    camera->start({PixelFormat::kYuyv, 640, 480});
    const auto yuyv = camera->grab(500);
    camera->stop();
    camera->start({PixelFormat::kMjpeg, 640, 480});
    const auto mjpeg = camera->grab(500);
    ASSERT_EQ(yuyv.bgr.size(), 640u * 480u * 3u);
    ASSERT_EQ(mjpeg.bgr.size(), yuyv.bgr.size());
    EXPECT_GT(mean(yuyv), 10.0);  // the face is lit
    EXPECT_NEAR(mean(yuyv), mean(mjpeg), 2.0);
    EXPECT_EQ(mjpeg.sequence, 1u);
}

TEST(SimCamera, FramesCountUp) {
    auto camera = make_camera(sim_options(fast_station()));
    camera->start();
    EXPECT_EQ(camera->grab(500).sequence, 1u);
    EXPECT_EQ(camera->grab(500).sequence, 2u);
}

TEST(SimCamera, ACameraThatStopsDeliveringTimesOut) {
    auto station = fast_station();
    auto camera = make_camera(sim_options(station));
    camera->start();
    camera->grab(500);
    station->camera_faults->stalled = true;
    const auto e = expect_error([&] { camera->grab(30); });
    EXPECT_EQ(e.code(), ErrorCode::kTimeout) << describe(e);
    EXPECT_NE(std::string(e.what()).find("30 ms"), std::string::npos);
    station->camera_faults->stalled = false;
    EXPECT_GT(camera->grab(500).sequence, 1u);
}

TEST(SimCamera, DarkLampsGiveADarkPicture) {
    auto station = fast_station();
    auto camera = make_camera(sim_options(station));
    camera->start();
    const double lit = mean(camera->grab(500));
    station->lamps->fail_lamp(0);
    station->lamps->fail_lamp(1);
    const double dark = mean(camera->grab(500));
    EXPECT_LT(dark, 0.5 * lit);
}

}  // namespace
}  // namespace facestation::drivers
