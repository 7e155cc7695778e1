// The studio lamps as the station sees them: a few DMX channels, one per lamp,
// set with a fade, read back, and checked. Backends: an Enttec DMX USB Pro-compatible widget on a
// serial port (enttec_light_rig.h) or its simulation (sim_light_rig.h); chosen by device_factory.h.
//
// Failures are facestation::Error: kNotFound (no widget), kDisconnected (the widget vanished; the
// next call re-opens), kTimeout (no answer to a query), kProtocol (malformed answers),
// kInvalidArgument (levels outside 0..1, wrong channel count).
// Threads: one thread at a time.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace facestation::drivers {

enum class LampHealth : std::uint8_t { kOk, kFailed, kUnknown };

struct LightRigInfo {
    std::string serial;          // the widget's serial number (label 10), decimal digits
    int firmware = 0;            // firmware version (label 3), e.g. 0x0144
    double refresh_hz = 0.0;     // DMX refresh rate the widget reports (0: as fast as possible)
};

class LightRig {
public:
    virtual ~LightRig() = default;

    virtual LightRigInfo info() = 0;
    virtual int channel_count() const = 0;
    // Fades every lamp from its current level to levels[i] (0..1) over fade_s seconds (0: at once),
    // sending interpolated DMX frames as a console does; returns when the last frame is out.
    virtual void set_levels(std::span<const double> levels, double fade_s = 0.0) = 0;
    // The levels last sent (what the lamps are told, not what they give).
    virtual std::vector<double> levels() const = 0;
    // Per lamp, from the photometer node that echoes measured light on the widget's DMX input:
    // kFailed when a lamp told to give light gives almost none; kUnknown without a photometer.
    // Meaningful once the lamps have settled (filament lag, a few tenths of a second).
    virtual std::vector<LampHealth> lamp_health() = 0;
};

}  // namespace facestation::drivers
