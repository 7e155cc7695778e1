// SimulatedSubject: the scripted person of simulated_subject.h.
#include "facestation/sim/simulated_subject.h"

#include "facestation/core/error.h"
#include "facestation/sim/random.h"

namespace facestation::sim {

std::string_view behaviour_name(Behaviour behaviour) {
    switch (behaviour) {
        case Behaviour::kStill: return "still";
        case Behaviour::kMoves: return "moves";
        case Behaviour::kBlinks: return "blinks";
        case Behaviour::kUnderActs: return "under-acts";
    }
    return "?";
}

SimulatedSubject::SimulatedSubject(const processing::FaceModel& model, std::uint64_t seed, SubjectScript script)
    : model_(model), person_(make_person(model, seed)), albedo_(paint_albedo(model, person_)), script_(script) {}

void SimulatedSubject::take_pose(const std::string& pose_name) {
    if (const auto pose = parse_pose(pose_name)) {
        std::lock_guard lock(mutex_);
        pose_ = *pose;
    }
}

std::string SimulatedSubject::pose() const {
    std::lock_guard lock(mutex_);
    return std::string(pose_name(pose_));
}

PersonScan SimulatedSubject::scan(const ScannerOptions& scanner) {
    Pose pose;
    int attempt = 1;
    {
        std::lock_guard lock(mutex_);
        pose = pose_;
        for (const auto& s : history_)
            if (s.pose == pose_name(pose)) ++attempt;
    }
    // The script is drawn from the person, the pose and the attempt, so a rerun behaves the same.
    Random r(derive_seed(derive_seed(person_.seed, 0x5c41'7700u), seed_index(pose) * 100 + static_cast<std::uint64_t>(attempt)));
    Behaviour behaviour = Behaviour::kStill;
    const double u = r.uniform();
    if (script_.force) behaviour = *script_.force;
    else if (u < script_.move_rate) behaviour = Behaviour::kMoves;
    else if (u < script_.move_rate + script_.blink_rate && pose != Pose::kEyesClosed) behaviour = Behaviour::kBlinks;
    else if (u < script_.move_rate + script_.blink_rate + script_.under_act_rate && pose != Pose::kNeutral &&
             pose != Pose::kEyesClosed)
        behaviour = Behaviour::kUnderActs;

    ScannerOptions o = scanner;
    o.drift_speed_mm_s = behaviour == Behaviour::kMoves ? script_.moving_drift_mm_s : script_.still_drift_mm_s;
    o.drift_rotation_deg_s = behaviour == Behaviour::kMoves ? script_.moving_rotation_deg_s : script_.still_rotation_deg_s;
    ScanVariation variation = scan_variation(model_, person_, pose, attempt - 1);
    if (behaviour == Behaviour::kBlinks) {
        for (const char* name : {"eyeBlink_L", "eyeBlink_R"})
            if (const auto i = model_.expression_index(name)) variation.expression_weights(*i) = 1.0;
    } else if (behaviour == Behaviour::kUnderActs) {
        variation.expression_weights *= script_.under_act_intensity;
    }
    PersonScan result = scan_person(model_, person_, albedo_, variation, attempt - 1, o);
    std::lock_guard lock(mutex_);
    history_.push_back(SubjectScan{std::string(pose_name(pose)), attempt, behaviour,
                                   make_truth_record(result, person_.seed, attempt, std::string(behaviour_name(behaviour)))});
    return result;
}

PersonScan SimulatedSubject::photograph(const ScannerOptions& scanner) const {
    const Pose pose = [&] {
        std::lock_guard lock(mutex_);
        return pose_;
    }();
    ScannerOptions o = scanner;
    o.mode = ScanMode::kFast;
    o.drift_speed_mm_s = 0.0;
    o.drift_rotation_deg_s = 0.0;
    return scan_person(model_, person_, albedo_, pose, 0, o);
}

std::vector<SubjectScan> SimulatedSubject::history() const {
    std::lock_guard lock(mutex_);
    return history_;
}

}  // namespace facestation::sim
