// Automatic quality checks on one capture. Each check gives a value, its limit and,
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
    // Appends the checks of `other` whose names this report does not hold yet.
    void merge(const QualityReport& other);
};

struct QualityOptions {
    double min_distance_mm = 600.0;     // the scanner's working range (the VIVID 910 specification)
    double max_distance_mm = 2500.0;
    int border_margin_px = 2;           // face samples this close to the image edge: face cut off
    double min_coverage = 0.80;         // fraction of corresponded vertices that projected onto the scan
                                        // (a still, well-lit simulated person: 0.88-0.91; lid gaps and
                                        // nostrils never project)
    double hole_radius_mm = 8.0;        // around eye corners, nose and mouth corners
    double max_hole_fraction = 0.60;    // of the vertices within that radius that fell back (still
                                        // simulated people: 0.25-0.44, the eye corners' lid gap)
    double min_expression_change_mm = 1.5;  // mean displacement in the pose's expected regions (a neutral face
                                            // measures ~0.9 of noise; the weakest real one, anger, ~2.3)
    double max_stable_change_mm = 4.5;  // shear: largest difference between the mean displacements of the
                                        // upper, middle and lower thirds of the still skin (simulated people
                                        // holding still: 1.1-3.1 mm; drifting 8 mm/s in the sweep: 7.8)
    double max_eye_opening_mm = 5.0;    // lid gap for "eyes closed" on its own (check_eyes; open: 8-11 mm)
    double max_closed_eye_ratio = 0.6;  // "eyes closed" lid gap over the neutral's (simulated: 0.33-0.42)
    double min_neutral_eye_opening_mm = 7.0;  // lid gap of the narrower eye in the neutral (simulated
                                              // people: 8.3-11.2 mm open, 5.4 mm in a blink)
    double min_eye_opening_ratio = 0.45;      // an expression's lid gap over the neutral's (a smile
                                              // narrows the eyes to ~0.6, a blink to ~0.3)
};

// The checks one scan supports on its own: in view and in range, coverage, holes at the key points.
// `mesh` is the scan's raw face mesh (with its pixels), `corr` its correspondence.
QualityReport check_scan(const RangeImage& range, const ScanMesh& mesh, const CorrespondenceResult& corr,
                         const QualityOptions& options = {});

// Checks against the neutral, with the pose's displacement matrix (9,648 x 3, mm, after alignment):
// stillness (the stable regions must not move: motion in the sweep or a bad alignment shears them),
// and for an expression a real change in the regions it moves and eyes not much narrower than the
// neutral's (a blink), or shut for "eyes_closed". `pose` is one of joy, sadness, fear,
// anger, surprise, disgust, eyes_closed (other names: stillness only).
// The eyes, from the lid landmarks of the corresponded mesh (9,648 x 3): shut for "eyes_closed", open
// in the neutral (a blink spoils it). An expression's eyes are judged against the neutral's in
// check_against_neutral, since a smile narrows them.
QualityReport check_eyes(const std::string& pose, const Positions& corresponded, const QualityOptions& options = {});

// `neutral_normals` (9,648 x 3, unit): with them stillness measures motion along the skin's normal
// only, as sliding along the skin is the correspondence's error, not the person's motion.
QualityReport check_against_neutral(const std::string& pose, const Positions& displacement,
                                    const Positions& corresponded, const QualityOptions& options = {},
                                    const Positions* neutral_normals = nullptr);

}  // namespace facestation::processing
