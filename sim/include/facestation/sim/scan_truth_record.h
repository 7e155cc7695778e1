// The compact ground truth of one simulated capture, kept beside a simulated enrolment (the demo's
// truth/ folder) so that `facestation eval` can score the station's results afterwards: who was scanned
// with which expression weights, how the head moved during the sweep, the scanner camera, and the true
// landmarks. The face itself is regenerated from the person's seed (the simulator is deterministic), so
// a record is a few kilobytes instead of the megabytes of a per-pixel truth. Evaluation code only.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "facestation/processing/face_model.h"
#include "facestation/sim/person_scan.h"
#include "facestation/sim/scan_truth.h"

namespace facestation::sim {

struct ScanTruthRecord {
    std::uint64_t person_seed = 0;
    std::string pose;
    int attempt = 1;
    std::string behaviour;              // simulated_subject.h behaviour_name()
    Eigen::VectorXd expression_weights; // 53
    ScanTruth camera;                   // motion, row timing and camera; the per-pixel arrays are empty
    Positions landmarks;                // 48 x 3, scanner frame, at their sweep times
};

ScanTruthRecord make_truth_record(const PersonScan& scan, std::uint64_t person_seed, int attempt, const std::string& behaviour);

nlohmann::json to_json(const ScanTruthRecord& record);
// Throws Error(kCorrupt) naming what is missing or malformed.
ScanTruthRecord truth_record_from_json(const nlohmann::json& json);

// Atomic write; throws Error(kIo). read: Error(kNotFound) or Error(kCorrupt), naming the path.
void write_truth_record(const std::filesystem::path& path, const ScanTruthRecord& record);
ScanTruthRecord read_truth_record(const std::filesystem::path& path);

// The person's face in the record's expression, model frame (kSceneVertices x 3), as the scan saw it.
Positions record_face_vertices(const processing::FaceModel& model, const ScanTruthRecord& record);

}  // namespace facestation::sim
