// Every fault the simulated bus can inject: a transient one is cured inside the scan (retry, resume
// from the last good chunk) and the scan is bit-identical to a clean one; a persistent one surfaces
// as the typed error with a message naming the request, no partial scan escapes, and the next scan
// after the fault succeeds.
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

class FaultInjection : public ::testing::Test {
protected:
    void SetUp() override {
        station_ = fast_station();
        scanner_ = make_range_scanner(sim_options(station_));
        reference_ = scanner_->scan();
    }

    void expect_identical(const ScanImages& s) const {
        EXPECT_EQ(s.range.xyz, reference_.range.xyz);
        EXPECT_EQ(s.range.valid, reference_.range.valid);
        EXPECT_EQ(s.colour.rgb, reference_.colour.rgb);
    }

    // Nothing of a failed scan reached the caller: only the reference scan's bytes were delivered.
    void expect_no_partial_scan() const { EXPECT_EQ(scanner_->stats().payload_bytes, reference_.payload_bytes()); }

    // The scan after a failure: the fault is cleared (device back, healthy) and the scan is whole.
    void expect_recovery() {
        station_->bus->clear_faults();
        station_->bus->plug();
        expect_identical(scanner_->scan());
    }

    std::shared_ptr<SimStation> station_;
    std::unique_ptr<RangeScanner> scanner_;
    ScanImages reference_;
};

TEST_F(FaultInjection, ADroppedChunkIsFetchedAgain) {
    station_->bus->inject({BusFault::kDrop, 3, 1, 0.0});
    const auto s = scanner_->scan();
    expect_identical(s);
    EXPECT_GE(scanner_->stats().retries, 1u);
}

TEST_F(FaultInjection, PersistentDropsSurfaceAsTimeout) {
    station_->bus->inject({BusFault::kDrop, 3, 1000, 0.0});
    const auto e = expect_error([&] { scanner_->scan(); });
    expect_no_partial_scan();
    EXPECT_EQ(e.code(), ErrorCode::kTimeout) << describe(e);
    EXPECT_TRUE(e.recoverable());
    EXPECT_NE(std::string(e.what()).find("READ_CHUNK"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("4 attempts"), std::string::npos) << e.what();
    expect_recovery();
}

TEST_F(FaultInjection, DuplicatedPacketsAreDroppedBySequenceNumber) {
    station_->bus->inject({BusFault::kDuplicate, 2, 5, 0.0});
    const auto before = scanner_->stats().stale_packets;
    expect_identical(scanner_->scan());
    EXPECT_GE(scanner_->stats().stale_packets - before, 1u);
}

TEST_F(FaultInjection, ACorruptChunkIsFetchedAgain) {
    station_->bus->inject({BusFault::kCorrupt, 4, 1, 0.0});
    expect_identical(scanner_->scan());
    EXPECT_GE(scanner_->stats().corrupt_packets, 1u);
}

TEST_F(FaultInjection, PersistentCorruptionSurfacesAsProtocolError) {
    station_->bus->inject({BusFault::kCorrupt, 4, 1000, 0.0});
    const auto e = expect_error([&] { scanner_->scan(); });
    expect_no_partial_scan();
    EXPECT_EQ(e.code(), ErrorCode::kProtocol) << describe(e);
    EXPECT_FALSE(e.recoverable());
    EXPECT_NE(std::string(e.what()).find("corrupt"), std::string::npos) << e.what();
    expect_recovery();
}

TEST_F(FaultInjection, AStallIsClearedAndTheChunkFetchedAgain) {
    station_->bus->inject({BusFault::kStall, 1, 1, 0.0});
    expect_identical(scanner_->scan());
    EXPECT_GE(scanner_->stats().stalls_cleared, 1u);
}

TEST_F(FaultInjection, PersistentStallsSurfaceAsDeviceError) {
    station_->bus->inject({BusFault::kStall, 1, 1000, 0.0});
    const auto e = expect_error([&] { scanner_->scan(); });
    expect_no_partial_scan();
    EXPECT_EQ(e.code(), ErrorCode::kDevice) << describe(e);
    EXPECT_NE(std::string(e.what()).find("stalled"), std::string::npos) << e.what();
    expect_recovery();
}

TEST_F(FaultInjection, ABriefSilenceIsRiddenOut) {
    // 2 device seconds = 20 ms here, shorter than one transfer timeout.
    station_->bus->inject({BusFault::kTimeout, 2, 1, 2.0});
    expect_identical(scanner_->scan());
}

TEST_F(FaultInjection, AHungDeviceSurfacesAsTimeoutAndAPortResetRevivesIt) {
    station_->bus->inject({BusFault::kTimeout, 2, 1, 1000.0});
    const auto e = expect_error([&] { scanner_->scan(); });
    expect_no_partial_scan();
    EXPECT_EQ(e.code(), ErrorCode::kTimeout) << describe(e);
    // No clear_faults(): the host's own USB reset must bring the device back.
    expect_identical(scanner_->scan());
    EXPECT_GE(scanner_->stats().reopens, 1u);
}

TEST_F(FaultInjection, UnplugMidTransferSurfacesAsDisconnected) {
    station_->bus->inject({BusFault::kUnplug, 5, 1, 0.0});
    const auto e = expect_error([&] { scanner_->scan(); });
    expect_no_partial_scan();
    EXPECT_EQ(e.code(), ErrorCode::kDisconnected) << describe(e);
    EXPECT_TRUE(e.recoverable());
    EXPECT_NE(std::string(e.what()).find("disconnected"), std::string::npos) << e.what();
    // While it is away: not found.
    const auto gone = expect_error([&] { scanner_->scan(); });
    EXPECT_EQ(gone.code(), ErrorCode::kNotFound) << describe(gone);
    expect_recovery();
}

TEST_F(FaultInjection, ADeviceThatComesBackByItselfIsUsedAgain) {
    station_->bus->inject({BusFault::kUnplug, 5, 1, 5.0});  // back after 5 device s = 50 ms
    EXPECT_EQ(expect_error([&] { scanner_->scan(); }).code(), ErrorCode::kDisconnected);
    expect_no_partial_scan();
    std::this_thread::sleep_for(std::chrono::milliseconds(70));
    expect_identical(scanner_->scan());
}

TEST_F(FaultInjection, AFirmwareResetLosesTheScanAndSaysSo) {
    station_->bus->inject({BusFault::kReset, 3, 1, 0.0});
    const auto e = expect_error([&] { scanner_->scan(); });
    expect_no_partial_scan();
    EXPECT_EQ(e.code(), ErrorCode::kDevice) << describe(e);
    EXPECT_NE(std::string(e.what()).find("restarted"), std::string::npos) << e.what();
    expect_recovery();
}

TEST_F(FaultInjection, FaultsAreParsedByName) {
    for (const char* name : {"unplug", "stall", "timeout", "corrupt", "drop", "duplicate", "reset"}) {
        const auto f = parse_bus_fault(name);
        ASSERT_TRUE(f) << name;
        EXPECT_EQ(bus_fault_name(*f), name);
    }
    EXPECT_FALSE(parse_bus_fault("fire"));
}

}  // namespace
}  // namespace facestation::drivers
