// The hardware backends on a machine without the hardware: they build, and fail cleanly with a
// typed error (not_found or disconnected), never a crash or a hang.
#include <gtest/gtest.h>

#include "test_support.h"

namespace facestation::drivers {
namespace {

using test::describe;
using test::expect_error;

DeviceOptions usb_options() {
    DeviceOptions o;
    o.backend = Backend::kUsb;
    o.scanner.transfer_timeout_ms = 100;
    o.dmx_device = "/dev/facestation-no-such-tty";
    o.camera.device = "/dev/facestation-no-such-video";
    return o;
}

bool absent(ErrorCode c) { return c == ErrorCode::kNotFound || c == ErrorCode::kDisconnected; }

TEST(HardwareBackends, ScannerWithoutAUsbDeviceIsNotFound) {
    auto scanner = make_range_scanner(usb_options());
    const auto e = expect_error([&] { scanner->identify(); });
    EXPECT_TRUE(absent(e.code())) << describe(e);
    EXPECT_NE(std::string(e.what()).find("1d50:6146"), std::string::npos) << e.what();
    EXPECT_FALSE(scanner->status().connected);
}

TEST(HardwareBackends, LibusbTransportTransfersFailWhenClosed) {
    auto t = make_libusb_transport();
    EXPECT_FALSE(t->is_open());
    std::vector<std::uint8_t> buf(16);
    EXPECT_EQ(t->bulk_in(buf, 1).status, TransferStatus::kError);
    EXPECT_NO_THROW(t->set_hotplug_callback([](HotplugEvent, const UsbDeviceInfo&) {}));
    EXPECT_NO_THROW(t->set_hotplug_callback(nullptr));
}

TEST(HardwareBackends, LightsWithoutASerialDeviceAreNotFound) {
    const auto e = expect_error([&] { make_light_rig(usb_options()); });
    EXPECT_TRUE(absent(e.code())) << describe(e);
    EXPECT_NE(std::string(e.what()).find("no-such-tty"), std::string::npos);
}

TEST(HardwareBackends, CameraWithoutAVideoDeviceIsNotFound) {
    const auto e = expect_error([&] { make_camera(usb_options()); });
    EXPECT_TRUE(absent(e.code())) << describe(e);
    EXPECT_NE(std::string(e.what()).find("no-such-video"), std::string::npos);
}

TEST(HardwareBackends, WatchingForAScannerWithoutOneIsQuiet) {
    int events = 0;
    auto watch = watch_scanner(usb_options(), [&](HotplugEvent, const UsbDeviceInfo&) { ++events; });
    watch.reset();
    EXPECT_EQ(events, 0);
}

TEST(HardwareBackends, ListingFindsNothingAndDoesNotThrow) {
    EXPECT_TRUE(list_devices(usb_options()).empty());
}

TEST(HardwareBackends, BackendsAreParsedByName) {
    EXPECT_EQ(parse_backend("usb"), Backend::kUsb);
    EXPECT_EQ(parse_backend("sim"), Backend::kSim);
    EXPECT_EQ(parse_backend("replay"), Backend::kReplay);
    EXPECT_FALSE(parse_backend("scsi"));
}

}  // namespace
}  // namespace facestation::drivers
