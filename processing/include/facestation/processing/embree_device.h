// The one Embree device of the process. Devices own thread pools, so Embree
// advises sharing one; the renderer, the surface queries and the simulated scanner all
// take it from here. An inline function's static is one object across translation units.
#pragma once

#include <embree3/rtcore.h>

#include <string>

#include "facestation/core/error.h"

namespace facestation::processing {

inline RTCDevice embree_device() {
    static RTCDevice device = [] {
        RTCDevice d = rtcNewDevice("verbose=0");
        if (!d) throw_error(ErrorCode::kInternal, "Embree: cannot create a device (error " + std::to_string(rtcGetDeviceError(nullptr)) + ")");
        return d;
    }();
    return device;
}

}  // namespace facestation::processing
