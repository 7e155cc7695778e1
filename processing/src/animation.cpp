// Interpolation, blending and timelines (see animation.h). nlohmann_json reads and writes the timeline
// format and stays in this file.
#include "facestation/processing/animation.h"

#include <algorithm>
#include <cassert>
#include <cctype>
#include <charconv>
#include <cmath>
#include <nlohmann/json.hpp>
#include <unordered_set>

#include "facestation/core/error.h"

namespace facestation::processing {

namespace {

[[noreturn]] void invalid(const std::string& message) { throw_error(ErrorCode::kInvalidArgument, message); }

std::string_view trim(std::string_view s) {
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
    return s;
}

std::string fmt(double v) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
}

void check_weight(const std::string& where, const std::string& pose, double w) {
    if (!std::isfinite(w) || w < 0.0 || w > 1.0)
        invalid(where + "weight of '" + pose + "' must be between 0 and 1, got " + fmt(w));
}

std::string known_list(const PoseBasis& basis) {
    std::string s;
    for (const auto& n : basis.names) s += (s.empty() ? "" : ", ") + n;
    return s.empty() ? "none" : s;
}

}  // namespace

void validate_pose_basis(const PoseBasis& basis) {
    if (basis.neutral.rows() == 0) invalid("pose basis: the neutral has no vertices");
    if (basis.names.size() != basis.displacements.size())
        invalid("pose basis: " + std::to_string(basis.names.size()) + " names for " +
                std::to_string(basis.displacements.size()) + " displacement matrices");
    std::unordered_set<std::string> seen;
    for (std::size_t k = 0; k < basis.names.size(); ++k) {
        const std::string& n = basis.names[k];
        if (n.empty()) invalid("pose basis: pose " + std::to_string(k) + " has no name");
        if (!seen.insert(n).second) invalid("pose basis: pose '" + n + "' appears twice");
        if (basis.displacements[k].rows() != basis.neutral.rows())
            invalid("pose basis: displacements of '" + n + "' have " + std::to_string(basis.displacements[k].rows()) +
                    " rows, the neutral " + std::to_string(basis.neutral.rows()));
    }
}

int pose_index(const PoseBasis& basis, std::string_view pose) {
    for (std::size_t k = 0; k < basis.names.size(); ++k)
        if (basis.names[k] == pose) return static_cast<int>(k);
    invalid("unknown pose '" + std::string(pose) + "' (known: " + known_list(basis) + ")");
}

Curve parse_curve(std::string_view name) {
    if (name == "linear") return Curve::kLinear;
    if (name == "ease") return Curve::kEaseInOut;
    invalid("unknown curve '" + std::string(name) + "' (known: linear, ease)");
}

std::string_view curve_name(Curve curve) { return curve == Curve::kLinear ? "linear" : "ease"; }

double apply_curve(double amount, Curve curve) {
    if (!std::isfinite(amount) || amount < 0.0 || amount > 1.0)
        invalid("pose amount must be between 0 and 1 (0 % .. 100 %), got " + fmt(amount));
    if (curve == Curve::kLinear) return amount;
    // Smoothstep: zero velocity at both ends (the face starts and settles gently, the paper's future work
    // item 1,
    // "non-linear movement"), and exactly 0 and 1 at the ends so 0 % and 100 % stay exact.
    return amount * amount * (3.0 - 2.0 * amount);
}

Positions interpolate(const PoseBasis& basis, std::string_view pose, double amount, Curve curve) {
    validate_pose_basis(basis);
    const int k = pose_index(basis, pose);
    const double w = apply_curve(amount, curve);
    if (w == 0.0) return basis.neutral;  // exact, whatever the matrix holds
    return basis.neutral + w * basis.displacements[static_cast<std::size_t>(k)];
}

