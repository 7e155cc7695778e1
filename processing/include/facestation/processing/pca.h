// Principal component analysis of a set of sample vectors (Eigen's SVD), as the reconstruction model
// uses it for its geometry and texture spaces: the mean, an orthonormal basis ordered by variance, each
// mode's standard deviation and the fraction of the total variance it explains (the paper's photo
// references).
#pragma once

#include <Eigen/Core>

namespace facestation::processing {

struct PcaSpace {
    Eigen::VectorXd mean;               // dim
    Eigen::MatrixXd basis;              // dim x k, orthonormal columns, decreasing variance
    Eigen::VectorXd stddev;             // k, standard deviation of the samples along each mode
    Eigen::VectorXd variance_explained; // k, fraction of the samples' total variance per mode

    int modes() const { return static_cast<int>(basis.cols()); }
    int dimension() const { return static_cast<int>(mean.size()); }
    // Coefficients of x (dim) in the space: basis^T (x - mean).
    Eigen::VectorXd project(const Eigen::VectorXd& x) const;
    // mean + basis * coefficients (coefficients may be shorter than k: the first modes).
    Eigen::VectorXd reconstruct(const Eigen::VectorXd& coefficients) const;
};

// PCA of the rows of `samples` (N x dim). Keeps at most `max_modes` modes (<= 0: all N - 1) and no
// mode whose variance is below 1e-10 of the total. Throws Error(kInvalidArgument) for fewer than two
// samples or more modes requested than N - 1 (a model needs more faces than modes).
PcaSpace fit_pca(const Eigen::MatrixXd& samples, int max_modes = 0);

}  // namespace facestation::processing
