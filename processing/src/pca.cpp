// PCA through the N x N Gram matrix of the centred samples (pca.h): the samples are few (tens to
// hundreds of faces) and long (29k geometry values), so the eigenvectors of X X^T (Eigen's
// self-adjoint solver) give the basis as X^T v / sqrt(lambda) in a tenth of the time of a thin SVD of X
// (measured 0.67 s for 70 faces with BDCSVD), which the cross-validated training runs a dozen times.
#include "facestation/processing/pca.h"

#include <Eigen/Eigenvalues>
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
    Eigen::MatrixXd gram = Eigen::MatrixXd::Zero(n, n);
    gram.selfadjointView<Eigen::Lower>().rankUpdate(centred);
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(gram.selfadjointView<Eigen::Lower>());
    // Eigenvalues come in increasing order; s = singular values of the centred samples, decreasing.
    const Eigen::VectorXd lambda = eig.eigenvalues().reverse().cwiseMax(0.0);
    const Eigen::MatrixXd V = eig.eigenvectors().rowwise().reverse();
    const double total = lambda.sum();
    Eigen::Index k = max_modes > 0 ? max_modes : n - 1;
    k = std::min<Eigen::Index>(k, lambda.size());
    while (k > 0 && total > 0 && lambda(k - 1) < 1e-10 * total) --k;
    const Eigen::VectorXd s = lambda.head(k).cwiseSqrt();
    pca.basis = centred.transpose() * V.leftCols(k);
    for (Eigen::Index j = 0; j < k; ++j) pca.basis.col(j) /= s(j);
    pca.stddev = s / std::sqrt(static_cast<double>(n - 1));
    pca.variance_explained = total > 0 ? Eigen::VectorXd(lambda.head(k) / total) : Eigen::VectorXd::Zero(k);
    return pca;
}

}  // namespace facestation::processing
