// Pose names and order (pose.h).
#include "facestation/core/pose.h"

namespace facestation {

std::string_view pose_name(Pose pose) {
    switch (pose) {
        case Pose::kNeutral: return "neutral";
        case Pose::kJoy: return "joy";
        case Pose::kSadness: return "sadness";
        case Pose::kFear: return "fear";
        case Pose::kAnger: return "anger";
        case Pose::kSurprise: return "surprise";
        case Pose::kDisgust: return "disgust";
        case Pose::kEyesClosed: return "eyes_closed";
    }
    return "unknown";
}

std::optional<Pose> parse_pose(std::string_view name) {
    for (const Pose p : kEnrolmentPoses)
        if (pose_name(p) == name) return p;
    return std::nullopt;
}

int pose_rank(std::string_view name) {
    const auto pose = parse_pose(name);
    return pose ? static_cast<int>(*pose) : static_cast<int>(kEnrolmentPoses.size());
}

}  // namespace facestation
