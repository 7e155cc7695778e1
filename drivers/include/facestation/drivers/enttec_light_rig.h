// LightRig over an Enttec DMX USB Pro-compatible widget: label 6 frames for output (fades are
// interpolated on the host, about 40 frames/s, tungsten lamps), label 3 / 10 queries for info, label 5
// (DMX input) from the photometer node for lamp health.
#pragma once

#include <functional>
#include <memory>

#include "facestation/drivers/dmx_port.h"
#include "facestation/drivers/light_rig.h"

namespace facestation::drivers {

struct EnttecRigOptions {
    int channels = 2;                 // lamps on DMX channels 1..channels
    double frame_rate_hz = 40.0;      // during fades
    double time_scale = 1.0;          // scales fade durations (tests)
    int query_timeout_ms = 500;
    double failed_fraction = 0.25;    // measured / commanded below this: the lamp failed
};

// Opens a port (throws kNotFound while the widget is absent). Called at construction and again after
// the widget vanished (a USB serial device comes back as a new device node).
using DmxPortOpener = std::function<std::unique_ptr<DmxPort>()>;

// Opens the port at once (throws what `open` throws). When a call finds the widget gone it throws
// kDisconnected and drops the port; the next call re-opens it through `open`, re-sends the levels
// and carries on.
std::unique_ptr<LightRig> make_enttec_light_rig(DmxPortOpener open, const EnttecRigOptions& options = {});

}  // namespace facestation::drivers
