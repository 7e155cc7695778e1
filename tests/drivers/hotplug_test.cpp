// Hot-plug on the simulated bus: the device appears, disappears mid-scan, reappears, and the next
// scan succeeds; transports see the events through their callback.
#include <gtest/gtest.h>

#include <mutex>
#include <thread>
#include <vector>

#include "test_support.h"

namespace facestation::drivers {
namespace {

using test::describe;
using test::expect_error;
using test::fast_station;
using test::sim_options;

struct EventLog {
    std::mutex mutex;
    std::vector<HotplugEvent> events;
    void add(HotplugEvent e) {
        std::lock_guard lock(mutex);
        events.push_back(e);
    }
    std::vector<HotplugEvent> get() {
        std::lock_guard lock(mutex);
        return events;
    }
};

TEST(Hotplug, DeviceLeavesMidScanAndTheNextScanAfterItReturnsSucceeds) {
    auto station = fast_station();
    EventLog log;
    const auto watch = watch_scanner(sim_options(station), [&](HotplugEvent e, const UsbDeviceInfo& info) {
        EXPECT_EQ(info.vendor_id, 0x1d50);
        log.add(e);
    });
    auto scanner = make_range_scanner(sim_options(station));
    EXPECT_EQ(scanner->scan().range.width, 640);

    station->bus->inject({BusFault::kUnplug, 10, 1, 0.0});
    const auto e = expect_error([&] { scanner->scan(); });
    EXPECT_EQ(e.code(), ErrorCode::kDisconnected) << describe(e);
    EXPECT_FALSE(station->bus->plugged());
    EXPECT_FALSE(scanner->status().connected);

    station->bus->plug();
    EXPECT_EQ(log.get(), (std::vector<HotplugEvent>{HotplugEvent::kLeft, HotplugEvent::kArrived}));
    EXPECT_EQ(scanner->scan().range.valid_count() > 0, true);
    EXPECT_TRUE(scanner->status().connected);
}

TEST(Hotplug, ADeviceArrivingLaterIsFound) {
    auto station = fast_station();
    station->bus->unplug();
    auto scanner = make_range_scanner(sim_options(station));
    EXPECT_EQ(expect_error([&] { scanner->identify(); }).code(), ErrorCode::kNotFound);
    std::thread later([&] { station->bus->plug(); });
    later.join();
    EXPECT_EQ(scanner->identify().serial, "SIM-0001");
}

TEST(Hotplug, AHandleOpenedBeforeAReplugIsDead) {
    auto station = fast_station();
    auto t = station->bus->make_transport();
    t->open();
    station->bus->unplug();
    station->bus->plug();
    std::vector<std::uint8_t> buf(64);
    EXPECT_EQ(t->bulk_in(buf, 1).status, TransferStatus::kNoDevice);
    t->open();
    EXPECT_EQ(t->bulk_in(buf, 1).status, TransferStatus::kTimeout);
}

}  // namespace
}  // namespace facestation::drivers
