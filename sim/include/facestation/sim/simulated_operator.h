// The simulated operator: clicks the 48 base-face landmarks on a raw scan at their true positions plus
// clicking error (Gaussian in the view plane, then onto the scan's surface, as a click on a rendered
// mesh lands), and at a configurable rate makes a mistake (two landmarks swapped, or one misplaced) for
// robustness tests. The mistakes are returned apart, as truth.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "facestation/core/mesh.h"

namespace facestation::sim {

struct OperatorOptions {
    double click_sigma_mm = 1.0;   // per axis of the view plane
    double mistake_rate = 0.0;     // probability that a landmark file holds one mistake
    double misplace_mm = 12.0;     // how far a misplaced landmark lands from its true position
    std::uint64_t seed = 1;
};

struct OperatorMistake {
    std::string kind;   // "swap" or "misplace"
    int landmark = -1;  // base-face landmark id
    int other = -1;     // the landmark it was swapped with (swap only)
};

struct OperatorClicks {
    Positions landmarks;                   // 48 x 3, mm, on the scan (scanner frame)
    std::vector<OperatorMistake> mistakes; // truth: empty for a careful operator
};

// `true_landmarks` is 48 x 3 in the scan's frame. Throws Error(kInvalidArgument) for an empty scan,
// a wrong landmark count or negative options.
OperatorClicks place_landmarks(const Mesh& scan, const Positions& true_landmarks, const OperatorOptions& options = {});

}  // namespace facestation::sim
