// Shared set-up of the drivers suite: a simulated station at 1/100 of real time and host timeouts
// scaled to match, so the whole suite runs in seconds while every timeout and retry path still runs.
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "facestation/core/error.h"
#include "facestation/drivers/device_factory.h"

namespace facestation::drivers::test {

inline constexpr double kTimeScale = 0.01;

// The device gives a scan up after 30 device seconds without a packet (the firmware's 5 s would be
// 50 ms here, shorter than the host's scaled-up patience below; the keep-alive test sets it back).
inline std::shared_ptr<SimStation> fast_station(FrameSource source = {}, double keepalive_timeout_s = 30.0) {
    SimStationOptions options;
    options.time_scale = kTimeScale;
    options.scanner.keepalive_timeout_s = keepalive_timeout_s;
    options.source = std::move(source);
    return make_sim_station(options);
}

inline DeviceOptions sim_options(std::shared_ptr<SimStation> station) {
    DeviceOptions options;
    options.backend = Backend::kSim;
    options.station = std::move(station);
    options.scanner.transfer_timeout_ms = 40;  // 4 device seconds: generous for a loaded CPU
    options.scanner.retries = 3;
    options.scanner.poll_interval_ms = 3;
    options.scanner.sweep_timeout_s = 5.0;
    options.scanner.keepalive_probe_s = 0.02;
    options.lights.query_timeout_ms = 200;
    return options;
}

// Runs `body` and returns the facestation::Error it throws; fails the test if it throws nothing.
template <typename F>
Error expect_error(F&& body) {
    try {
        body();
    } catch (const Error& e) {
        return e;
    }
    ADD_FAILURE() << "expected a facestation::Error";
    return Error(ErrorCode::kInternal, "no error thrown");
}

inline std::string describe(const Error& e) { return std::string(error_code_name(e.code())) + ": " + e.what(); }

}  // namespace facestation::drivers::test
