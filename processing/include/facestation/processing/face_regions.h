// Face regions on the corresponded mesh. Every vertex of every level descends from the base face by
// 1-to-4 splits, so it has a fixed parametric position inside one base triangle: its weights on the 48
// landmarks (from the linear stencils, identical for every face). A vertex belongs to the region of its
// heaviest landmark; the "stable" mask (forehead, temples, nose bridge: what expressions barely move)
// is the set of vertices whose weight on those landmarks is at least a threshold. Apart from the
// landmarks, a measured table says how far each expression moves the skin under every vertex (along the
// surface normal, RMS over simulated people: processing/data/expression_motion.txt, made offline by
// tests/processing/expression_motion_tool.cpp); rigid alignment keeps to the vertices it moves least.
#pragma once

#include <optional>
#include <string_view>
#include <string>
#include <vector>

#include <Eigen/SparseCore>

#include "facestation/core/mesh.h"
#include "facestation/core/pose.h"

namespace facestation::processing {

enum class FaceRegion { kForehead, kBrows, kEyes, kNose, kCheeks, kMouth, kChinJaw };
inline constexpr int kFaceRegionCount = 7;

std::string_view face_region_name(FaceRegion region);

// Region of a base-face landmark (by its name: forehead_* and temple_* -> forehead, nose_bridge -> nose...).
FaceRegion landmark_region(int landmark);

// Per vertex of the corresponded mesh at `level` (0-4; 4 gives 9,648 entries), its weights on the 48
// landmarks: #V x 48, each row sums to 1.
const Eigen::SparseMatrix<double, Eigen::RowMajor>& landmark_weights(int level = 4);

// The triangles of the corresponded mesh at `level` (0-4; 4 gives the 18,944 of every corresponded face:
// linear and Loop steps split alike, so the topology is the same whatever the schedule).
const Triangles& corresponded_triangles(int level = 4);

// Per vertex at `level`, its region.
const std::vector<FaceRegion>& vertex_regions(int level = 4);

// Vertices at `level` whose weight on the forehead, temple and nose-bridge landmarks is >= threshold.
std::vector<int> stable_vertices(double threshold = 0.6, int level = 4);

// Per vertex of the corresponded mesh (level 4: 9,648 entries): RMS motion along the surface normal, mm,
// that the pose a scan shows gives the skin there, over the simulated people of the table. `pose` is the
// scan's pose when the caller knows it (enrolment prompts each); one of the six expressions has its own
// column, any other pose (neutral, eyes closed) or none pools all six.
const std::vector<double>& expression_motion(std::optional<Pose> pose = std::nullopt);

// The `count` level-4 vertices that `pose` moves least (pooled as expression_motion()), in increasing id
// order. Throws Error(kInvalidArgument) unless 3 <= count <= 9,648.
std::vector<int> least_moving_vertices(std::optional<Pose> pose, int count);

}  // namespace facestation::processing
