// Simulated lamps (first-order filament lag, failures) and the simulated Enttec widget in front of them.
#include "facestation/drivers/sim_light_rig.h"

#include <algorithm>
#include <cmath>
#include <thread>
#include <utility>

#include "facestation/core/error.h"

namespace facestation::drivers {

SimLampRig::SimLampRig(const SimLampOptions& options)
    : options_(options),
      target_(static_cast<std::size_t>(options.lamps), 0.0),
      output_(static_cast<std::size_t>(options.lamps), 0.0),
      failed_(static_cast<std::size_t>(options.lamps), false) {
    last_ = Clock::now();
}

void SimLampRig::advance(Clock::time_point now) {
    const double dt = std::chrono::duration<double>(now - last_).count() / options_.time_scale;
    last_ = now;
    for (std::size_t i = 0; i < output_.size(); ++i) {
        const double target = failed_[i] ? 0.0 : target_[i];
        // The filament heats faster than it cools (tungsten lamps).
        const double tau = target > output_[i] ? options_.rise_tau_s : options_.fall_tau_s;
        output_[i] = target + (output_[i] - target) * std::exp(-dt / tau);
    }
}

void SimLampRig::set_dmx(std::span<const std::uint8_t> slots) {
    std::lock_guard lock(mutex_);
    advance(Clock::now());
    for (std::size_t i = 0; i < target_.size() && i < slots.size(); ++i) target_[i] = slots[i] / 255.0;
}

std::vector<double> SimLampRig::output() {
    std::lock_guard lock(mutex_);
    advance(Clock::now());
    return output_;
}

void SimLampRig::settle() {
    std::lock_guard lock(mutex_);
    last_ = Clock::now();
    for (std::size_t i = 0; i < output_.size(); ++i) output_[i] = failed_[i] ? 0.0 : target_[i];
}

void SimLampRig::fail_lamp(int lamp) {
    std::lock_guard lock(mutex_);
    advance(Clock::now());
    failed_.at(static_cast<std::size_t>(lamp)) = true;
    output_[static_cast<std::size_t>(lamp)] = 0.0;  // a broken filament gives no light at once
}

void SimLampRig::repair_lamp(int lamp) {
    std::lock_guard lock(mutex_);
    advance(Clock::now());
    failed_.at(static_cast<std::size_t>(lamp)) = false;
}

SimEnttecWidget::SimEnttecWidget(std::shared_ptr<SimLampRig> rig, std::uint32_t serial)
    : rig_(std::move(rig)), serial_(serial) {}

void SimEnttecWidget::write(std::span<const std::uint8_t> bytes) {
    std::lock_guard lock(mutex_);
    if (!present_) throw_error(ErrorCode::kDisconnected, "DMX widget sim-enttec: disconnected");
    parser_.feed(bytes);
    while (auto m = parser_.next()) {
        switch (m->label) {
            case enttec::kLabelSendDmx:
                if (!m->data.empty() && m->data[0] == 0x00) {
                    rig_->set_dmx(std::span(m->data).subspan(1));
                    // The photometer node answers each frame with the light it measures, per lamp.
                    const auto out = rig_->output();
                    std::vector<std::uint8_t> echo{0, 0};
                    for (const double o : out) echo.push_back(static_cast<std::uint8_t>(std::lround(std::clamp(o, 0.0, 1.0) * 255.0)));
                    const auto msg = enttec::encode(enttec::kLabelReceivedDmx, echo);
                    to_host_.insert(to_host_.end(), msg.begin(), msg.end());
                }
                break;
            case enttec::kLabelGetParameters: {
                // Firmware 1.44, break 9 x 10.67 us, MAB 1 x 10.67 us, 40 packets/s (Enttec DMX USB Pro
                // API 1.44).
                const std::uint8_t params[5] = {0x44, 0x01, 9, 1, 40};
                const auto msg = enttec::encode(enttec::kLabelGetParameters, params);
                to_host_.insert(to_host_.end(), msg.begin(), msg.end());
                break;
            }
            case enttec::kLabelGetSerial: {
                std::uint8_t bcd[4];
                std::uint32_t s = serial_;
                for (auto& b : bcd) {
                    b = static_cast<std::uint8_t>(((s / 10) % 10) << 4 | (s % 10));
                    s /= 100;
                }
                const auto msg = enttec::encode(enttec::kLabelGetSerial, bcd);
                to_host_.insert(to_host_.end(), msg.begin(), msg.end());
                break;
            }
            default: break;  // labels 4 and 8 have no reply
        }
    }
}

std::vector<std::uint8_t> SimEnttecWidget::read(int timeout_ms) {
    {
        std::lock_guard lock(mutex_);
        if (!present_) throw_error(ErrorCode::kDisconnected, "DMX widget sim-enttec: disconnected");
        if (!to_host_.empty()) return std::exchange(to_host_, {});
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(std::min(timeout_ms, 2)));
    return {};
}

void SimEnttecWidget::vanish() {
    std::lock_guard lock(mutex_);
    present_ = false;
    to_host_.clear();
}

void SimEnttecWidget::restore() {
    std::lock_guard lock(mutex_);
    present_ = true;
}

bool SimEnttecWidget::present() {
    std::lock_guard lock(mutex_);
    return present_;
}

}  // namespace facestation::drivers
