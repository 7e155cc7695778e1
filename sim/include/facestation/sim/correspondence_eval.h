// sim/eval: how well a correspondence method tracks material points between two scans of one person.
// For vertex i of the corresponded neutral scan, the material point it marks is found on the true
// neutral surface; its true position in the expression is evaluated on the model; the error is the
// distance from where vertex i landed in the corresponded expression scan to that position, both in the
// model frame (the true head pose of each scan, row by row, removed). Reported per face region.
// Reads ground truth: evaluation code only.
#pragma once

#include <string>
#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/core/stats.h"
#include "facestation/processing/face_model.h"
#include "facestation/sim/scan_truth.h"

namespace facestation::sim {

// What evaluation needs of one scan's truth.
struct EvalTruth {
    const ScanTruth* scan = nullptr;          // motion and camera of the scan
    const Positions* face_vertices = nullptr; // the person in that scan's expression, model frame (kSceneVertices x 3)
};

// Region names, in report order.
const std::vector<std::string>& face_regions();  // forehead, brows, eyes, nose, cheeks, mouth, jaw

struct CorrespondenceEvaluation {
    std::vector<double> error_mm;   // per corresponded vertex
    std::vector<int> region;        // per vertex: index into face_regions()
    std::vector<DistanceStats> per_region;  // face_regions() order
    DistanceStats overall;
};

// `neutral_V` and `expression_V` are the corresponded meshes' vertices (same count and order), in
// their own scans' frames. Throws Error(kInvalidArgument) if the counts differ or truth is missing.
CorrespondenceEvaluation evaluate_correspondence(const processing::FaceModel& model, const EvalTruth& neutral,
                                                 const EvalTruth& expression, const Positions& neutral_V,
                                                 const Positions& expression_V);

// The naive baseline: each corresponded neutral vertex, moved into the expression scan's frame with the
// true poses, is matched to the nearest point of the raw expression scan.
CorrespondenceEvaluation evaluate_nearest_point_baseline(const processing::FaceModel& model, const EvalTruth& neutral,
                                                         const EvalTruth& expression, const Positions& neutral_V,
                                                         const Mesh& expression_scan);

}  // namespace facestation::sim
