// The simulated person at the station: hears the prompts (take_pose), and when the scanner sweeps,
// is scanned in that pose with the full scanner physics. A seeded script decides, per attempt, whether
// the person holds still (a seated person with a head rest drifts a fraction of a millimetre a
// second), moves during the sweep, blinks, or under-acts the expression, so that the station's quality
// checks meet what they guard against. Every scan's truth is kept for evaluation (sim/eval only).
#pragma once

#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "facestation/processing/face_model.h"
#include "facestation/sim/albedo.h"
#include "facestation/sim/person.h"
#include "facestation/sim/person_scan.h"
#include "facestation/sim/scan_truth_record.h"

namespace facestation::sim {

enum class Behaviour { kStill, kMoves, kBlinks, kUnderActs };
std::string_view behaviour_name(Behaviour behaviour);  // "still", "moves", "blinks", "under-acts"

struct SubjectScript {
    double move_rate = 0.06;         // chance that an attempt is spoilt by moving during the sweep
    double blink_rate = 0.04;        // ... by a blink (eyes shut in a pose that wants them open)
    double under_act_rate = 0.03;    // ... by an expression too faint to count (expressions only)
    double still_drift_mm_s = 0.3;   // drift of a person holding still against the head rest
    double still_rotation_deg_s = 0.06;
    double moving_drift_mm_s = 8.0;  // a person who shifts during the 2.5 s sweep
    double moving_rotation_deg_s = 2.0;
    double under_act_intensity = 0.0;  // the person keeps a neutral face
    std::optional<Behaviour> force;  // every attempt behaves so (tests)
};

// One scan taken of the subject: how they behaved, and its compact truth.
struct SubjectScan {
    std::string pose;
    int attempt = 0;  // 1-based, per pose
    Behaviour behaviour = Behaviour::kStill;
    ScanTruthRecord truth;
};

class SimulatedSubject {
public:
    // Draws person `seed` (make_person) and paints the albedo. Throws what they throw.
    SimulatedSubject(const processing::FaceModel& model, std::uint64_t seed, SubjectScript script = {});

    const Person& person() const { return person_; }
    const SubjectScript& script() const { return script_; }

    // The person hears a prompt. Unknown pose names leave the person in their current pose.
    void take_pose(const std::string& pose_name);
    std::string pose() const;

    // One sweep of the scanner: the person in the current pose, behaving as the script says for this
    // attempt. Thread-safe (the scanner's device thread calls it).
    PersonScan scan(const ScannerOptions& scanner);

    // A photograph by the 2D camera: the person in the current pose, still (FAST range grid, unused);
    // not counted as a scan.
    PersonScan photograph(const ScannerOptions& scanner) const;

    // The scans taken so far, in order.
    std::vector<SubjectScan> history() const;

private:
    const processing::FaceModel& model_;
    Person person_;
    AlbedoTexture albedo_;
    SubjectScript script_;
    mutable std::mutex mutex_;
    Pose pose_ = Pose::kNeutral;
    std::vector<SubjectScan> history_;
};

}  // namespace facestation::sim
