// Command round trips between the host driver and the simulated scanner, over the simulated bus.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "test_support.h"

namespace facestation::drivers {
namespace {

using test::describe;
using test::expect_error;
using test::fast_station;
using test::sim_options;

TEST(ScannerSession, IdentifiesTheScanner) {
    auto scanner = make_range_scanner(sim_options(fast_station()));
    const auto id = scanner->identify();
    EXPECT_EQ(id.model, "VIVID-910 (simulated)");
    EXPECT_EQ(id.serial, "SIM-0001");
    EXPECT_EQ(id.firmware, "1.4.0");
}

TEST(ScannerSession, ConfigurationRoundTrips) {
    auto scanner = make_range_scanner(sim_options(fast_station()));
    ScannerConfig c;
    c.lens = ScannerLens::kWide;
    c.mode = ScanMode::kFast;
    c.laser_power = 99;
    c.auto_focus = false;
    c.focus_distance_mm = 1500;
    scanner->configure(c);
    EXPECT_EQ(scanner->configuration(), c);
}

TEST(ScannerSession, RejectsAnOutOfRangeConfiguration) {
    auto scanner = make_range_scanner(sim_options(fast_station()));
    ScannerConfig c;
    c.focus_distance_mm = 3000;
    const auto e = expect_error([&] { scanner->configure(c); });
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument) << describe(e);
    EXPECT_NE(std::string(e.what()).find("3000"), std::string::npos);
}

TEST(ScannerSession, FineScanIsAWholeGridWithAFace) {
    auto station = fast_station();
    auto scanner = make_range_scanner(sim_options(station));
    const auto scan = scanner->scan();
    EXPECT_EQ(scan.range.width, 640);
    EXPECT_EQ(scan.range.height, 480);
    EXPECT_EQ(scan.range.xyz.size(), 640u * 480u * 3u);
    EXPECT_EQ(scan.colour.width, 640);
    EXPECT_EQ(scan.colour.height, 480);
    EXPECT_GT(scan.range.valid_count(), 30000u);
    // Every valid sample lies in front of the scanner, near the focus distance.
    for (std::size_t i = 0; i < scan.range.valid.size(); ++i) {
        if (!scan.range.valid[i]) continue;
        ASSERT_LT(scan.range.xyz[3 * i + 2], -1000.0f);
        ASSERT_GT(scan.range.xyz[3 * i + 2], -1400.0f);
    }
}

TEST(ScannerSession, FineScanPayloadIsAtLeast98PercentOfTheBusBytes) {
    auto station = fast_station();
    auto scanner = make_range_scanner(sim_options(station));
    scanner->identify();
    const auto before = scanner->stats();
    const auto scan = scanner->scan();
    const auto after = scanner->stats();
    const double payload = static_cast<double>(after.payload_bytes - before.payload_bytes);
    const double bus = static_cast<double>(after.bus_bytes - before.bus_bytes);
    EXPECT_EQ(payload, static_cast<double>(scan.payload_bytes()));
    EXPECT_GE(payload / bus, 0.98) << payload << " / " << bus;
    // The host's count matches the bus's own.
    const auto c = station->bus->counters();
    EXPECT_EQ(c.bytes_in + c.bytes_out, after.bus_bytes);
    RecordProperty("payload_over_bus", std::to_string(payload / bus));
}

TEST(ScannerSession, FastScanIsQuarterSize) {
    auto scanner = make_range_scanner(sim_options(fast_station()));
    ScannerConfig c;
    c.mode = ScanMode::kFast;
    scanner->configure(c);
    const auto scan = scanner->scan();
    EXPECT_EQ(scan.range.width, 320);
    EXPECT_EQ(scan.range.height, 240);
    EXPECT_GT(scan.range.valid_count(), 5000u);
}

TEST(ScannerSession, ProgressRisesDuringTheSweep) {
    // At 1/10 of real time the FINE sweep takes 250 ms: long enough to catch it running on a busy CPU.
    SimStationOptions slow;
    slow.time_scale = 0.1;
    auto scanner = make_range_scanner(sim_options(make_sim_station(slow)));
    scanner->start_scan();
    const auto p0 = scanner->progress();
    EXPECT_EQ(p0.state, ScannerState::kScanning);
    EXPECT_LT(p0.sweep_fraction, 1.0);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    const auto p1 = scanner->progress();
    EXPECT_EQ(p1.state, ScannerState::kReady);
    EXPECT_DOUBLE_EQ(p1.sweep_fraction, 1.0);
    scanner->fetch();
    EXPECT_DOUBLE_EQ(scanner->progress().transfer_fraction, 1.0);
}

TEST(ScannerSession, AbortStopsTheSweepAndNothingCanBeFetched) {
    auto scanner = make_range_scanner(sim_options(fast_station()));
    scanner->start_scan();
    scanner->abort();
    EXPECT_EQ(scanner->status().state, ScannerState::kAborted);
    const auto e = expect_error([&] { scanner->fetch(); });
    EXPECT_EQ(e.code(), ErrorCode::kDevice) << describe(e);
    // And the next scan is fine.
    EXPECT_EQ(scanner->scan().range.width, 640);
}

TEST(ScannerSession, AbortFromAnotherThreadCancelsAFetch) {
    auto scanner = make_range_scanner(sim_options(fast_station()));
    scanner->start_scan();
    std::thread stopper([&] { scanner->abort(); });
    stopper.join();
    // The flag is seen at the first check in fetch() whether or not the abort got the lock first.
    try {
        scanner->fetch();
        ADD_FAILURE() << "fetch() returned after abort()";
    } catch (const Error& e) {
        EXPECT_TRUE(e.code() == ErrorCode::kCancelled || e.code() == ErrorCode::kDevice) << describe(e);
    }
}

TEST(ScannerSession, StatusReportsAConnectedIdleScanner) {
    auto scanner = make_range_scanner(sim_options(fast_station()));
    const auto s = scanner->status();
    EXPECT_TRUE(s.connected);
    EXPECT_EQ(s.state, ScannerState::kIdle);
    EXPECT_GE(s.boot_id, 1u);
}

TEST(ScannerSession, LaserOffGivesNoRange) {
    auto scanner = make_range_scanner(sim_options(fast_station()));
    ScannerConfig c;
    c.laser_power = 0;
    scanner->configure(c);
    EXPECT_EQ(scanner->scan().range.valid_count(), 0u);
}

TEST(ScannerSession, ARestartWhileIdleIsHealedByTheKeepAliveProbe) {
    auto station = fast_station();
    auto scanner = make_range_scanner(sim_options(station));
    const auto boot = scanner->status().boot_id;
    // Another handle resets the device (a power blip while nobody is scanning).
    auto other = station->bus->make_transport();
    other->open();
    ASSERT_EQ(other->reset().status, TransferStatus::kOk);
    std::this_thread::sleep_for(std::chrono::milliseconds(30));  // longer than the probe interval
    ScannerConfig c;
    c.mode = ScanMode::kFast;
    scanner->configure(c);  // no error: the probe found the restart and said HELLO again
    EXPECT_EQ(scanner->status().boot_id, boot + 1);
    EXPECT_GE(scanner->stats().reopens, 1u);
    EXPECT_EQ(scanner->scan().range.width, 320);
}

TEST(ScannerSession, TheDeviceAbandonsAScanWithoutKeepAlive) {
    auto station = fast_station({}, 5.0);
    auto scanner = make_range_scanner(sim_options(station));
    scanner->start_scan();
    // 5 device seconds would be 50 ms here: the real-time floor (1 s) is what the silence must exceed.
    std::this_thread::sleep_for(std::chrono::milliseconds(1200));
    const auto e = expect_error([&] { scanner->fetch(); });
    EXPECT_EQ(e.code(), ErrorCode::kDevice) << describe(e);
}

TEST(ScannerSession, AHostStalledByALoadedMachineKeepsItsScan) {
    // The firmware's 5 s at 1/100 of real time is 50 ms: a host held off the CPU for 300 ms (a loaded
    // machine, a page-in) keeps its scan, because the device's patience does not shrink below 1 s.
    auto station = fast_station({}, 5.0);
    auto scanner = make_range_scanner(sim_options(station));
    scanner->start_scan();
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    EXPECT_EQ(scanner->fetch().range.width, 640);
}

}  // namespace
}  // namespace facestation::drivers
