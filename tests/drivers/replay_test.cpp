// Record a scanner session on the simulated bus, replay it through the same host code.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "test_support.h"

namespace facestation::drivers {
namespace {

using test::describe;
using test::expect_error;
using test::fast_station;
using test::sim_options;

std::string temp_path(const std::string& name) {
    return (std::filesystem::temp_directory_path() / ("facestation_drivers_" + name + "_" + std::to_string(::getpid()))).string();
}

TEST(Replay, ARecordedScanReplaysIdentically) {
    const auto path = temp_path("session.rec");
    ScanImages recorded;
    ScannerIdentity id;
    {
        auto options = sim_options(fast_station());
        options.record_path = path;
        auto scanner = make_range_scanner(options);
        id = scanner->identify();
        recorded = scanner->scan();
    }
    DeviceOptions replay;
    replay.backend = Backend::kReplay;
    replay.replay_path = path;
    replay.scanner.poll_interval_ms = 0;
    replay.scanner.keepalive_probe_s = 0.0;  // probes the recording never saw are answered too
    auto scanner = make_range_scanner(replay);
    EXPECT_EQ(scanner->identify().serial, id.serial);
    const auto replayed = scanner->scan();
    EXPECT_EQ(replayed.range.xyz, recorded.range.xyz);
    EXPECT_EQ(replayed.colour.rgb, recorded.colour.rgb);
    EXPECT_EQ(list_devices(replay).size(), 1u);
    std::filesystem::remove(path);
}

TEST(Replay, ARequestTheRecordingDoesNotHoldFails) {
    const auto path = temp_path("short.rec");
    {
        auto options = sim_options(fast_station());
        options.record_path = path;
        make_range_scanner(options)->identify();
    }
    DeviceOptions replay;
    replay.backend = Backend::kReplay;
    replay.replay_path = path;
    auto scanner = make_range_scanner(replay);
    scanner->identify();
    const auto e = expect_error([&] { scanner->start_scan(); });
    EXPECT_EQ(e.code(), ErrorCode::kIo) << describe(e);
    EXPECT_NE(std::string(e.what()).find("replay diverged"), std::string::npos) << e.what();
    std::filesystem::remove(path);
}

TEST(Replay, MissingAndForeignFilesAreTypedErrors) {
    DeviceOptions replay;
    replay.backend = Backend::kReplay;
    replay.replay_path = temp_path("missing.rec");
    EXPECT_EQ(expect_error([&] { make_range_scanner(replay); }).code(), ErrorCode::kNotFound);
    replay.replay_path = temp_path("foreign.rec");
    std::ofstream(replay.replay_path) << "not a recording";
    EXPECT_EQ(expect_error([&] { make_range_scanner(replay); }).code(), ErrorCode::kCorrupt);
    std::filesystem::remove(replay.replay_path);
    EXPECT_EQ(expect_error([&] { make_light_rig(replay); }).code(), ErrorCode::kUnsupported);
}

}  // namespace
}  // namespace facestation::drivers
