// A face from the model turned into a raw-scan-like mesh: random identity weights (N(0,1), seeded),
// the full face area of the ICT model in mm resampled on a regular grid in its texture domain (about
// 60,000 vertices, no holes but the eyes and mouth), plus the eyeballs (which fill the eye openings),
// with the true landmarks and the true surface kept for evaluation. The input of `correspond --demo`
// and of the foundation tests; the full scanner simulation is sim/scanner.
#pragma once

#include <cstdint>
#include <random>

#include "facestation/core/mesh.h"
#include "facestation/processing/face_model.h"
#include "facestation/sim/surface_resampling.h"

namespace facestation::sim {

struct ResampledFace {
    Eigen::VectorXd identity_weights;  // 100, ~N(0, 1)
    Mesh truth;                        // face area + eyeballs for these weights (mm); the true surface
    ResampledSurface scan;             // resampled face area + the eyeballs' own triangles (the "raw scan");
                                       // source_triangle/barycentric refer to `truth`
    Positions landmarks;               // 48 x 3 true landmark positions (mm)
};

// Random identity weights ~N(0, sigma^2) for the model's identity modes, from `seed`.
Eigen::VectorXd random_identity(const processing::FaceModel& model, std::uint64_t seed, double sigma = 1.0);

// The face area (ICT vertices 0-9408, polygons 0-9229) for the given weights, in mm.
Mesh face_area(const processing::FaceModel& model, const Eigen::VectorXd& identity_weights,
               const Eigen::VectorXd& expression_weights = Eigen::VectorXd());

// Grid of the texture-space resampling: 245 cells per unit of u and v gives about 60,000 face vertices.
inline constexpr int kDefaultTextureGrid = 245;

ResampledFace make_resampled_face(const processing::FaceModel& model, std::uint64_t seed,
                                  int texture_grid = kDefaultTextureGrid);

}  // namespace facestation::sim
