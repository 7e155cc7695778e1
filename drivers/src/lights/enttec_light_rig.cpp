// Host side of the Enttec DMX USB Pro link: fades interpolated on the host, queries by label 3 / 10,
// lamp health from label 5 (the photometer node's echo on the widget's DMX input).
#include "facestation/drivers/enttec_light_rig.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include "facestation/core/error.h"
#include "facestation/drivers/enttec_protocol.h"

namespace facestation::drivers {

namespace {

using Clock = std::chrono::steady_clock;

class EnttecLightRig final : public LightRig {
public:
    EnttecLightRig(DmxPortOpener open, const EnttecRigOptions& options)
        : open_(std::move(open)), options_(options), levels_(static_cast<std::size_t>(options.channels), 0.0) {
        port();
    }

    LightRigInfo info() override {
        LightRigInfo info;
        const std::uint8_t size[2] = {0, 0};
        write(enttec::encode(enttec::kLabelGetParameters, size));
        const auto params = wait_for(enttec::kLabelGetParameters);
        if (params.data.size() < 5) throw_error(ErrorCode::kProtocol, "DMX widget: short parameters reply");
        info.firmware = params.data[0] | (params.data[1] << 8);
        info.refresh_hz = params.data[4];
        write(enttec::encode(enttec::kLabelGetSerial, {}));
        const auto serial = wait_for(enttec::kLabelGetSerial);
        if (serial.data.size() != 4) throw_error(ErrorCode::kProtocol, "DMX widget: malformed serial reply");
        // Four BCD bytes, least significant first.
        for (int i = 3; i >= 0; --i) {
            const auto b = serial.data[static_cast<std::size_t>(i)];
            info.serial += static_cast<char>('0' + (b >> 4));
            info.serial += static_cast<char>('0' + (b & 0x0F));
        }
        return info;
    }

    int channel_count() const override { return options_.channels; }

    void set_levels(std::span<const double> levels, double fade_s) override {
        if (levels.size() != levels_.size())
            throw_error(ErrorCode::kInvalidArgument, "lights: " + std::to_string(levels.size()) + " levels for " +
                                                         std::to_string(levels_.size()) + " channels");
        for (const double l : levels)
            if (!(l >= 0.0 && l <= 1.0)) throw_error(ErrorCode::kInvalidArgument, "lights: level outside 0..1");
        const std::vector<double> from = levels_;
        const int frames = std::max(1, static_cast<int>(std::ceil(fade_s * options_.frame_rate_hz)));
        const auto period = std::chrono::duration_cast<Clock::duration>(
            std::chrono::duration<double>(options_.time_scale / options_.frame_rate_hz));
        auto next = Clock::now();
        for (int f = 1; f <= frames; ++f) {
            const double t = static_cast<double>(f) / frames;
            std::vector<double> now(levels_.size());
            for (std::size_t i = 0; i < now.size(); ++i) now[i] = from[i] + (levels[i] - from[i]) * t;
            send(now);
            if (f < frames) {
                next += period;
                std::this_thread::sleep_until(next);
            }
        }
    }

    std::vector<double> levels() const override { return levels_; }

    std::vector<LampHealth> lamp_health() override {
        // Refresh the output so the photometer echoes the present light, then read the newest echo.
        send(levels_);
        std::optional<enttec::Message> echo;
        const auto deadline = Clock::now() + std::chrono::milliseconds(options_.query_timeout_ms);
        while (Clock::now() < deadline) {
            drain(10);
            while (auto m = parser_.next())
                if (m->label == enttec::kLabelReceivedDmx) echo = std::move(m);
            if (echo) break;
        }
        std::vector<LampHealth> health(levels_.size(), LampHealth::kUnknown);
        // Label 5: status byte, start code, slots.
        if (!echo || echo->data.size() < 2 + levels_.size() || echo->data[0] != 0) return health;
        for (std::size_t i = 0; i < levels_.size(); ++i) {
            const double measured = echo->data[2 + i] / 255.0;
            health[i] = levels_[i] >= 0.05 && measured < options_.failed_fraction * levels_[i] ? LampHealth::kFailed
                                                                                               : LampHealth::kOk;
        }
        return health;
    }

private:
    void send(const std::vector<double>& levels) {
        std::vector<std::uint8_t> slots(levels.size());
        for (std::size_t i = 0; i < levels.size(); ++i)
            slots[i] = static_cast<std::uint8_t>(std::lround(std::clamp(levels[i], 0.0, 1.0) * 255.0));
        write(enttec::encode_dmx_output(slots));
        levels_ = levels;
    }

    // Runs an I/O call; a vanished widget drops the port so that the next call re-opens it.
    template <typename F>
    auto guarded(F&& io) {
        try {
            return io();
        } catch (const Error& e) {
            if (e.code() == ErrorCode::kDisconnected) port_.reset();
            throw;
        }
    }

    // The open port; after the widget vanished, opens it again and restores its configuration.
    DmxPort& port() {
        if (!port_) {
            port_ = open_();
            parser_ = {};
            // Ask the widget to report every DMX packet it receives (label 5), where the photometer talks.
            const std::uint8_t every_packet = 0;
            guarded([&] { port_->write(enttec::encode(enttec::kLabelReceiveOnChange, std::span(&every_packet, 1))); });
        }
        return *port_;
    }

    void write(const std::vector<std::uint8_t>& bytes) {
        auto& p = port();
        guarded([&] { p.write(bytes); });
    }

    void drain(int timeout_ms) {
        auto& p = port();
        const auto bytes = guarded([&] { return p.read(timeout_ms); });
        parser_.feed(bytes);
    }

    enttec::Message wait_for(std::uint8_t label) {
        const auto deadline = Clock::now() + std::chrono::milliseconds(options_.query_timeout_ms);
        while (Clock::now() < deadline) {
            while (auto m = parser_.next())
                if (m->label == label) return std::move(*m);
            drain(10);
        }
        throw_error(ErrorCode::kTimeout, "DMX widget " + port().name() + ": no reply to label " + std::to_string(label) +
                                             " within " + std::to_string(options_.query_timeout_ms) + " ms");
    }

    DmxPortOpener open_;
    std::unique_ptr<DmxPort> port_;  // null after the widget vanished
    EnttecRigOptions options_;
    std::vector<double> levels_;
    enttec::Parser parser_;
};

}  // namespace

std::unique_ptr<LightRig> make_enttec_light_rig(DmxPortOpener open, const EnttecRigOptions& options) {
    return std::make_unique<EnttecLightRig>(std::move(open), options);
}

}  // namespace facestation::drivers
