// Simulated data for the automatic landmarks (processing/auto_landmarks.h): training sets made the
// fast way (simulated_training_faces: people scanned and corresponded from their true landmarks, as
// enrolment would), and held-out scans with their truth, of people drawn with shape variation beyond
// the training people's (a larger identity spread and deformation field). Reads ground truth: tests,
// benchmarks and evaluation only.
#pragma once

#include <cstdint>
#include <vector>

#include "facestation/processing/auto_landmarks.h"
#include "facestation/processing/face_model.h"
#include "facestation/sim/person.h"
#include "facestation/sim/person_scan.h"
#include "facestation/sim/reconstruction_data.h"

namespace facestation::sim {

// People `first_seed` .. first_seed + count - 1, each in `poses` (neutral first is customary).
std::vector<processing::LandmarkTrainingFace> simulated_landmark_training_set(const processing::FaceModel& model, std::uint64_t first_seed,
                                                                              int count, const std::vector<Pose>& poses,
                                                                              const ScannerOptions& scanner = photo_scanner_options(320));

// The people of held-out evaluation: 1.5 x the identity spread and 2 x the deformation field of the
// default PersonOptions (shape the station's models have not seen).
PersonOptions held_out_people();

struct LandmarkTestScan {
    Person person;
    PersonScan scan;            // what the scanner gave and its truth (truth.landmarks: scanner frame)
    processing::ScanMesh raw;   // the station's raw mesh of it (mesh_from_range_image with the colour image)
};

// Person `seed` (drawn with `people`) scanned in `pose`; `head_turn_deg` turns the head about the neck's
// vertical axis on top of the scan's own variation (positive: towards the subject's left).
LandmarkTestScan simulated_landmark_scan(const processing::FaceModel& model, std::uint64_t seed, Pose pose, int scan_index = 0,
                                         const ScannerOptions& scanner = photo_scanner_options(320),
                                         const PersonOptions& people = held_out_people(), double head_turn_deg = 0.0);

// The same person in another pose, reusing its drawing and albedo (for neutral + expression pairs).
LandmarkTestScan simulated_landmark_scan(const processing::FaceModel& model, const Person& person, const AlbedoTexture& albedo,
                                         Pose pose, int scan_index, const ScannerOptions& scanner, const PersonOptions& people,
                                         double head_turn_deg = 0.0);

}  // namespace facestation::sim