PoseWeights parse_pose_weights(std::string_view text) {
    PoseWeights out;
    if (trim(text).empty()) return out;
    std::size_t start = 0;
    while (start <= text.size()) {
        const std::size_t comma = std::min(text.find(',', start), text.size());
        const std::string_view item = trim(text.substr(start, comma - start));
        const std::string where = "weights '" + std::string(text) + "': ";
        const std::size_t eq = item.find('=');
        if (eq == std::string_view::npos)
            invalid(where + "'" + std::string(item) + "' is not pose=weight");
        const std::string name(trim(item.substr(0, eq)));
        const std::string_view value = trim(item.substr(eq + 1));
        if (name.empty()) invalid(where + "'" + std::string(item) + "' has no pose name");
        double w = 0.0;
        const auto r = std::from_chars(value.data(), value.data() + value.size(), w);
        if (value.empty() || r.ec != std::errc() || r.ptr != value.data() + value.size())
            invalid(where + "'" + std::string(value) + "' (for '" + name + "') is not a number");
        check_weight(where, name, w);
        for (const auto& pw : out)
            if (pw.pose == name) invalid(where + "pose '" + name + "' is given twice");
        out.push_back({name, w});
        start = comma + 1;
    }
    return out;
}

Eigen::VectorXd weight_vector(const PoseBasis& basis, const PoseWeights& weights) {
    Eigen::VectorXd w = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(basis.names.size()));
    std::vector<char> given(basis.names.size(), 0);
    for (const auto& pw : weights) {
        const int k = pose_index(basis, pw.pose);
        if (given[static_cast<std::size_t>(k)]) invalid("weights: pose '" + pw.pose + "' is given twice");
        given[static_cast<std::size_t>(k)] = 1;
        check_weight("weights: ", pw.pose, pw.weight);
        w(k) = pw.weight;
    }
    return w;
}

Positions blend(const PoseBasis& basis, const PoseWeights& weights) {
    validate_pose_basis(basis);
    Positions out;
    blend_into(basis, weight_vector(basis, weights), out);
    return out;
}

void blend_into(const PoseBasis& basis, const Eigen::VectorXd& weights, Positions& out) {
    assert(weights.size() == static_cast<Eigen::Index>(basis.displacements.size()));
    // One vectorised pass per pose with a non-zero weight. Row blocks kept in L1 measured slower than
    // this (the bench); PackedPoses is the fast path for playback.
    out = basis.neutral;
    for (Eigen::Index k = 0; k < weights.size(); ++k)
        if (weights(k) != 0.0) out.noalias() += weights(k) * basis.displacements[static_cast<std::size_t>(k)];
}

PackedPoses pack_poses(const PoseBasis& basis) {
    validate_pose_basis(basis);
    PackedPoses p;
    p.neutral = basis.neutral;
    p.names = basis.names;
    const Eigen::Index n = basis.neutral.size();
    p.displacements.resize(n, static_cast<Eigen::Index>(basis.names.size()));
    for (std::size_t k = 0; k < basis.displacements.size(); ++k)
        p.displacements.col(static_cast<Eigen::Index>(k)) =
            Eigen::Map<const Eigen::VectorXd>(basis.displacements[k].data(), n).cast<float>();
    return p;
}

void blend_into(const PackedPoses& poses, const Eigen::VectorXd& weights, Positions& out) {
    assert(weights.size() == poses.displacements.cols());
    const Eigen::Index n = poses.neutral.size();
    out.resize(poses.neutral.rows(), 3);
    const Eigen::VectorXf w = weights.cast<float>();
    // One matrix-vector product per block into a float buffer that stays in L1, then added to the
    // (double) neutral: every displacement byte is read once, the output written once.
    constexpr Eigen::Index kBlock = 1536;
    Eigen::Matrix<float, kBlock, 1> sum;
    for (Eigen::Index b = 0; b < n; b += kBlock) {
        const Eigen::Index len = std::min(kBlock, n - b);
        sum.head(len).noalias() = poses.displacements.middleRows(b, len) * w;
        Eigen::Map<Eigen::VectorXd>(out.data() + b, len) =
            Eigen::Map<const Eigen::VectorXd>(poses.neutral.data() + b, len) + sum.head(len).cast<double>();
    }
}

// ---------------------------------------------------------------------------------------------------
// Timelines

