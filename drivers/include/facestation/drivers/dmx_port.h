// The byte pipe to a DMX widget: the kernel's serial device for an Enttec DMX USB Pro (it is an FTDI
// USB serial chip; OLA opens it at 115200 8N1, Enttec DMX USB Pro) or the simulated widget. The widget
// makes the DMX signal itself, so the host only moves Enttec messages.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace facestation::drivers {

class DmxPort {
public:
    virtual ~DmxPort() = default;
    // Throws Error(kDisconnected) if the widget went away, Error(kIo) otherwise.
    virtual void write(std::span<const std::uint8_t> bytes) = 0;
    // Bytes that arrived within timeout_ms (empty on timeout). Throws like write().
    virtual std::vector<std::uint8_t> read(int timeout_ms) = 0;
    virtual std::string name() const = 0;
};

// Opens `path` (e.g. /dev/ttyUSB0) raw at 115200 8N1. Throws Error(kNotFound) if it does not exist,
// Error(kIo) if it cannot be configured, Error(kBusy) if it is in use.
std::unique_ptr<DmxPort> open_serial_dmx_port(const std::string& path);

}  // namespace facestation::drivers
