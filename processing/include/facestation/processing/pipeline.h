// The method end to end for one subject: each organized range image becomes a
// cleaned raw face mesh (scan_mesh.h), the 48 landmarks refine it to the 9,648-vertex corresponded
// mesh (correspondence.h), each pose is rigidly aligned to the neutral (pose_alignment.h) and
// differenced into its displacement matrix, and the capture checks that need the neutral run on the
// way. The capture workflow runs the first half per capture (to judge it while the person is still
// seated) and the catalogue jobs run the whole. Pure computation: no devices, no SQL.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/core/range_image.h"
#include "facestation/processing/capture_quality.h"
#include "facestation/processing/correspondence.h"
#include "facestation/processing/displacement_fill.h"
#include "facestation/processing/mesh_quality.h"
#include "facestation/processing/nonrigid_refinement.h"
#include "facestation/processing/photometric_refinement.h"
#include "facestation/processing/pose_alignment.h"
#include "facestation/processing/scan_mesh.h"

namespace facestation::processing {

struct PipelineOptions {
    ScanMeshOptions mesh;
    CorrespondenceOptions correspondence;
    PoseAlignmentOptions alignment;
    QualityOptions quality;
    // The refinement of each expression's correspondence against the neutral: kNicp (nonrigid_refinement.h),
    // kFlow (photometric_refinement.h; needs both scans' colour images), kBoth (NICP, then flow from its result).
    // NICP is the default: on 10 held-out simulated people it beat the bare correspondence on mean and
    // p95 in every expression, landmark mode and lens (24 of 24; flow and both did not: README).
    RefineMethod refine = RefineMethod::kNicp;
    NonrigidOptions nonrigid;
    PhotometricOptions photometric;
    // Unreliable vertices' displacements filled from reliable neighbours (displacement_fill.h); the raw
    // matrix is kept beside the filled one (PoseResult). On: against the simulator's truth the filled
    // matrices fold far less and are no worse per region (processing/README.md).
    bool fill = true;
    ReliabilityOptions reliability;
    FillOptions fill_options;
};

// What one capture contributes: its range image (colour optional) and its 48 landmarks (scanner frame).
struct PoseScan {
    std::string pose;
    RangeImage range;
    std::optional<ColourImage> colour;
    Positions landmarks;
};

// Milliseconds spent per stage (summed over the scans of a subject).
struct StageTimes {
    double mesh_ms = 0.0;
    double correspondence_ms = 0.0;
    double alignment_ms = 0.0;
    double displacement_ms = 0.0;
    double refinement_ms = 0.0;
    double total_ms() const { return mesh_ms + correspondence_ms + refinement_ms + alignment_ms + displacement_ms; }
    StageTimes& operator+=(const StageTimes& other);
};

// One capture, meshed and corresponded, with the checks a single scan supports.
struct CorrespondedScan {
    std::string pose;
    ScanMesh raw;
    CorrespondenceResult correspondence;
    QualityReport quality;  // check_scan + check_eyes (an expression adds the neutral checks later)
    StageTimes times;
    // The registered colour image (PoseScan::colour), kept only when options.refine uses colour (kFlow, kBoth).
    std::optional<ColourImage> colour;
    // Set by refine_correspondence: correspondence.mesh.V is then the refined mesh and
    // correspondence.fallback flags the vertices that kept their bare positions (for kBoth: kept by either).
    std::optional<NonrigidResult> refinement;    // kNicp, kBoth
    std::optional<PhotometricResult> photometric;  // kFlow, kBoth
};

// An expression related to the neutral.
struct PoseResult {
    std::string pose;
    PoseAlignment alignment;
    Positions aligned;           // the corresponded mesh in the neutral's frame, 9,648 x 3
    Positions raw_displacement;  // aligned - neutral, 9,648 x 3 (the paper's M_k), kept for evaluation
    // What animation, transfer and export use: raw_displacement with its unreliable vertices filled
    // (options.fill), or raw_displacement itself.
    Positions displacement;
    VertexReliability reliability;  // of raw_displacement's vertices (empty without options.fill)
    int filled = 0;                 // vertices the fill set
    MeshQuality raw_mesh_quality;   // neutral + raw_displacement against the neutral
    MeshQuality mesh_quality;       // neutral + displacement against the neutral
    QualityReport quality;       // check_against_neutral (of the raw matrix: it judges the capture)
    StageTimes times;            // displacement_ms includes the reliability and the fill
};

struct SubjectResult {
    CorrespondedScan neutral;
    std::vector<CorrespondedScan> scans;  // every other pose, in input order
    std::vector<PoseResult> poses;        // same order as scans
    StageTimes times;
};

// Throws Error(kInvalidArgument) for a landmark count other than 48, kCorrupt for a range image with no
// face in it, and what correspond() throws.
CorrespondedScan correspond_scan(const PoseScan& scan, const PipelineOptions& options = {});
// The same on a raw mesh already made from scan.range (the station makes it first, for the landmarks).
CorrespondedScan correspond_scan(const PoseScan& scan, ScanMesh raw, const PipelineOptions& options = {});

// Refines an expression's correspondence against the subject's corresponded neutral with
// options.refine (nothing for kNone or for the neutral itself). Throws what refine_nonrigid and
// refine_photometric throw, and Error(kInvalidArgument) for kFlow or kBoth when either scan has no colour image.
void refine_correspondence(CorrespondedScan& expression, const CorrespondedScan& neutral, const PipelineOptions& options = {});

// Aligns `expression` to `neutral` (both from correspond_scan) and differences them.
PoseResult relate_to_neutral(const CorrespondedScan& expression, const CorrespondedScan& neutral,
                             const PipelineOptions& options = {});

// The whole subject (each expression refined by options.refine before alignment). Exactly one scan must have pose "neutral" (Error(kInvalidArgument) otherwise).
SubjectResult process_subject(const std::vector<PoseScan>& scans, const PipelineOptions& options = {});

}  // namespace facestation::processing
