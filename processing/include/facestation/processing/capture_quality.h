// Automatic quality checks on one capture (issue 6, item 2). Each check gives a value, its limit and,
// when it fails, a reason a person can act on ("move closer", "hold still", "open your mouth more").
// Geometry only: the workflow in capture/ decides what a failure means (retake, operator override).
#pragma once

#include <string>
#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/core/range_image.h"
#include "facestation/processing/correspondence.h"
#include "facestation/processing/scan_mesh.h"

namespace facestation::processing {

struct QualityCheck {
    std::string name;    // stable key: "in_view", "coverage", "holes", "expression_change", "stillness", "eyes_closed"
    bool passed = true;
    double value = 0.0;
    double limit = 0.0;
    std::string reason;  // empty when passed
};

struct QualityReport {
    std::vector<QualityCheck> checks;
    bool passed() const;
    // The reasons of the failed checks, "; "-joined ("" when all passed).
    std::string reasons() const;
};

struct QualityOptions {
    double min_distance_mm = 600.0;     // the scanner's working range (FACTS.md 3.2)
    double max_distance_mm = 2500.0;
    int border_margin_px = 2;           // face samples this close to the image edge: face cut off
    double min_coverage = 0.90;         // fraction of corresponded vertices that projected onto the scan
    double hole_radius_mm = 8.0;        // around eye corners, nose and mouth corners
    double max_hole_fraction = 0.40;    // of the vertices within that radius that fell back
    double min_expression_change_mm = 1.0;  // mean displacement in the pose's expected regions
    double max_stable_change_mm = 1.5;  // RMS displacement of the stable regions after alignment (a still
                                        // person measures about 0.9: natural drift plus correspondence sliding)
    double max_eye_opening_mm = 5.0;    // lid gap for "eyes closed" (open: about 8 mm; closed: under 4)
};

// The checks one scan supports on its own: in view and in range, coverage, holes at the key points.
// `mesh` is the scan's raw face mesh (with its pixels), `corr` its correspondence.
QualityReport check_scan(const RangeImage& range, const ScanMesh& mesh, const CorrespondenceResult& corr,
                         const QualityOptions& options = {});

// Checks against the neutral, with the pose's displacement matrix (9,648 x 3, mm, after alignment):
// stillness (the stable regions must not move: motion in the sweep or a bad alignment shears them),
// and for an expression a real change in the regions it moves. `pose` is one of joy, sadness, fear,
// anger, surprise, disgust, eyes_closed (other names: stillness only).
QualityReport check_against_neutral(const std::string& pose, const Positions& displacement,
                                    const Positions& corresponded, const QualityOptions& options = {});

}  // namespace facestation::processing
