// The backend factory: the only place that knows which concrete classes stand behind the interfaces.
#include "facestation/drivers/device_factory.h"

#include <filesystem>

#include "facestation/core/error.h"
#include "facestation/drivers/session_record.h"

namespace facestation::drivers {

std::string_view backend_name(Backend backend) {
    switch (backend) {
        case Backend::kUsb: return "usb";
        case Backend::kSim: return "sim";
        case Backend::kReplay: return "replay";
    }
    return "sim";
}

std::optional<Backend> parse_backend(std::string_view name) {
    for (auto b : {Backend::kUsb, Backend::kSim, Backend::kReplay})
        if (backend_name(b) == name) return b;
    return std::nullopt;
}

std::string_view device_kind_name(DeviceKind kind) {
    switch (kind) {
        case DeviceKind::kScanner: return "scanner";
        case DeviceKind::kLights: return "lights";
        case DeviceKind::kCamera: return "camera";
    }
    return "scanner";
}

namespace {

std::shared_ptr<SimStation> station_of(const DeviceOptions& options) {
    return options.station ? options.station : make_sim_station();
}

// The simulated widget is shared with the station (tests make it vanish); the rig owns a port.
class SharedDmxPort final : public DmxPort {
public:
    explicit SharedDmxPort(std::shared_ptr<SimEnttecWidget> widget) : widget_(std::move(widget)) {}
    void write(std::span<const std::uint8_t> bytes) override { widget_->write(bytes); }
    std::vector<std::uint8_t> read(int timeout_ms) override { return widget_->read(timeout_ms); }
    std::string name() const override { return widget_->name(); }

private:
    std::shared_ptr<SimEnttecWidget> widget_;
};

}  // namespace

std::unique_ptr<RangeScanner> make_range_scanner(const DeviceOptions& options) {
    std::unique_ptr<UsbTransport> transport;
    switch (options.backend) {
        case Backend::kUsb: transport = make_libusb_transport(options.usb); break;
        case Backend::kSim: transport = station_of(options)->bus->make_transport(); break;
        case Backend::kReplay: transport = make_replay_transport(options.replay_path); break;
    }
    if (!options.record_path.empty() && options.backend != Backend::kReplay)
        transport = make_recording_transport(std::move(transport), options.record_path);
    return make_usb_range_scanner(std::move(transport), options.scanner);
}

std::unique_ptr<LightRig> make_light_rig(const DeviceOptions& options) {
    switch (options.backend) {
        case Backend::kUsb:
            return make_enttec_light_rig([path = options.dmx_device] { return open_serial_dmx_port(path); }, options.lights);
        case Backend::kSim: {
            const auto station = station_of(options);
            auto rig_options = options.lights;
            rig_options.channels = station->lamps->lamp_count();
            rig_options.time_scale = station->options.time_scale;
            return make_enttec_light_rig(
                [widget = station->dmx_widget]() -> std::unique_ptr<DmxPort> {
                    if (!widget->present()) throw_error(ErrorCode::kNotFound, "DMX widget sim-enttec: not attached");
                    return std::make_unique<SharedDmxPort>(widget);
                },
                rig_options);
        }
        case Backend::kReplay: break;
    }
    throw_error(ErrorCode::kUnsupported, "lights: no replay backend (recordings hold scanner sessions)");
}

std::unique_ptr<Camera> make_camera(const DeviceOptions& options) {
    switch (options.backend) {
        case Backend::kUsb: return make_v4l2_camera(options.camera);
        case Backend::kSim: {
            const auto station = station_of(options);
            SimCameraOptions camera;
            camera.time_scale = station->options.time_scale;
            camera.source = station->options.camera_source ? station->options.camera_source : station->options.source;
            camera.lamp_levels = [lamps = station->lamps] { return lamps->output(); };
            return make_sim_camera(camera, station->camera_faults);
        }
        case Backend::kReplay: break;
    }
    throw_error(ErrorCode::kUnsupported, "camera: no replay backend (recordings hold scanner sessions)");
}

namespace {
// A transport that is never opened, kept for its hot-plug callback.
class TransportWatch final : public DeviceWatch {
public:
    TransportWatch(std::unique_ptr<UsbTransport> transport, HotplugCallback callback) : transport_(std::move(transport)) {
        transport_->set_hotplug_callback(std::move(callback));
    }
    ~TransportWatch() override { transport_->set_hotplug_callback(nullptr); }

private:
    std::unique_ptr<UsbTransport> transport_;
};
}  // namespace

std::unique_ptr<DeviceWatch> watch_scanner(const DeviceOptions& options, HotplugCallback callback) {
    switch (options.backend) {
        case Backend::kUsb: return std::make_unique<TransportWatch>(make_libusb_transport(options.usb), std::move(callback));
        case Backend::kSim:
            return std::make_unique<TransportWatch>(station_of(options)->bus->make_transport(), std::move(callback));
        case Backend::kReplay: break;
    }
    throw_error(ErrorCode::kUnsupported, "scanner: a recording has no hot-plug events");
}

std::vector<DeviceDescription> list_devices(const DeviceOptions& options) {
    std::vector<DeviceDescription> out;
    switch (options.backend) {
        case Backend::kSim: {
            const auto station = station_of(options);
            if (station->bus->plugged())
                out.push_back({DeviceKind::kScanner, Backend::kSim, station->options.scanner.identity.model,
                               station->scanner->info().path});
            if (station->dmx_widget->present())
                out.push_back({DeviceKind::kLights, Backend::kSim, "Enttec DMX USB Pro (simulated), " +
                                                                       std::to_string(station->lamps->lamp_count()) + " lamps",
                               "sim:dmx0"});
            if (!station->camera_faults->stalled) out.push_back({DeviceKind::kCamera, Backend::kSim, "sim-camera", "sim:video0"});
            break;
        }
        case Backend::kUsb: {
            for (const auto& d : list_libusb_devices(options.usb.vendor_id, options.usb.product_id))
                out.push_back({DeviceKind::kScanner, Backend::kUsb, "scanner " + d.serial, d.path});
            std::error_code ec;
            if (std::filesystem::exists(options.dmx_device, ec))
                out.push_back({DeviceKind::kLights, Backend::kUsb, "DMX widget", options.dmx_device});
            if (std::filesystem::exists(options.camera.device, ec))
                out.push_back({DeviceKind::kCamera, Backend::kUsb, "V4L2 camera", options.camera.device});
            break;
        }
        case Backend::kReplay: {
            std::error_code ec;
            if (std::filesystem::exists(options.replay_path, ec))
                out.push_back({DeviceKind::kScanner, Backend::kReplay, "recorded scanner session", options.replay_path});
            break;
        }
    }
    return out;
}

OpenedDevices open_sim_devices(SimStationOptions station) {
    DeviceOptions devices;
    devices.backend = Backend::kSim;
    devices.station = make_sim_station(std::move(station));
    return {make_range_scanner(devices), make_light_rig(devices), make_camera(devices)};
}

}  // namespace facestation::drivers
