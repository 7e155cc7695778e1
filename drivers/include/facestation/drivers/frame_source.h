// Where the simulated scanner's (and camera's) pictures come from: a pluggable function from the
// current configuration and lamp levels to a range image + colour image. The device state machine
// (sim_scanner_device.h) knows nothing about faces; the default source renders an analytic head so
// that tests need no face model, make_resampled_face_source() renders a face of the ICT model
// (sim/resampled_face.h), and make_sim_scanner_source() runs the full scanner physics of sim/scanner.h
// on a simulated person.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "facestation/drivers/scan_images.h"

namespace facestation::sim {
class SimulatedSubject;
}

namespace facestation::drivers {

struct FrameRequest {
    ScannerConfig config;
    std::vector<double> lamp_levels;  // light output of each lamp, 0..1 (a dead lamp gives 0)
    std::uint32_t scan_id = 0;        // a different id may give different noise
};

// Returns range_width(mode) x range_height(mode) range and a 640 x 480 colour image. May throw
// facestation::Error (the device reports a device fault).
using FrameSource = std::function<ScanImages(const FrameRequest&)>;

// An ellipsoidal head with a nose, seen from `distance` (config.focus_distance_mm), through a pinhole
// with the config's lens; colour lit by the lamps (each lamp lights its side of the face).
FrameSource make_synthetic_head_source();

// A face of the ICT model (sim::make_resampled_face with `seed`) projected into the grid by the
// pinhole model derived from the VIVID 910 specification (z-buffered vertex splats). Loads the face model
// on first use.
FrameSource make_resampled_face_source(std::uint64_t seed = 1);

// The full simulated scanner (sim::scan_person, Embree ray casting) on person `seed`, neutral pose;
// lamp levels feed sim::ScannerOptions::lamps, so a dead lamp darkens its side of the colour image.
FrameSource make_sim_scanner_source(std::uint64_t seed = 1);

// The full simulated scanner on a simulated subject at the station (sim/simulated_subject.h): the
// person is scanned in whatever pose the prompts asked for, behaving as their script says.
FrameSource make_sim_subject_source(std::shared_ptr<sim::SimulatedSubject> subject);
// The 2D camera's view of the same subject (SimStationOptions::camera_source): a photograph, which
// the subject's scan history does not count.
FrameSource make_sim_subject_camera_source(std::shared_ptr<sim::SimulatedSubject> subject);

}  // namespace facestation::drivers
