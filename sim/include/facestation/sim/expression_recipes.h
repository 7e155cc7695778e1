// The poses a simulated person is scanned in and the ICT recipe of each: the six universal expressions
// built from the model's action-unit shapes after the EMFACS prototypes, plus
// eyes closed (AU43). Recipes are the population mean; person.h varies them per person.
#pragma once

#include <array>
#include <cstdint>
#include <string_view>
#include <vector>

#include "facestation/core/pose.h"

namespace facestation::sim {

// Every pose in the simulator's order: neutral, joy, sadness, surprise, fear, anger, disgust, eyes
// closed (not enrolment order). People, datasets and contact sheets are made in this order.
inline constexpr std::array<Pose, 8> kAllPoses{Pose::kNeutral, Pose::kJoy,   Pose::kSadness, Pose::kSurprise,
                                               Pose::kFear,    Pose::kAnger, Pose::kDisgust, Pose::kEyesClosed};

// A pose's number in the simulator: its place in kAllPoses (neutral 0 ... surprise 3, fear 4, anger 5,
// disgust 6, eyes_closed 7). Every seed that depends on the pose and every per-pose table of a Person is
// keyed by it, not by core's enum value, so that each simulated person, scan and figure stays the same
// whatever order the station asks for the poses in.
constexpr std::uint64_t seed_index(Pose pose) {
    switch (pose) {
        case Pose::kNeutral: return 0;
        case Pose::kJoy: return 1;
        case Pose::kSadness: return 2;
        case Pose::kSurprise: return 3;
        case Pose::kFear: return 4;
        case Pose::kAnger: return 5;
        case Pose::kDisgust: return 6;
        case Pose::kEyesClosed: return 7;
    }
    return 0;
}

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