void validate_timeline(const Timeline& timeline) {
    if (!std::isfinite(timeline.fps) || timeline.fps <= 0.0)
        invalid("timeline: fps must be a positive number, got " + fmt(timeline.fps));
    if (timeline.fps > kMaxTimelineFps) invalid("timeline: fps " + fmt(timeline.fps) + " is above the limit of " + fmt(kMaxTimelineFps));
    if (timeline.keys.empty()) invalid("timeline: no keys");
    if (timeline.keys.size() > kMaxTimelineKeys)
        invalid("timeline: " + std::to_string(timeline.keys.size()) + " keys, more than the limit of " + std::to_string(kMaxTimelineKeys));
    for (std::size_t i = 0; i < timeline.keys.size(); ++i) {
        const Keyframe& k = timeline.keys[i];
        const std::string where = "timeline: key " + std::to_string(i) + " ";
        if (!std::isfinite(k.t_s) || k.t_s < 0.0) invalid(where + "has time " + fmt(k.t_s) + " s (must be >= 0)");
        if (k.t_s > kMaxTimelineSeconds)
            invalid(where + "at " + fmt(k.t_s) + " s is beyond the limit of " + fmt(kMaxTimelineSeconds) + " s");
        if (i > 0 && !(k.t_s > timeline.keys[i - 1].t_s))
            invalid(where + "at " + fmt(k.t_s) + " s is not after key " + std::to_string(i - 1) + " at " +
                    fmt(timeline.keys[i - 1].t_s) + " s (keys must be in increasing time order)");
        for (std::size_t a = 0; a < k.weights.size(); ++a) {
            if (k.weights[a].pose.empty()) invalid(where + "has a weight without a pose name");
            check_weight(where, k.weights[a].pose, k.weights[a].weight);
            for (std::size_t b = 0; b < a; ++b)
                if (k.weights[b].pose == k.weights[a].pose) invalid(where + "gives pose '" + k.weights[a].pose + "' twice");
        }
    }
}

Timeline parse_timeline(std::string_view text) {
    using nlohmann::json;
    if (text.size() > kMaxTimelineJsonBytes)
        invalid("timeline: " + std::to_string(text.size()) + " bytes of JSON, more than the limit of " + std::to_string(kMaxTimelineJsonBytes));
    json j;
    try {
        j = json::parse(text.begin(), text.end());
    } catch (const json::exception& e) {
        invalid(std::string("timeline: not valid JSON: ") + e.what());
    }
    if (!j.is_object()) invalid("timeline: expected a JSON object with \"keys\"");
    Timeline t;
    for (const auto& [member, value] : j.items()) {
        if (member == "fps") {
            if (!value.is_number()) invalid("timeline: \"fps\" must be a number");
            t.fps = value.get<double>();
        } else if (member == "curve") {
            if (!value.is_string()) invalid("timeline: \"curve\" must be \"linear\" or \"ease\"");
            t.curve = parse_curve(value.get<std::string>());
        } else if (member != "keys") {
            // Strict: a misspelt member ("key", "fsp") would otherwise be silently ignored.
            invalid("timeline: unknown member \"" + member + "\" (known: fps, curve, keys)");
        }
    }
    if (!j.contains("keys") || !j["keys"].is_array()) invalid("timeline: \"keys\" must be an array");
    std::size_t i = 0;
    for (const auto& kj : j["keys"]) {
        const std::string where = "timeline: key " + std::to_string(i++) + ": ";
        if (!kj.is_object()) invalid(where + "expected an object {\"t\": .., \"weights\": {..}}");
        Keyframe k;
        for (const auto& [member, value] : kj.items()) {
            if (member == "t") {
                if (!value.is_number()) invalid(where + "\"t\" must be a number (seconds)");
                k.t_s = value.get<double>();
            } else if (member == "weights") {
                if (!value.is_object()) invalid(where + "\"weights\" must be an object {\"pose\": weight}");
                for (const auto& [pose, w] : value.items()) {
                    if (!w.is_number()) invalid(where + "weight of '" + pose + "' is not a number");
                    k.weights.push_back({pose, w.get<double>()});
                }
            } else {
                invalid(where + "unknown member \"" + member + "\" (known: t, weights)");
            }
        }
        if (!kj.contains("t")) invalid(where + "has no \"t\"");
        t.keys.push_back(std::move(k));
    }
    validate_timeline(t);
    return t;
}

