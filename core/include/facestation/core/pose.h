// The poses a station asks a person for, as one vocabulary every module shares: the neutral, the six
// universal expressions and eyes closed, in the order an enrolment asks for them. Names are the
// strings stored in the catalogue and written into files ("neutral", "joy", ...).
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>

namespace facestation {

enum class Pose { kNeutral, kJoy, kSadness, kFear, kAnger, kSurprise, kDisgust, kEyesClosed };

// Every pose in enrolment order (the order of the paper's Fig. 4 rows after the neutral).
inline constexpr std::array<Pose, 8> kEnrolmentPoses{Pose::kNeutral, Pose::kJoy,      Pose::kSadness, Pose::kFear,
                                                     Pose::kAnger,   Pose::kSurprise, Pose::kDisgust, Pose::kEyesClosed};
// The six universal expressions, in enrolment order.
inline constexpr std::array<Pose, 6> kExpressions{Pose::kJoy, Pose::kSadness, Pose::kFear, Pose::kAnger, Pose::kSurprise, Pose::kDisgust};

// "neutral", "joy", "sadness", "fear", "anger", "surprise", "disgust", "eyes_closed".
std::string_view pose_name(Pose pose);
// The pose of a stored name; nullopt for any other name (a viseme, a custom pose).
std::optional<Pose> parse_pose(std::string_view name);

// The name of the neutral pose, the one every displacement is measured from.
inline constexpr std::string_view kNeutralPoseName = "neutral";
inline bool is_neutral(std::string_view name) { return name == kNeutralPoseName; }

// A pose name's place in enrolment order; any name that is not one of the eight comes after them (so
// that bases, figures and morph targets come out in the order people are asked for the poses).
int pose_rank(std::string_view name);

}  // namespace facestation
