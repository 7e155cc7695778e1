// Automatic landmarks: the 48 base landmarks placed on a raw scan by a statistical face
// model that the station learns from its own catalogue (the corresponded meshes of the subjects
// enrolled so far, whose first 48 vertices are their landmarks). No outside 3D face model is used at
// run time: the simulator's face model makes the people and must not be what finds their landmarks.
//
// Fitting: an initial pose from the scan itself (face region, nose tip as the point nearest the
// scanner, symmetry plane; dlib's 68 points on the registered colour image lifted to 3D through the
// raw mesh's uv/pixels when a colour image is given), then alternating rigid alignment and
// shape-coefficient fitting to the raw mesh (point-to-plane, robust weights, regularised by the
// model's variance), then a non-rigid deformation of the fitted surface onto the scan (shape beyond the
// model's span), a local refinement of each landmark's patch (curvature) and, for the lip corners, the
// colour image's lip edge (redness) lifted back to the scan. Every landmark gets a
// confidence; a fit below the threshold needs an operator's review.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "facestation/core/range_image.h"  // ColourImage
#include "facestation/core/mesh.h"
#include "facestation/processing/pca.h"
#include "facestation/processing/scan_mesh.h"

namespace facestation::processing {

// One training face: a corresponded mesh (9,648 x 3, mm, its scan's frame) of a subject in a pose.
struct LandmarkTrainingFace {
    std::string subject;  // cross-validation and counting never split a subject
    std::string pose;     // "neutral", "joy", ...
    Positions V;          // 9,648 x 3; rows 0..47 are the landmarks
};

struct LandmarkModelOptions {
    int shape_modes = 0;       // <= 0: as many as the neutral faces support (subjects - 1)
    int expression_modes = 0;  // <= 0: as many as the expression faces support
};

struct LandmarkModel {
    static constexpr int kFormatVersion = 1;
    std::vector<std::string> training_subjects;  // distinct, first-seen order
    int training_faces = 0;
    PcaSpace shape;       // neutral meshes after rigid Procrustes (a fixed vertex subset; the first 48 included)
    PcaSpace expression;  // expression displacements from each subject's neutral (same subset); may have 0 modes
    // The subset: corresponded-mesh vertex ids (the first 636, levels 0-2 of the subdivision: the 48
    // landmarks first, then evenly spread over the face) and the level-2 triangles over them.
    std::vector<int> vertices;
    Triangles triangles;
    Eigen::VectorXd landmark_spread;  // 48: RMS distance (mm) of each training landmark from the mean shape's, after Procrustes
    int subjects() const { return static_cast<int>(training_subjects.size()); }
    // The model surface (subset x 3, model frame) for shape and expression coefficients (either may be
    // shorter than its space's modes, or empty).
    Positions surface(const Eigen::VectorXd& shape_coefficients, const Eigen::VectorXd& expression_coefficients) const;
};

// Throws Error(kInvalidArgument) for fewer than two neutral subjects, inconsistent meshes or more modes
// than the training set supports.
LandmarkModel train_landmark_model(const std::vector<LandmarkTrainingFace>& faces, const LandmarkModelOptions& options = {});

// Binary serialisation (little-endian, versioned). deserialise throws Error(kCorrupt) for a blob that is
// not a landmark model of kFormatVersion.
// How far each of 48 landmarks placed by hand (48 x 3, mm, the scan's frame) lies from where the model
// expects it: the model's mean landmarks aligned to them by a similarity transform (Umeyama), fitted
// again without the landmarks beyond their limit so that one misplaced landmark does not drag the
// others; the limit of landmark i is max(min_limit_mm, spreads x its training spread). Expressions
// move landmarks from the neutral mean, hence a generous floor. For the landmark editor's warning.
struct LandmarkDeviation {
    int landmark = 0;
    double distance_mm = 0, limit_mm = 0;
    bool far() const { return distance_mm > limit_mm; }
};
std::vector<LandmarkDeviation> landmark_deviations(const LandmarkModel& model, const Positions& landmarks, double min_limit_mm = 15.0,
                                                   double spreads = 4.0);

std::string serialise_landmark_model(const LandmarkModel& model);
LandmarkModel deserialise_landmark_model(const std::string& blob);

struct AutoLandmarkOptions {
    int min_training_subjects = 10;   // fewer: Error(kInvalidArgument) "model has N subjects, needs >= 10"
    double review_below = 0.5;        // overall confidence below this: needs_review
    bool use_colour = true;           // dlib on the colour image when one is given
    // Chosen by measurement (README, "Automatic landmarks"):
    int iterations = 15;              // alternating rigid + coefficient steps (0: the initial pose with the mean shape)
    bool fit_coefficients = true;     // false: rigid steps only, the mean shape (a baseline)
    double regularisation = 10.0;     // Tikhonov weight on sum (c_k / sigma_k)^2, in mm^2 of point-to-plane residual
    double max_pair_mm = 12.0;        // closest-point pairs farther apart are ignored (holes, the scan's edge)
    double min_cutoff_mm = 1.5;       // the robust (Tukey) cut-off shrinks to this
    double landmark_2d_sigma_mm = 4.0;  // weight of the dlib points lifted to 3D in the fit (0: off)
    // Non-rigid stage after the model fit: the fitted 636-vertex surface deformed onto the scan beyond
    // the PCA's span (a person's shape the catalogue has not seen), by regularised least squares on
    // robust point-to-plane pairs with a membrane energy on the displacements, its stiffness lowered
    // step by step (in units of one full-weight pair per edge; chosen by measurement). Empty: off.
    std::vector<double> nonrigid_stiffness = {20.0, 5.0, 2.0, 1.0};
    int nonrigid_pairings = 2;          // pairings (and solves) per stiffness step
    double nonrigid_point_weight = 0.1; // weight of the point-to-point part of each pair (keeps it from sliding)
    // Local refinement: the fitted surface patch around each landmark (this radius) translated by robust
    // point-to-plane steps onto the scan, so that its curvature (nose, eye sockets, lips) locks on where
    // the model's shape could not follow the person; the prior keeps flat patches from sliding.
    double refine_radius_mm = 15.0;   // 0: off
    int refine_iterations = 5;
    double refine_prior = 2.0;        // Tikhonov weight on the patch's move, in units of one full-weight pair
    double max_refine_mm = 5.0;
    // Colour features after the refinement: each inner lip corner (the mouth's corner on a closed or
    // open mouth) projected to the colour image through the raw mesh's uv, the lip found in a window
    // around it by its redness (Cr, Otsu-split, a contrast test), the corner taken as the lip region's
    // extreme pixel along the mouth line and lifted back to the raw mesh; a move beyond the limit is cut.
    bool colour_features = true;
    int colour_window_px = 12;          // half-size of the search window (pixels)
    double colour_min_contrast = 6.0;   // Cr levels between lip and skin for the corner to count as found
    double max_colour_move_mm = 5.0;
    double max_head_turn_deg = 20.0;  // a head turned further from the training faces' pose needs review
};

struct AutoLandmarks {
    Positions positions;              // 48 x 3, the raw scan's frame (mm), base_face() order
    std::vector<double> confidence;   // 48, in [0, 1]
    double overall_confidence = 0.0;  // [0, 1]
    bool needs_review = false;
    std::vector<std::string> review_reasons;  // e.g. "head turned 31 deg", "left cheek missing", "fit residual 4.2 mm"
    double residual_mm = 0.0;         // robust RMS point-to-plane residual of the final fit
    double milliseconds = 0.0;
    // Diagnostics of the fit.
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // model frame -> scan frame
    double head_turn_deg = 0.0;       // rotation of `pose` from the training faces' mean pose
    double coverage = 0.0;            // fraction of the model's surface points that found the scan
    bool used_colour = false;         // dlib found the face on the colour image and seeded the pose
    Positions colour_landmarks;       // 48 x 3: dlib's points lifted to the scan (NaN where none), when used
};

// Throws Error(kInvalidArgument) for a model with too few subjects or bad options, Error(kNotFound)
// ("no face in the scan") when the scan holds nothing face-like.
AutoLandmarks place_landmarks_automatically(const LandmarkModel& model, const ScanMesh& raw, const ColourImage* colour,
                                            const AutoLandmarkOptions& options = {});

}  // namespace facestation::processing
