// Wires the simulated devices together: the scanner's and camera's lamp levels come from the lamp rig.
#include "facestation/drivers/sim_station.h"

namespace facestation::drivers {

std::shared_ptr<SimStation> make_sim_station(SimStationOptions options) {
    auto station = std::make_shared<SimStation>();
    if (!options.source) options.source = make_synthetic_head_source();
    options.bus.time_scale = options.time_scale;
    options.lamps.time_scale = options.time_scale;
    options.scanner.time_scale = options.time_scale;
    options.scanner.source = options.source;
    station->lamps = std::make_shared<SimLampRig>(options.lamps);
    {
        const auto level = static_cast<std::uint8_t>(options.initial_lamp_level * 255.0 + 0.5);
        std::vector<std::uint8_t> slots(static_cast<std::size_t>(options.lamps.lamps), level);
        station->lamps->set_dmx(slots);
        station->lamps->settle();
    }
    // Shared, not weak: devices made from a station keep its lamps alive (the rig owns nothing, so no cycle).
    options.scanner.lamp_levels = [lamps = station->lamps] { return lamps->output(); };
    station->bus = SimUsbBus::create(options.bus);
    station->scanner = std::make_shared<SimScannerDevice>(options.scanner);
    station->bus->attach(station->scanner);
    station->dmx_widget = std::make_shared<SimEnttecWidget>(station->lamps);
    station->camera_faults = std::make_shared<SimCameraFaults>();
    station->options = std::move(options);
    return station;
}

}  // namespace facestation::drivers
