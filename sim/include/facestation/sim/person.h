// A simulated person: identity (ICT identity weights), appearance parameters for the albedo painter
// (albedo.h), and a personal expression style, so that two people's smiles differ and a transferred
// smile is not trivially the target's own ("a trap for evaluation"). Everything is drawn
// from one seed and recorded (ground_truth_io.h writes it).
//
// A person's face in a pose, model frame (mm, +y up, +z out of the face, +x the subject's left):
//   V = neutral + Id w_id + S * (I + A(x_v)) * sum_j e_j (expression_j - neutral)
// with S = diag(axis_scale) the person's face size over the model mean's per axis, A a smooth random
// 3x3 field over the model's rest positions, and e the person's own weights for the pose's recipe
// (per-pose intensity, per-term jitter, left/right balance, one extra shape) plus per-scan micro-variation.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/processing/face_model.h"
#include "facestation/sim/expression_recipes.h"

namespace facestation::sim {

// Vertices the scanner sees: face, head and neck, mouth and eye sockets, gums, teeth, eyeballs. The
// render-only shells (lacrimal fluid, eye blend and occlusion, eyelashes) start at 24591.
inline constexpr processing::IndexRange kSceneVertices{0, 24591};

struct PersonOptions {
    double identity_sigma = 0.8;        // w_id ~ N(0, sigma^2) (0.5-1 keeps faces plausible)
    double intensity_sigma = 0.15;      // per-pose intensity factor ~ N(1, sigma), clamped to [0.6, 1.4]
    double term_jitter_sigma = 0.15;    // per-term factor ~ N(1, sigma)
    double balance_sigma = 0.12;        // left/right balance a: L x (1 + a), R x (1 - a)
    double extra_shape_max = 0.15;      // one extra shape per pose, weight U(0, max)
    double field_amplitude = 0.2;       // of the smooth deformation field A (relative, per mode)
    double field_wavelength_mm = 90.0;  // of A's modes
    int field_modes = 4;
    double micro_sigma = 0.03;          // per-scan micro-variation of a few shapes (|N(0, sigma)|)
    double scan_intensity_sigma = 0.05; // per-scan intensity factor of the pose's recipe
    double max_head_rotation_deg = 5.0;     // between scans, about the neck pivot
    double max_head_translation_mm = 10.0;  // between scans
};

// One mode of the smooth deformation field: A(x) += M cos(2 pi wave . x / wavelength + phase).
struct FieldMode {
    Eigen::Vector3d wave;  // unit direction
    double phase = 0.0;
    Eigen::Matrix3d M;
};

struct ExpressionStyle {
    Eigen::Vector3d axis_scale{1, 1, 1};  // person's narrow-face bounding box / the model mean's, per axis
    double balance_bias = 0.0;            // person-level left/right bias (added to each pose's balance)
    std::array<Eigen::VectorXd, kAllPoses.size()> pose_weights;  // 53 ICT weights per pose (index: seed_index(pose))
    std::array<double, kAllPoses.size()> pose_balance{};         // balance used per pose
    std::vector<FieldMode> field;
    double field_wavelength_mm = 90.0;
};

// Appearance for the albedo painter; colours are linear RGB in [0, 1]; `*_laser` are reflectances at
// the laser's 690 nm (what decides dropout), separate because skin is much brighter in the red.
struct Appearance {
    Eigen::Vector3d skin{0.7, 0.5, 0.4};
    double skin_laser = 0.5;
    Eigen::Vector3d hair{0.02, 0.015, 0.01};
    double hair_laser = 0.04;
    Eigen::Vector3d iris{0.06, 0.03, 0.015};
    double iris_laser = 0.06;
    double lip_strength = 0.6;        // 0 = lips like skin, 1 = strongly red
    double brow_thickness_mm = 5.5;
    double brow_density = 0.9;        // 0..1
    double hairline_mm = 15.0;        // above the forehead_centre landmark
    int moles = 4;
    std::uint64_t texture_seed = 0;
};

struct Person {
    std::string id;                       // "p<seed>"
    std::uint64_t seed = 0;
    Eigen::VectorXd identity_weights;     // 100
    Appearance appearance;
    ExpressionStyle style;
};

// Draws a person from `seed`. Throws Error(kInvalidArgument) for negative sigmas or field_modes < 0.
Person make_person(const processing::FaceModel& model, std::uint64_t seed, const PersonOptions& options = {});

// What varies from one scan of a person to the next.
struct ScanVariation {
    Pose pose = Pose::kNeutral;
    Eigen::VectorXd expression_weights;   // 53, the person's pose weights x intensity + micro-variation
    Eigen::Isometry3d head_offset = Eigen::Isometry3d::Identity();  // model frame -> moved model frame
};

// The variation of scan `scan_index` of `person` in `pose` (seeded by person seed, pose and index).
ScanVariation scan_variation(const processing::FaceModel& model, const Person& person, Pose pose, int scan_index,
                             const PersonOptions& options = {});

// The person's vertices kSceneVertices for the given expression weights, style applied: #24591 x 3, mm,
// model frame (no head offset).
Positions person_vertices(const processing::FaceModel& model, const Person& person,
                          const Eigen::VectorXd& expression_weights);

// The neck pivot (model frame, mm) head rotations turn about.
Eigen::Vector3d head_pivot(const processing::FaceModel& model);

}  // namespace facestation::sim
