// The simulated camera: renders the simulated person live (the colour image of the frame source,
// lit by the simulated lamps), encodes each frame as the wire format would carry it (YUYV 4:2:2 or
// MJPEG) and converts it back with the same code as the V4L2 backend, at the device's frame rate
// (scaled). A fault stops frame delivery, as a camera with a loose cable does.
#pragma once

#include <atomic>
#include <functional>
#include <memory>

#include "facestation/drivers/camera.h"
#include "facestation/drivers/frame_source.h"

namespace facestation::drivers {

struct SimCameraOptions {
    double frame_rate_hz = 30.0;
    double time_scale = 1.0;
    FrameSource source;                                 // empty: make_synthetic_head_source()
    std::function<std::vector<double>()> lamp_levels;   // empty: full light
};

// Shared between the camera and a test: stop() / resume() frame delivery.
struct SimCameraFaults {
    std::atomic<bool> stalled{false};
};

std::unique_ptr<Camera> make_sim_camera(const SimCameraOptions& options = {},
                                        std::shared_ptr<SimCameraFaults> faults = nullptr);

}  // namespace facestation::drivers
