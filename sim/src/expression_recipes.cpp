// The emotion recipes on the ICT shapes (after EMFACS) with the AU each term realises; sim/README.md
// repeats it as the documented AU -> ICT mapping.
#include "facestation/sim/expression_recipes.h"

namespace facestation::sim {

static_assert([] {
    for (std::size_t i = 0; i < kAllPoses.size(); ++i)
        if (seed_index(kAllPoses[i]) != i) return false;
    return true;
}(), "seed_index is a pose's place in kAllPoses");

const std::vector<RecipeTerm>& recipe(Pose pose) {
    // AU25 (lips part) is jawOpen 0.1; AU26 (jaw drop) is jawOpen 0.3-0.45; AU23 (lip tightener) has no
    // shape of its own and is mouthPress + both lip rolls (a suggested FACS mapping).
    static const std::vector<RecipeTerm> kNone;
    static const std::vector<RecipeTerm> kJoy{
        {"mouthSmile", 0.9, true, 12}, {"cheekSquint", 0.6, true, 6}, {"jawOpen", 0.1, false, 25}};
    static const std::vector<RecipeTerm> kSadness{{"browInnerUp", 0.8, true, 1},
                                                  {"browDown", 0.3, true, 4},
                                                  {"mouthFrown", 0.7, true, 15},
                                                  {"mouthShrugLower", 0.3, false, 17}};
    static const std::vector<RecipeTerm> kSurprise{{"browInnerUp", 0.9, true, 1},
                                                   {"browOuterUp", 0.9, true, 2},
                                                   {"eyeWide", 0.5, true, 5},
                                                   {"jawOpen", 0.45, false, 26}};
    static const std::vector<RecipeTerm> kFear{{"browInnerUp", 0.8, true, 1}, {"browOuterUp", 0.5, true, 2},
                                               {"browDown", 0.4, true, 4},    {"eyeWide", 0.8, true, 5},
                                               {"mouthStretch", 0.7, true, 20}, {"jawOpen", 0.3, false, 26}};
    static const std::vector<RecipeTerm> kAnger{{"browDown", 0.9, true, 4},        {"eyeSquint", 0.6, true, 7},
                                                {"eyeWide", 0.2, true, 5},         {"mouthPress", 0.6, true, 23},
                                                {"mouthRollLower", 0.2, false, 23}, {"mouthRollUpper", 0.2, false, 23}};
    static const std::vector<RecipeTerm> kDisgust{{"noseSneer", 0.9, true, 9},
                                                  {"mouthUpperUp", 0.5, true, 10},
                                                  {"mouthFrown", 0.4, true, 15},
                                                  {"mouthLowerDown", 0.3, true, 16},
                                                  {"mouthShrugLower", 0.3, false, 17}};
    static const std::vector<RecipeTerm> kEyesClosed{{"eyeBlink", 1.0, true, 43}};
    switch (pose) {
        case Pose::kNeutral: return kNone;
        case Pose::kJoy: return kJoy;
        case Pose::kSadness: return kSadness;
        case Pose::kSurprise: return kSurprise;
        case Pose::kFear: return kFear;
        case Pose::kAnger: return kAnger;
        case Pose::kDisgust: return kDisgust;
        case Pose::kEyesClosed: return kEyesClosed;
    }
    return kNone;
}

}  // namespace facestation::sim
