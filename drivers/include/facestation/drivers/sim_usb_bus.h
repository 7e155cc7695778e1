// A simulated USB bus: carries the host's bulk transfers, byte for byte, to a
// simulated device and its answers back, with the link's timing (bytes / rate, scaled by the
// time-scale factor), hot-plug, and scriptable faults (item 6). make_transport() gives the host a
// UsbTransport indistinguishable from the libusb one, so the host protocol code, its timeouts and
// retries run exactly as on hardware.
//
// Faults are armed per test with inject(); each is triggered by the scan-data traffic (the answers
// to READ_CHUNK), so a test can say "unplug while the third chunk is on the wire" without knowing
// how many status polls came before.
//
// Threads: every member may be called from any thread (one mutex guards the bus state). Device
// callbacks run with the bus mutex held, on the thread of the host transfer that caused them.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "facestation/drivers/usb_transport.h"

namespace facestation::drivers {

// The device side of the bus.
class SimUsbDevice {
public:
    using Send = std::function<void(std::vector<std::uint8_t>)>;
    virtual ~SimUsbDevice() = default;
    // One host OUT transfer; answers (one IN transfer each) go through `send`.
    virtual void on_bulk_out(std::span<const std::uint8_t> data, const Send& send) = 0;
    // Power cycle or firmware restart: all volatile state is lost.
    virtual void on_reset() = 0;
    virtual UsbDeviceInfo info() const = 0;
};

enum class BusFault : std::uint8_t {
    kUnplug,     // the cable goes mid-transfer; back after duration_s (0: until plug())
    kStall,      // the bulk IN endpoint halts (the answer is lost) until the host clears it
    kTimeout,    // the device stops answering for duration_s
    kDrop,       // the answer never arrives
    kDuplicate,  // the answer arrives twice
    kCorrupt,    // one byte of the answer flips
    kReset,      // the device's firmware restarts (scan state lost), the answer is lost
};

std::string_view bus_fault_name(BusFault fault);
std::optional<BusFault> parse_bus_fault(std::string_view name);  // "unplug", "stall", ...

struct FaultSpec {
    BusFault kind = BusFault::kDrop;
    int after_data_packets = 2;  // scan-data answers that pass untouched before the first hit
    int count = 1;               // scan-data answers hit (drop, duplicate, corrupt, stall, reset)
    double duration_s = 0.0;     // device seconds (scaled): silence for kTimeout, absence for kUnplug
};

struct SimUsbBusOptions {
    double time_scale = 1.0;              // real seconds per device second (0.01: 100 x faster)
    double bytes_per_second = 20.0e6;     // sustained bulk rate of the link (USB 2.0 high speed, bulk)
};

struct BusCounters {
    std::uint64_t bytes_out = 0;   // host -> device, delivered
    std::uint64_t bytes_in = 0;    // device -> host, delivered
    std::uint64_t faults_fired = 0;
    std::uint64_t plug_events = 0;
};

class SimUsbBus : public std::enable_shared_from_this<SimUsbBus> {
public:
    static std::shared_ptr<SimUsbBus> create(const SimUsbBusOptions& options = {});

    // Plugs `device` in (replacing any other). Fires kArrived.
    void attach(std::shared_ptr<SimUsbDevice> device);
    void unplug();   // fires kLeft; open transports see kNoDevice from now on
    void plug();     // the same device comes back, freshly powered (on_reset); fires kArrived
    bool plugged();

    void inject(const FaultSpec& fault);
    void clear_faults();
    BusCounters counters();
    double time_scale() const { return options_.time_scale; }

    // A host-side transport onto this bus.
    std::unique_ptr<UsbTransport> make_transport();

    explicit SimUsbBus(const SimUsbBusOptions& options);  // use create()
    ~SimUsbBus();
    SimUsbBus(const SimUsbBus&) = delete;
    SimUsbBus& operator=(const SimUsbBus&) = delete;

private:
    struct Impl;
    friend class SimUsbTransport;
    void plug_locked(std::unique_lock<std::mutex>& lock);
    void unplug_locked(std::unique_lock<std::mutex>& lock);
    void apply_replug(std::unique_lock<std::mutex>& lock);
    void device_send(Impl& state, std::vector<std::uint8_t> bytes);

    SimUsbBusOptions options_;
    std::unique_ptr<Impl> impl_;
};

}  // namespace facestation::drivers
