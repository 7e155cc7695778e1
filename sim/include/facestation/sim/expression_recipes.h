// The poses a simulated person is scanned in and the ICT recipe of each: the six universal expressions
// built from the model's action-unit shapes after the EMFACS prototypes, plus
// eyes closed (AU43). Recipes are the population mean; person.h varies them per person.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace facestation::sim {

enum class Pose { kNeutral, kJoy, kSadness, kSurprise, kFear, kAnger, kDisgust, kEyesClosed };

inline constexpr std::array<Pose, 8> kAllPoses{Pose::kNeutral, Pose::kJoy,   Pose::kSadness, Pose::kSurprise,
                                               Pose::kFear,    Pose::kAnger, Pose::kDisgust, Pose::kEyesClosed};

// "neutral", "joy", "sadness", "surprise", "fear", "anger", "disgust", "eyes_closed".
std::string_view pose_name(Pose pose);
std::optional<Pose> parse_pose(std::string_view name);

// One ingredient: an ICT shape by base name. Sided shapes ("mouthSmile") expand to _L and _R with the
// same weight; unsided ones ("jawOpen") are used as named. `au` is the FACS action unit it stands for.
struct RecipeTerm {
    std::string_view shape;
    double weight;
    bool sided;
    int au;
};

// The recipe of a pose (empty for neutral). Weights 0..1, left and right equal (EMFACS recipes on the ICT
// shapes).
const std::vector<RecipeTerm>& recipe(Pose pose);

}  // namespace facestation::sim
