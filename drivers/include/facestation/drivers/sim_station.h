// The simulated station: one simulated USB bus with the simulated scanner on it, the simulated lamps
// behind a simulated Enttec widget, and the simulated camera's fault switch, all sharing one time
// scale and one frame source. Tests and the CLI hold it to inject faults while the host talks to the
// devices through the ordinary interfaces (device_factory.h, backend `sim`).
#pragma once

#include <memory>

#include "facestation/drivers/frame_source.h"
#include "facestation/drivers/sim_camera.h"
#include "facestation/drivers/sim_light_rig.h"
#include "facestation/drivers/sim_scanner_device.h"
#include "facestation/drivers/sim_usb_bus.h"

namespace facestation::drivers {

struct SimStationOptions {
    double time_scale = 1.0;            // real seconds per device second
    FrameSource source;                 // empty: make_synthetic_head_source()
    FrameSource camera_source;          // the 2D camera's pictures; empty: `source`
    SimUsbBusOptions bus;               // its time_scale is overridden by time_scale
    SimScannerOptions scanner;          // its time_scale, source and lamp_levels are overridden
    SimLampOptions lamps;               // its time_scale is overridden
    double initial_lamp_level = 0.8;    // the rig starts lit (a station is powered up lit)
};

struct SimStation {
    SimStationOptions options;
    std::shared_ptr<SimUsbBus> bus;
    std::shared_ptr<SimScannerDevice> scanner;
    std::shared_ptr<SimLampRig> lamps;
    std::shared_ptr<SimEnttecWidget> dmx_widget;
    std::shared_ptr<SimCameraFaults> camera_faults;
};

std::shared_ptr<SimStation> make_sim_station(SimStationOptions options = {});

}  // namespace facestation::drivers
