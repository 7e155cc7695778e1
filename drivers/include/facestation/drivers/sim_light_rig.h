// The simulated lamps and DMX widget: SimLampRig models each lamp's light output (first-order
// filament lag, slower falling than rising, tungsten lamps; a lamp can fail); SimEnttecWidget is a
// DmxPort that parses Enttec messages, drives the rig from label 6 frames, answers label 3 and 10
// queries, and echoes the measured output on label 5 as the station's photometer node would. The
// simulated scanner and camera read the rig's output, so a failed lamp darkens their colour images.
//
// Threads: all members of both classes may be called from any thread.
#pragma once

#include <chrono>
#include <memory>
#include <mutex>
#include <vector>

#include "facestation/drivers/dmx_port.h"
#include "facestation/drivers/enttec_protocol.h"

namespace facestation::drivers {

struct SimLampOptions {
    int lamps = 2;
    double rise_tau_s = 0.15;   // 500-1000 W halogen
    double fall_tau_s = 0.25;
    double time_scale = 1.0;
};

class SimLampRig {
public:
    explicit SimLampRig(const SimLampOptions& options = {});
    // DMX slot values (channel 1 first); missing channels keep their level.
    void set_dmx(std::span<const std::uint8_t> slots);
    // Light output of each lamp now, 0..1.
    std::vector<double> output();
    // Jumps every lamp to its target, as if it had been on for a long time.
    void settle();
    void fail_lamp(int lamp);     // the filament breaks: no more light from it
    void repair_lamp(int lamp);
    int lamp_count() const { return options_.lamps; }

private:
    using Clock = std::chrono::steady_clock;
    void advance(Clock::time_point now);  // mutex held

    SimLampOptions options_;
    std::mutex mutex_;  // guards the state below
    Clock::time_point last_{};
    std::vector<double> target_, output_;
    std::vector<bool> failed_;
};

class SimEnttecWidget final : public DmxPort {
public:
    explicit SimEnttecWidget(std::shared_ptr<SimLampRig> rig, std::uint32_t serial = 12345678);

    void write(std::span<const std::uint8_t> bytes) override;
    std::vector<std::uint8_t> read(int timeout_ms) override;
    std::string name() const override { return "sim-enttec"; }

    // Fault: the widget vanishes (USB cable pulled); every call throws kDisconnected until restored.
    void vanish();
    void restore();
    bool present();

private:
    std::shared_ptr<SimLampRig> rig_;
    std::uint32_t serial_;
    std::mutex mutex_;  // guards the state below
    enttec::Parser parser_;
    std::vector<std::uint8_t> to_host_;
    bool present_ = true;
};

}  // namespace facestation::drivers
