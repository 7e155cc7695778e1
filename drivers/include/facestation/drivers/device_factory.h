// Run-time choice of device backends: `usb` (libusb scanner, serial DMX widget,
// V4L2 camera), `sim` (the simulated station, sim_station.h) and `replay` (a recorded scanner
// session, session_record.h). Never #ifdef: every backend is always built.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "facestation/drivers/camera.h"
#include "facestation/drivers/enttec_light_rig.h"
#include "facestation/drivers/light_rig.h"
#include "facestation/drivers/range_scanner.h"
#include "facestation/drivers/sim_station.h"
#include "facestation/drivers/usb_range_scanner.h"
#include "facestation/drivers/usb_transport.h"

namespace facestation::drivers {

enum class Backend : std::uint8_t { kUsb, kSim, kReplay };
std::string_view backend_name(Backend backend);
std::optional<Backend> parse_backend(std::string_view name);  // "usb", "sim", "replay"

struct DeviceOptions {
    Backend backend = Backend::kSim;
    std::shared_ptr<SimStation> station;   // sim: the station to use (empty: a new one, time scale 1)
    std::string replay_path;               // replay: the recording to play
    std::string record_path;               // usb or sim: also record the scanner session here
    UsbScannerOptions scanner;             // timeouts are real milliseconds: scale them with the station
    LibusbTransportOptions usb;
    std::string dmx_device = "/dev/ttyUSB0";
    EnttecRigOptions lights;
    V4l2CameraOptions camera;
};

// Throws what the backend throws on opening; the scanner opens lazily (first call), the light rig
// and the camera at once (kNotFound without hardware). kUnsupported for lights/camera on `replay`.
std::unique_ptr<RangeScanner> make_range_scanner(const DeviceOptions& options);
std::unique_ptr<LightRig> make_light_rig(const DeviceOptions& options);
std::unique_ptr<Camera> make_camera(const DeviceOptions& options);

// The three devices of one station, owned together.
struct OpenedDevices {
    std::unique_ptr<RangeScanner> scanner;
    std::unique_ptr<LightRig> lights;
    std::unique_ptr<Camera> camera;
};
// A simulated station's scanner, lights and camera, on a station made from `station` (its person,
// camera source and time scale).
OpenedDevices open_sim_devices(SimStationOptions station);

// Scanner arrival and departure (sim: the simulated bus; usb: libusb's hot-plug callback where the
// platform has it). `callback` runs on the backend's thread while the returned watch lives.
// Throws kUnsupported for `replay`.
class DeviceWatch {
public:
    virtual ~DeviceWatch() = default;
};
std::unique_ptr<DeviceWatch> watch_scanner(const DeviceOptions& options, HotplugCallback callback);

enum class DeviceKind : std::uint8_t { kScanner, kLights, kCamera };
std::string_view device_kind_name(DeviceKind kind);

struct DeviceDescription {
    DeviceKind kind;
    Backend backend;
    std::string name;    // "VIVID-910 (simulated)", "/dev/video0"
    std::string where;   // "sim:0", "bus 1 port 4", "/dev/ttyUSB0"
};

// What is attached for `options.backend` (replay: the recording's scanner). Never throws for absent
// hardware: it is simply not listed.
std::vector<DeviceDescription> list_devices(const DeviceOptions& options);

}  // namespace facestation::drivers
