// The lowest level of the scanner's data path: one USB device's vendor interface with a bulk OUT and a
// bulk IN endpoint. Two backends carry the same bytes: libusb-1.0 for hardware
// (make_libusb_transport) and the simulated bus (sim_usb_bus.h). The host protocol code above it
// (usb_range_scanner.h) cannot tell them apart.
//
// Transfers report their outcome as a TransferStatus rather than throwing, because timeouts and stalls
// are expected events that the protocol layer retries; open() throws, since without a device there is
// nothing to retry. libusb's error codes become TransferStatus / Error in exactly one function
// (libusb_transport.cpp, to_transfer_status).
//
// Threads: transfers from one thread at a time; the hot-plug callback runs on the backend's thread.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace facestation::drivers {

enum class TransferStatus : std::uint8_t {
    kOk,
    kTimeout,     // nothing (or not everything) moved within the timeout
    kStall,       // the endpoint halted: clear_halt() before the next transfer on it
    kNoDevice,    // unplugged or re-enumerated: open() again
    kOverflow,    // the device sent more than the buffer holds
    kError,       // any other I/O failure
};

std::string_view transfer_status_name(TransferStatus status);

struct TransferResult {
    TransferStatus status = TransferStatus::kOk;
    std::size_t bytes = 0;   // bytes moved (for IN: bytes written to the buffer)
    std::string detail;      // the backend's own words ("LIBUSB_ERROR_PIPE"), for messages
};

enum class Endpoint : std::uint8_t { kBulkOut, kBulkIn };

struct UsbDeviceInfo {
    std::uint16_t vendor_id = 0;
    std::uint16_t product_id = 0;
    std::string serial;
    std::string path;  // "bus 1 port 4" or "sim:0"
};

enum class HotplugEvent : std::uint8_t { kArrived, kLeft };
using HotplugCallback = std::function<void(HotplugEvent, const UsbDeviceInfo&)>;

class UsbTransport {
public:
    virtual ~UsbTransport() = default;

    // Finds the device, opens it and claims its vendor interface. Throws Error(kNotFound) when no
    // such device is attached, Error(kBusy) when another process holds the interface, Error(kIo) or
    // Error(kDisconnected) otherwise. Calling open() on an open transport re-opens it.
    virtual void open() = 0;
    // Releases the interface and closes the device; no-op when closed.
    virtual void close() = 0;
    virtual bool is_open() const = 0;

    virtual TransferResult bulk_out(std::span<const std::uint8_t> data, int timeout_ms) = 0;
    // Reads one transfer (the device ends each packet with a short or zero-length USB packet).
    virtual TransferResult bulk_in(std::span<std::uint8_t> buffer, int timeout_ms) = 0;
    virtual TransferResult clear_halt(Endpoint endpoint) = 0;
    // USB port reset: the device re-initialises; the transport stays open unless the device
    // re-enumerates (then kNoDevice, and open() again).
    virtual TransferResult reset() = 0;

    // Arrival and departure of matching devices. Replaces any earlier callback; nullptr removes it.
    // The callback runs on the backend's event thread (libusb) or on the thread that caused the event
    // (simulated bus); it must not throw and should only record the event (hand failures on as
    // std::exception_ptr if it must).
    virtual void set_hotplug_callback(HotplugCallback callback) = 0;
    virtual UsbDeviceInfo info() const = 0;
};

struct LibusbTransportOptions {
    std::uint16_t vendor_id = 0x1d50;   // the station's scanner bridge (PROTOCOL.md)
    std::uint16_t product_id = 0x6146;
    std::string serial;                 // empty: the first matching device
    int interface_number = 0;
    std::uint8_t endpoint_out = 0x01;
    std::uint8_t endpoint_in = 0x81;
};

// The hardware backend. Does not touch USB until open().
std::unique_ptr<UsbTransport> make_libusb_transport(const LibusbTransportOptions& options = {});

// Devices matching vendor/product on the real buses (empty when none, or when libusb cannot start).
std::vector<UsbDeviceInfo> list_libusb_devices(std::uint16_t vendor_id, std::uint16_t product_id);

}  // namespace facestation::drivers
