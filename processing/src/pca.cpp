// PCA by the thin SVD of the centred sample matrix (pca.h). The samples are few (tens to hundreds of
// faces) and long (29k geometry values), so the SVD of the N x N Gram matrix would do too; Eigen's
// BDCSVD on N x dim is fast enough at these sizes (well under a second for 700 faces) and needs no care.
#include "facestation/processing/pca.h"

#include <Eigen/SVD>
#include <string>

#include "facestation/core/error.h"

namespace facestation::processing {

Eigen::VectorXd PcaSpace::project(const Eigen::VectorXd& x) const { return basis.transpose() * (x - mean); }

Eigen::VectorXd PcaSpace::reconstruct(const Eigen::VectorXd& coefficients) const {
    const Eigen::Index k = std::min<Eigen::Index>(coefficients.size(), basis.cols());
    return mean + basis.leftCols(k) * coefficients.head(k);
}

PcaSpace fit_pca(const Eigen::MatrixXd& samples, int max_modes) {
    const Eigen::Index n = samples.rows();
    if (n < 2) throw_error(ErrorCode::kInvalidArgument, "PCA needs at least two samples, got " + std::to_string(n));
    if (max_modes > n - 1)
        throw_error(ErrorCode::kInvalidArgument, "PCA: " + std::to_string(max_modes) + " modes requested from " + std::to_string(n) +
                                                     " samples (at most " + std::to_string(n - 1) + ")");
    PcaSpace pca;
    pca.mean = samples.colwise().mean().transpose();
    const Eigen::MatrixXd centred = samples.rowwise() - pca.mean.transpose();
    // Work on the transpose (dim x N) so that U holds the basis directly.
    const Eigen::BDCSVD<Eigen::MatrixXd> svd(centred.transpose(), Eigen::ComputeThinU);
    const Eigen::VectorXd s = svd.singularValues();
    const double total = s.squaredNorm();
    Eigen::Index k = max_modes > 0 ? max_modes : n - 1;
    k = std::min<Eigen::Index>(k, s.size());
    while (k > 0 && total > 0 && s(k - 1) * s(k - 1) < 1e-10 * total) --k;
    pca.basis = svd.matrixU().leftCols(k);
    pca.stddev = s.head(k) / std::sqrt(static_cast<double>(n - 1));
    pca.variance_explained = total > 0 ? Eigen::VectorXd(s.head(k).array().square() / total) : Eigen::VectorXd::Zero(k);
    return pca;
}

}  // namespace facestation::processing
