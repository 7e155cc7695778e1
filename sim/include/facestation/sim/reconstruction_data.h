// Simulated data for the photo-to-3D reconstruction (processing/reconstruction.h): training faces made
// the fast way (a simulated person scanned in a pose and corresponded directly with the pipeline from
// the true landmarks, instead of being enrolled through the station), and frontal photos of held-out
// people with their truth: the exact 2D landmarks, the camera, and the true neutral geometry in
// correspondence. The simulated operator's 2D clicks add Gaussian pixel error. Reads ground truth:
// tests, benchmarks and evaluation only.
#pragma once

#include <cstdint>

#include "facestation/processing/face_model.h"
#include "facestation/processing/reconstruction.h"
#include "facestation/sim/expression_recipes.h"
#include "facestation/sim/scanner.h"

namespace facestation::sim {

// The scanner settings of these data: the station's defaults in FAST mode without drift (a photograph),
// with a colour image of `colour_width` x 3/4 of it (tests use 320 to render four times faster).
ScannerOptions photo_scanner_options(int colour_width = 640);

// The registered colour camera of `options` as a pinhole (scanner frame, pixels).
processing::PinholeCamera colour_camera(const ScannerOptions& options);

// Person `seed` scanned in `pose` (scan `scan_index`) and corresponded with the true landmarks; subject
// "p<seed>". Also returns the corresponded mesh's triangles through `F` when given.
processing::TrainingFace simulated_training_face(const processing::FaceModel& model, std::uint64_t seed, Pose pose, int scan_index,
                                                 Triangles* F = nullptr, const ScannerOptions& scanner = photo_scanner_options());
// The same for several poses of one person (the person is drawn and painted once).
std::vector<processing::TrainingFace> simulated_training_faces(const processing::FaceModel& model, std::uint64_t seed,
                                                               const std::vector<Pose>& poses, Triangles* F = nullptr,
                                                               const ScannerOptions& scanner = photo_scanner_options());
// Neutral and the six expressions (the paper's 7 poses).
const std::vector<Pose>& paper_poses();

struct SimulatedPhoto {
    std::string subject;
    ColourImage photo;
    processing::Landmarks2D exact;     // true projections of the 48 landmarks, all visible
    processing::PinholeCamera camera;
    Positions truth;                   // 9,648 x 3: the true neutral face in correspondence (model frame, mm)
};

// A frontal photo of person `seed` in the neutral pose (head pose of scan `scan_index`).
SimulatedPhoto simulated_photo(const processing::FaceModel& model, std::uint64_t seed, int scan_index = 0,
                               const ScannerOptions& scanner = photo_scanner_options());

// The simulated operator's clicks: `exact` plus N(0, sigma_px^2) per axis, clamped into the image.
processing::Landmarks2D operator_clicks_2d(const processing::Landmarks2D& exact, double sigma_px, std::uint64_t seed);

}  // namespace facestation::sim
