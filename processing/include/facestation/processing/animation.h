// Animation from displacement matrices (the paper): a pose at any amount from 0 to 100 % (linear, as
// in the paper, or eased), weighted blends of several poses, V = N + sum_k w_k M_k, and timelines of
// keyframed weights read from JSON and sampled at any frame rate. Value types only; the catalogue and
// the CLI fill a PoseBasis from stored matrices and call these functions.
#pragma once

#include <Eigen/Core>
#include <string>
#include <string_view>
#include <vector>

#include "facestation/core/mesh.h"

namespace facestation::processing {

// A face and what it can do: its neutral and one displacement matrix per named pose.
struct PoseBasis {
    Positions neutral;                     // #V x 3, mm, the face's own frame
    std::vector<std::string> names;        // pose names ("joy", ...), unique, one per displacement matrix
    std::vector<Positions> displacements;  // per name, #V x 3: rows vertices, columns dx, dy, dz (mm, neutral's frame)
};

// Throws Error(kInvalidArgument) for an empty neutral, a names/matrices count mismatch, an empty or
// duplicate name, or a matrix whose shape is not the neutral's.
void validate_pose_basis(const PoseBasis& basis);

// Index of `pose` in basis.names. Throws Error(kInvalidArgument) "unknown pose 'x' (known: joy, ...)".
int pose_index(const PoseBasis& basis, std::string_view pose);

// How an amount 0..1 of a pose maps to the weight on its displacements.
enum class Curve {
    kLinear,     // weight = amount (the paper)
    kEaseInOut,  // smoothstep 3a^2 - 2a^3: starts and ends at rest, same end points as linear
};

// "linear" or "ease". Throws Error(kInvalidArgument) for anything else.
Curve parse_curve(std::string_view name);
std::string_view curve_name(Curve curve);

// The curve applied to `amount`. Throws Error(kInvalidArgument) unless 0 <= amount <= 1.
double apply_curve(double amount, Curve curve);

// The face at `amount` of `pose`: neutral + curve(amount) * M. 0 gives the neutral exactly, 1 the
// pose exactly (neutral + M). Throws Error(kInvalidArgument) for an unknown pose or amount outside 0..1.
Positions interpolate(const PoseBasis& basis, std::string_view pose, double amount, Curve curve = Curve::kLinear);

struct PoseWeight {
    std::string pose;
    double weight = 0.0;  // 0..1
};
using PoseWeights = std::vector<PoseWeight>;

// Parses "joy=0.6,surprise=0.3" (spaces around names and numbers allowed). Throws
// Error(kInvalidArgument) naming the offending item for a missing '=', an empty name, a value that is
// not a finite number, a weight outside 0..1, or a pose given twice. An empty string gives no weights.
PoseWeights parse_pose_weights(std::string_view text);

// One weight per basis pose (index as in basis.names; poses not mentioned are 0). Throws
// Error(kInvalidArgument) for unknown or repeated poses and weights outside 0..1.
Eigen::VectorXd weight_vector(const PoseBasis& basis, const PoseWeights& weights);

// V = N + sum_k w_k M_k for the named weights. Throws as weight_vector().
Positions blend(const PoseBasis& basis, const PoseWeights& weights);

// out = N + sum_k weights(k) M_k with weights indexed like basis.names, in double (no name lookup, no
// checks beyond asserts; reusing `out` avoids allocation). For many frames, PackedPoses is faster.
void blend_into(const PoseBasis& basis, const Eigen::VectorXd& weights, Positions& out);

// The playback form of a basis, for rendering or exporting many frames: the displacements as one
// float matrix (column k is pose k's matrix flattened, row 3i+c vertex i's axis c), so a frame is a
// blocked matrix-vector product streaming half the bytes of the double matrices (bench: about twice as
// fast). Float keeps 24 bits: ~1e-6 mm on a 10 mm displacement.
struct PackedPoses {
    Positions neutral;                                                             // #V x 3, mm
    std::vector<std::string> names;                                                // as the basis
    Eigen::MatrixXf displacements;  // 3#V x #poses, column-major: one column per pose
};

// Throws as validate_pose_basis().
PackedPoses pack_poses(const PoseBasis& basis);

// out = N + sum_k weights(k) M_k from the packed form (weights indexed like names; asserts only).
void blend_into(const PackedPoses& poses, const Eigen::VectorXd& weights, Positions& out);

// A timeline of keyframed pose weights. JSON form (every member but "keys" optional):
//   {"fps": 30, "curve": "linear",
//    "keys": [{"t": 0.0, "weights": {"joy": 0.0}},
//             {"t": 1.0, "weights": {"joy": 1.0, "surprise": 0.3}}]}
// fps: default sampling rate (> 0, default 30). curve: "linear" or "ease", how weights move between two
// keys. t: seconds, >= 0, strictly increasing. A pose missing from a key has weight 0 at that key.
// Before the first key the first key's weights hold; after the last, the last key's.
struct Keyframe {
    double t_s = 0.0;
    PoseWeights weights;
};
struct Timeline {
    double fps = 30.0;
    Curve curve = Curve::kLinear;
    std::vector<Keyframe> keys;
};

// Limits on a timeline, so that a short file cannot ask for billions of frames: at most 10 minutes, at
// most 240 frames a second (the `animate --fps` bound), at most 100,000 keys and 4 MiB of JSON.
inline constexpr double kMaxTimelineSeconds = 600.0;
inline constexpr double kMaxTimelineFps = 240.0;
inline constexpr std::size_t kMaxTimelineKeys = 100'000;
inline constexpr std::size_t kMaxTimelineJsonBytes = std::size_t{4} << 20;

// Throws Error(kInvalidArgument) "timeline: ..." for JSON that does not parse, unknown or mistyped
// members, no keys, keys out of order, negative or non-finite times, fps <= 0, weights outside 0..1,
// and anything beyond the limits above.
Timeline parse_timeline(std::string_view json);
std::string timeline_to_json(const Timeline& timeline);

// Same checks as parse_timeline() for a timeline built in code.
void validate_timeline(const Timeline& timeline);

// Poses named anywhere in the timeline, in order of first appearance.
std::vector<std::string> timeline_poses(const Timeline& timeline);

// Time of the last key (s).
double timeline_duration(const Timeline& timeline);

// The weights at time t_s: one entry per timeline_poses(), in that order.
PoseWeights sample_timeline(const Timeline& timeline, double t_s);

// Frames at t = i / fps for i = 0 .. floor(duration * fps): the sampling an exporter or renderer uses.
struct TimelineSamples {
    std::vector<std::string> poses;  // columns of weights (timeline_poses())
    std::vector<double> times_s;     // per frame
    Eigen::MatrixXd weights;         // #frames x #poses
};
// fps <= 0 uses timeline.fps. Throws Error(kInvalidArgument) for a non-finite fps or one above kMaxTimelineFps.
TimelineSamples sample_frames(const Timeline& timeline, double fps = 0.0);

// Basis index of every pose in `poses` (for blend_into). Throws Error(kInvalidArgument) for an unknown pose.
std::vector<int> pose_indices(const PoseBasis& basis, const std::vector<std::string>& poses);

}  // namespace facestation::processing
