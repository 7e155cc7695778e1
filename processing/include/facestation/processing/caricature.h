// Caricatures after Blanz & Vetter: the average neutral of N subjects, and a subject
// moved away from it or towards it, v' = a + alpha (v - a) per vertex: alpha > 1 exaggerates, 0..1 goes
// towards the average (0 gives it), alpha < 0 gives the anti-face. alpha may vary per face region.
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/processing/face_regions.h"
#include "facestation/processing/transfer.h"

namespace facestation::processing {

// The per-vertex mean of `faces` after rigid alignment to each other (procrustes_mean), in faces[0]'s
// frame. Throws Error(kInvalidArgument) for no faces or differing vertex counts.
Positions average_face(const std::vector<Positions>& faces, FitVertices fit = FitVertices::kStableRegions);

// v' = a + alpha (v - a), with the average `average` rigidly fitted onto `subject` first, so the result
// is in the subject's frame: alpha = 1 returns the subject, alpha = 0 the (aligned) average. Throws
// Error(kInvalidArgument) for differing vertex counts or a non-finite alpha.
Positions caricature(const Positions& subject, const Positions& average, double alpha,
                     FitVertices fit = FitVertices::kStableRegions);

// The same with one alpha per vertex (#V). Throws Error(kInvalidArgument) for a length that differs or
// non-finite entries.
Positions caricature(const Positions& subject, const Positions& average, const Eigen::VectorXd& alpha,
                     FitVertices fit = FitVertices::kStableRegions);

// Per-vertex alphas of the 9,648-vertex corresponded mesh from one alpha per FaceRegion (index:
// static_cast<int>(region)). Each vertex mixes its landmarks' region alphas by its landmark weights
// (landmark_weights()), so alpha changes smoothly across region borders instead of tearing the mesh;
// a vertex deep inside a region gets that region's alpha.
Eigen::VectorXd region_alphas(const std::array<double, kFaceRegionCount>& alpha_by_region);

}  // namespace facestation::processing
