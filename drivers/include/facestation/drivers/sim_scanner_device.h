// The simulated scanner's firmware: a state machine behind the simulated USB bus that decodes
// commands from bytes and answers in bytes, with the shared protocol code (scanner_protocol.h). Sweep
// times are the real device's (VIVID 910 specification: FINE 2.5 s, FAST 0.3 s) multiplied by the time scale.
// Frames come from a FrameSource; lamp levels from a provider (the simulated light rig), read at the
// start of each sweep.
//
// Threads: called by the bus with its mutex held; the device itself holds no lock.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "facestation/drivers/frame_source.h"
#include "facestation/drivers/scanner_protocol.h"
#include "facestation/drivers/sim_usb_bus.h"

namespace facestation::drivers {

struct SimScannerOptions {
    ScannerIdentity identity{"VIVID-910 (simulated)", "SIM-0001", "1.4.0"};
    UsbDeviceInfo usb{0x1d50, 0x6146, "SIM-0001", "sim:0"};
    double time_scale = 1.0;
    double fine_sweep_s = 2.5;
    double fast_sweep_s = 0.3;
    double keepalive_timeout_s = 5.0;  // no packet for this long during a scan: the scan is abandoned
    // ... but never sooner than this many real seconds: the simulation's clock runs time_scale times
    // faster, the host's scheduling does not (at 0.02, 5 s would be 100 ms, less than a loaded
    // machine may keep a process waiting).
    double keepalive_floor_real_s = 1.0;
    std::uint32_t chunk_size = static_cast<std::uint32_t>(protocol::kDefaultChunkSize);
    FrameSource source;                                  // empty: make_synthetic_head_source()
    std::function<std::vector<double>()> lamp_levels;    // empty: two lamps at full output
};

class SimScannerDevice final : public SimUsbDevice {
public:
    explicit SimScannerDevice(SimScannerOptions options = {});

    void on_bulk_out(std::span<const std::uint8_t> data, const Send& send) override;
    void on_reset() override;
    UsbDeviceInfo info() const override { return options_.usb; }

    std::uint32_t boot_id() const { return boot_id_; }
    std::uint32_t scans_taken() const { return scans_taken_; }
    // Replaces the frame source (between scans).
    void set_source(FrameSource source) { options_.source = std::move(source); }

private:
    using Clock = std::chrono::steady_clock;
    void answer(const protocol::Packet& request, protocol::Status status, std::span<const std::uint8_t> payload,
                const Send& send);
    void handle(const protocol::Packet& request, const Send& send);
    void update(Clock::time_point now);
    double sweep_seconds() const;

    SimScannerOptions options_;
    std::uint32_t boot_id_ = 0;
    bool session_ = false;          // HELLO seen since the last restart
    ScannerConfig config_;
    ScannerState state_ = ScannerState::kIdle;
    Clock::time_point sweep_start_{};
    Clock::time_point last_packet_{};
    std::vector<double> sweep_lamps_;
    std::uint32_t scan_id_ = 0;
    std::uint32_t scans_taken_ = 0;
    protocol::ScanInfo info_;
    std::vector<std::uint8_t> blob_;  // the finished scan, packed (PROTOCOL.md, scan data)
    std::vector<std::uint8_t> scratch_payload_, scratch_packet_;
};

}  // namespace facestation::drivers
