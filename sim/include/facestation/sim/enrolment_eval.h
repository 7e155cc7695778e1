// sim/eval: the station's results for simulated enrolments scored against the simulator's truth
// correspondence error per pose and face region, alignment error (degrees, and mm
// at the nose tip) with the stable-region mask and with whole-face ICP, displacement-matrix error
// (RMS mm against the true displacement of each vertex's material point) beside the naive matrix
// (no alignment), and the landmark clicking error. The inputs are plain values: the caller (the
// `eval` and `demo` commands) reads them from the catalogue and the truth records.
#pragma once

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/core/stats.h"
#include "facestation/processing/face_model.h"
#include "facestation/processing/mesh_quality.h"
#include "facestation/sim/correspondence_eval.h"
#include "facestation/sim/scan_truth_record.h"

namespace facestation::sim {

struct PoseEvalInput {
    std::string pose;
    ScanTruthRecord truth;
    Positions corresponded;                 // 9,648 x 3, the expression scan's own frame
    Positions displacement;                 // the stored matrix, neutral frame
    Eigen::Isometry3d alignment = Eigen::Isometry3d::Identity();             // stored (stable mask)
    Eigen::Isometry3d whole_face_alignment = Eigen::Isometry3d::Identity();  // the comparison
    Positions landmarks;                    // 48 x 3 as clicked
};

struct SubjectEvalInput {
    std::string subject;
    ScanTruthRecord neutral_truth;
    Positions neutral_corresponded;
    Positions neutral_landmarks;
    std::vector<PoseEvalInput> poses;
};

struct PoseFigures {
    std::string subject, pose;
    DistanceStats correspondence;
    std::vector<DistanceStats> correspondence_per_region;  // correspondence_eval.h face_regions() order
    double rotation_deg = 0.0, translation_mm = 0.0;                        // stable mask
    double whole_face_rotation_deg = 0.0, whole_face_translation_mm = 0.0;  // whole-face ICP
    double matrix_rms_mm = 0.0, naive_matrix_rms_mm = 0.0;
    // The raw matrix (the corresponded expression moved by the stored alignment, minus the neutral),
    // beside the stored one, which the station fills where the raw one is unreliable.
    double raw_matrix_rms_mm = 0.0;
    // Per region (processing's face regions, FaceRegion order): |stored - true| and |raw - true| per vertex.
    std::vector<DistanceStats> matrix_per_region, raw_matrix_per_region;
    // Folded and collapsed triangles of neutral + matrix against the neutral (mesh_quality.h): the stored
    // matrix, the raw one, and the truth's own (neutral + true displacement: the floor).
    processing::MeshQuality quality, raw_quality, truth_quality;
};

struct EnrolmentEvaluation {
    std::vector<PoseFigures> poses;
    std::vector<double> correspondence_errors_mm;  // every vertex of every pose
    std::vector<int> correspondence_regions;
    std::vector<double> landmark_errors_mm;        // every landmark of every scan
    int subjects = 0;

    // Keys: correspondence_mm, alignment {rotation_deg, translation_mm, whole_face}, matrix_rms_mm
    // {naive, raw}, matrix_error_mm {per_region: {stored, raw}}, mesh_quality {folded, raw_folded,
    // truth_folded, collapsed, raw_collapsed, worst_over_truth, per_pose, per_region}, landmark_mm; each
    // figure {mean, p95}; plus per-pose and per-region breakdowns.
    nlohmann::json to_json() const;
};

// How far a stored alignment (expression scan frame -> neutral scan frame) is from the true rigid motion
// between the two scans at mid-sweep: the angle of the residual rotation and the residual's move of
// `tip` (a point of the neutral, mm; evaluations use the nose tip).
struct AlignmentError {
    double rotation_deg = 0.0, translation_mm = 0.0;
};
AlignmentError alignment_error(const ScanTruthRecord& neutral, const ScanTruthRecord& expression, const Eigen::Isometry3d& alignment,
                               const Eigen::Vector3d& tip);

// Throws Error(kInvalidArgument) for inconsistent sizes.
EnrolmentEvaluation evaluate_enrolment(const processing::FaceModel& model, const std::vector<SubjectEvalInput>& subjects);

// Both evaluations of every expression of one subject, finding each neutral vertex's material point
// once: the correspondence error (as evaluate_correspondence) and the true displacements.
struct PoseTruthInput {
    const ScanTruthRecord* truth = nullptr;
    const Positions* face = nullptr;          // the person in that expression (record_face_vertices)
    const Positions* corresponded = nullptr;  // the expression's corresponded mesh, its scan's frame
};
struct SubjectPoseTruth {
    CorrespondenceEvaluation correspondence;
    Positions true_displacement;
};
std::vector<SubjectPoseTruth> evaluate_subject_poses(const processing::FaceModel& model, const ScanTruthRecord& neutral,
                                                     const Positions& neutral_face, const Positions& neutral_V,
                                                     const std::vector<PoseTruthInput>& poses);

// The true displacement of each corresponded neutral vertex's material point into the expression,
// in the neutral scan's frame at mid-sweep (#V x 3, mm).
Positions true_displacements(const processing::FaceModel& model, const ScanTruthRecord& neutral, const Positions& neutral_face,
                             const Positions& expression_face, const Positions& neutral_V);

}  // namespace facestation::sim
