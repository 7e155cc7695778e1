// Ground truth for landmarks: the ICT face-model vertex that marks each of the 48 base-face landmarks
// (Multi-PIE 68 indices where they fit; face-side jaw substitutes; forehead, temple,
// cheek and jaw points picked on the model where a frontal scanner still sees the surface).
// Lives in sim/, not processing/: only the simulator and evaluation may know the true positions.
#pragma once

#include <array>

#include "facestation/core/mesh.h"

namespace facestation::sim {

// ICT vertex id per base-face landmark, in base-face order (see processing/base_face.h).
const std::array<int, 48>& ict_landmark_vertices();

// The 48 landmark positions on a face given as all ICT vertices (#V x 3), base-face order.
Positions true_landmarks(const Positions& ict_vertices);

}  // namespace facestation::sim
