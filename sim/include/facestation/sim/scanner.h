// The simulated VIVID 910-style laser-stripe range scanner (the VIVID 910 specification): a pinhole camera
// and a laser
// origin on a vertical baseline; a horizontal stripe swept top to bottom, each range row sampled at its
// own time (head motion shears the surface); a sample only where both the camera and the laser see the
// surface, not too obliquely, with enough return and no specular saturation, inside the working range;
// depth noise sigma_z(z, f) x material factor / cos(laser incidence). Colour is rendered through the same
// camera (registered) under configurable lamps. Ray casting with Embree 3, multi-threaded by rows.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

#include "facestation/sim/scan.h"
#include "facestation/sim/scan_target.h"
#include "facestation/sim/scan_truth.h"

namespace facestation::sim {

enum class Lens { kTele, kMiddle, kWide };  // f = 25, 14, 8 mm
enum class ScanMode { kFine, kFast };       // 640 x 480 in 2.5 s, 320 x 240 in 0.3 s

std::string_view lens_name(Lens lens);      // "tele", "middle", "wide"
std::string_view mode_name(ScanMode mode);  // "fine", "fast"
std::optional<Lens> parse_lens(std::string_view name);
std::optional<ScanMode> parse_mode(std::string_view name);
double focal_length_mm(Lens lens);

// A studio lamp (scanner frame); level 0..1 (a DMX level / 255), colour linear RGB.
struct Lamp {
    Eigen::Vector3d position;
    double level = 1.0;
    Eigen::Vector3d colour{1.0, 1.0, 1.0};
};

struct ScannerOptions {
    Lens lens = Lens::kMiddle;
    ScanMode mode = ScanMode::kFine;
    double distance_mm = 1200.0;          // focus distance (camera to the subject's nose tip)
    double min_range_mm = 600.0;          // working range: samples outside are dropped
    double max_range_mm = 2500.0;
    double baseline_mm = 200.0;           // laser origin at (0, baseline, 0) (derived from the VIVID 910
                                          // specification: about 0.2 m)
    double sensor_width_mm = 4.8;         // 1/3-inch CCD
    double sensor_height_mm = 3.6;
    // Depth noise sigma = precision x (z / 600 mm)^2 x (25 mm / f) x material factor / cos(laser incidence)
    double precision_mm = 0.008;          // maker's Z sigma, TELE at 0.6 m, matte target
    double max_incidence_deg = 75.0;      // grazing rejection, camera and laser
    double detection_threshold = 0.08;    // reflectance x cos x (distance / range)^2 below this: no peak
    double specular_threshold = 0.35;     // specular x lobe above this saturates the peak
    double fine_sweep_s = 2.5;
    double fast_sweep_s = 0.3;
    double drift_speed_mm_s = 1.5;        // head drift during the sweep (random direction)
    double drift_rotation_deg_s = 0.3;
    // Two lamps beside the scanner, a little in front of it (point sources: hard shadows).
    std::vector<Lamp> lamps{{{-450.0, 250.0, -150.0}, 0.9, {1.0, 0.97, 0.92}},
                            {{450.0, 200.0, -150.0}, 0.7, {1.0, 0.97, 0.92}}};
    double ambient = 0.12;
    bool colour_shadows = true;           // lamps cast shadows (one shadow ray per lamp and pixel)
    double exposure = 1.6;                // colour gain before sRGB encoding
    double colour_noise = 1.0;            // sigma of colour sensor noise, 8-bit levels
    int colour_width = 640;
    int colour_height = 480;
    double max_edge_factor = 5.0;         // raw mesh: no edge longer than factor x pixel footprint
    int min_component_vertices = 30;      // raw mesh: smaller islands are dropped
    int threads = 2;
    std::uint64_t seed = 1;               // noise, dropout, drift
};

// Throws Error(kInvalidArgument) naming the bad parameter (distance outside 600-2500 mm, ...).
void validate_scanner_options(const ScannerOptions& options);

// Range grid size of a mode.
int range_width(ScanMode mode);
int range_height(ScanMode mode);

// Model frame -> scanner frame that puts a face (vertices in model frame, face towards +z) with its
// narrow face area centred on the optical axis and the nose tip (vertex 4857) at `distance_mm`.
Eigen::Isometry3d place_face(const Positions& face_vertices, double distance_mm);

struct SimulatedScan {
    Scan scan;
    ScanTruth truth;
};

// Scans `target`, whose model -> scanner pose at the start of the sweep is `pose0`. Throws
// Error(kInvalidArgument) for bad options or an empty target, Error(kInternal) if Embree fails.
SimulatedScan simulate_scan(const ScanTarget& target, const Eigen::Isometry3d& pose0, const ScannerOptions& options = {});

}  // namespace facestation::sim
