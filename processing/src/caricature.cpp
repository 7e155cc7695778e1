// Average face and caricatures (see caricature.h).
#include "facestation/processing/caricature.h"

#include <cmath>
#include <string>

#include "facestation/core/error.h"
#include "facestation/processing/rigid_alignment.h"

namespace facestation::processing {

Positions average_face(const std::vector<Positions>& faces, FitVertices fit) { return procrustes_mean(faces, fit).mean; }

Positions caricature(const Positions& subject, const Positions& average, double alpha, FitVertices fit) {
    if (!std::isfinite(alpha)) throw_error(ErrorCode::kInvalidArgument, "caricature: the factor must be a finite number");
    return caricature(subject, average, Eigen::VectorXd::Constant(subject.rows(), alpha), fit);
}

Positions caricature(const Positions& subject, const Positions& average, const Eigen::VectorXd& alpha, FitVertices fit) {
    if (subject.rows() != average.rows())
        throw_error(ErrorCode::kInvalidArgument, "caricature: the subject has " + std::to_string(subject.rows()) +
                                                     " vertices, the average " + std::to_string(average.rows()));
    if (alpha.size() != subject.rows())
        throw_error(ErrorCode::kInvalidArgument, "caricature: " + std::to_string(alpha.size()) + " factors for " +
                                                     std::to_string(subject.rows()) + " vertices");
    if (!alpha.allFinite()) throw_error(ErrorCode::kInvalidArgument, "caricature: factors must be finite numbers");
    // The average goes to the subject (not the reverse) so the result stays in the subject's frame and
    // lines up with its scan and texture.
    const Eigen::Isometry3d T = fit_corresponded(average, subject, fit);
    const Positions a = transformed(T, average);
    return a + (alpha.asDiagonal() * (subject - a));
}

Eigen::VectorXd region_alphas(const std::array<double, kFaceRegionCount>& alpha_by_region) {
    Eigen::VectorXd per_landmark(48);
    for (int l = 0; l < 48; ++l) per_landmark(l) = alpha_by_region[static_cast<std::size_t>(landmark_region(l))];
    // Rows of the landmark weights sum to 1, so a vertex whose landmarks share one region gets exactly
    // that region's alpha, and the alpha blends linearly across a base triangle that spans two regions.
    return landmark_weights(4) * per_landmark;
}

}  // namespace facestation::processing