std::string timeline_to_json(const Timeline& timeline) {
    using nlohmann::json;
    json j;
    j["fps"] = timeline.fps;
    j["curve"] = std::string(curve_name(timeline.curve));
    j["keys"] = json::array();
    for (const auto& k : timeline.keys) {
        json w = json::object();
        for (const auto& pw : k.weights) w[pw.pose] = pw.weight;
        j["keys"].push_back({{"t", k.t_s}, {"weights", w}});
    }
    return j.dump();
}

std::vector<std::string> timeline_poses(const Timeline& timeline) {
    std::vector<std::string> poses;
    for (const auto& k : timeline.keys)
        for (const auto& pw : k.weights)
            if (std::find(poses.begin(), poses.end(), pw.pose) == poses.end()) poses.push_back(pw.pose);
    return poses;
}

double timeline_duration(const Timeline& timeline) { return timeline.keys.empty() ? 0.0 : timeline.keys.back().t_s; }

namespace {

double key_weight(const Keyframe& k, const std::string& pose) {
    for (const auto& pw : k.weights)
        if (pw.pose == pose) return pw.weight;
    return 0.0;
}

// Weights at t for `poses`, into row `row` of out (keys validated by the caller).
template <typename Row>
void sample_into(const Timeline& tl, const std::vector<std::string>& poses, double t, Row&& row) {
    const auto& keys = tl.keys;
    // The first key after t; keys are strictly increasing.
    const auto next = std::upper_bound(keys.begin(), keys.end(), t, [](double v, const Keyframe& k) { return v < k.t_s; });
    const Keyframe* a = next == keys.begin() ? &keys.front() : &*(next - 1);
    const Keyframe* b = next == keys.end() ? &keys.back() : &*next;
    double s = 0.0;
    if (a != b) s = apply_curve(std::clamp((t - a->t_s) / (b->t_s - a->t_s), 0.0, 1.0), tl.curve);
    for (std::size_t p = 0; p < poses.size(); ++p) {
        const double wa = key_weight(*a, poses[p]), wb = key_weight(*b, poses[p]);
        row(static_cast<Eigen::Index>(p)) = wa + s * (wb - wa);
    }
}

}  // namespace

PoseWeights sample_timeline(const Timeline& timeline, double t_s) {
    validate_timeline(timeline);
    if (!std::isfinite(t_s)) invalid("timeline: sample time must be finite");
    const auto poses = timeline_poses(timeline);
    Eigen::VectorXd w(static_cast<Eigen::Index>(poses.size()));
    sample_into(timeline, poses, t_s, [&](Eigen::Index i) -> double& { return w(i); });
    PoseWeights out;
    for (std::size_t p = 0; p < poses.size(); ++p) out.push_back({poses[p], w(static_cast<Eigen::Index>(p))});
    return out;
}

TimelineSamples sample_frames(const Timeline& timeline, double fps) {
    validate_timeline(timeline);
    if (!std::isfinite(fps)) invalid("timeline: sampling rate must be finite");
    if (fps > kMaxTimelineFps) invalid("timeline: sampling rate " + fmt(fps) + " is above the limit of " + fmt(kMaxTimelineFps));
    if (fps <= 0.0) fps = timeline.fps;
    TimelineSamples out;
    out.poses = timeline_poses(timeline);
    // The small tolerance keeps the last key's frame when duration * fps is an integer up to rounding.
    const auto frames = static_cast<Eigen::Index>(std::floor(timeline_duration(timeline) * fps + 1e-9)) + 1;
    out.weights.resize(frames, static_cast<Eigen::Index>(out.poses.size()));
    out.times_s.resize(static_cast<std::size_t>(frames));
    for (Eigen::Index f = 0; f < frames; ++f) {
        const double t = static_cast<double>(f) / fps;
        out.times_s[static_cast<std::size_t>(f)] = t;
        sample_into(timeline, out.poses, t, [&](Eigen::Index i) -> double& { return out.weights(f, i); });
    }
    return out;
}

std::vector<int> pose_indices(const PoseBasis& basis, const std::vector<std::string>& poses) {
    std::vector<int> idx;
    idx.reserve(poses.size());
    for (const auto& p : poses) idx.push_back(pose_index(basis, p));
    return idx;
}

}  // namespace facestation::processing
