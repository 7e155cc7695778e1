// One scan of a simulated person, end to end: the scan variation (expression weights, head pose), the
// target, placement in front of the scanner and the simulated scan, with the truth that goes with it
// (true landmarks in the scanner frame, the weights, the posed model-frame face).
#pragma once

#include "facestation/processing/face_model.h"
#include "facestation/sim/albedo.h"
#include "facestation/sim/person.h"
#include "facestation/sim/scanner.h"

namespace facestation::sim {

struct PersonScanTruth {
    ScanVariation variation;      // pose, weights, head offset (model frame)
    Positions face_vertices;      // the person in this expression, kSceneVertices x 3, model frame (mm), no head pose
    Positions landmarks;          // 48 x 3: true landmark positions in the scanner frame (at their sweep time)
    Positions model_landmarks;    // 48 x 3: the same in the model frame
};

struct PersonScan {
    SimulatedScan scan;           // scan.scan: what the device gives; scan.truth: per-vertex truth and motion
    PersonScanTruth truth;
};

// Scans `person` in `pose` (scan `scan_index` of that pose; a different index gives a different head
// pose and micro-variation). The scanner's noise seed is derived from options.seed, the person, the
// pose and the index. Throws what simulate_scan() throws.
PersonScan scan_person(const processing::FaceModel& model, const Person& person, const AlbedoTexture& albedo, Pose pose,
                       int scan_index, const ScannerOptions& scanner = {}, const PersonOptions& people = {},
                       const FaceMaterialOptions& materials = {});

// The same with the variation given (a simulated subject who blinks or under-acts changes it); the
// scanner's noise seed is derived from options.seed, the person, variation.pose and scan_index.
PersonScan scan_person(const processing::FaceModel& model, const Person& person, const AlbedoTexture& albedo,
                       const ScanVariation& variation, int scan_index, const ScannerOptions& scanner = {},
                       const FaceMaterialOptions& materials = {});

}  // namespace facestation::sim
