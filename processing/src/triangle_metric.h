// Private to processing: the piecewise-linear gradient energy of a triangle mesh, shared by the
// displacement fill and deformation transfer. For triangle t with edges E_t = [e1 e2] (3 x 2) and a
// per-vertex field x, the energy area_t |(X_t - Y_t) E_t^+|^2 of edge values X_t against targets Y_t
// has the 2 x 2 weight W_t = area_t (E_t^T E_t)^-1; summed over triangles, D^T W D is the cotangent
// Laplacian (the finite-element stiffness matrix), which reproduces linear fields exactly.
#pragma once

#include <Eigen/SparseCore>
#include <vector>

#include "facestation/core/mesh.h"

namespace facestation::processing::detail {

struct TriangleMetric {
    Eigen::Matrix<double, 3, 2> E;  // the edges from corner 0: (v1 - v0, v2 - v0)
    Eigen::Matrix2d W;              // area (E^T E)^-1; zero for a degenerate triangle
};

inline std::vector<TriangleMetric> triangle_metrics(const Positions& V, const Triangles& F) {
    std::vector<TriangleMetric> out(static_cast<std::size_t>(F.rows()));
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
        auto& m = out[static_cast<std::size_t>(f)];
        const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
        m.E.col(0) = b - a;
        m.E.col(1) = c - a;
        const Eigen::Matrix2d G = m.E.transpose() * m.E;
        const double area = 0.5 * m.E.col(0).cross(m.E.col(1)).norm();
        // Relative test: a sliver whose Gram determinant vanishes against its edge lengths carries no gradient.
        m.W = G.determinant() > 1e-10 * G.trace() * G.trace() ? Eigen::Matrix2d(area * G.inverse()) : Eigen::Matrix2d::Zero();
    }
    return out;
}

// D^T W D over every triangle: #V x #V, symmetric positive semi-definite (constants in its null space).
inline Eigen::SparseMatrix<double> stiffness_matrix(const std::vector<TriangleMetric>& metrics, const Triangles& F, Eigen::Index n) {
    static constexpr double d[2][3] = {{-1, 1, 0}, {-1, 0, 1}};  // edge values from corner values
    std::vector<Eigen::Triplet<double>> t;
    t.reserve(metrics.size() * 9);
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
        const Eigen::Matrix2d& W = metrics[static_cast<std::size_t>(f)].W;
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b) {
                double s = 0.0;
                for (int p = 0; p < 2; ++p)
                    for (int q = 0; q < 2; ++q) s += d[p][a] * W(p, q) * d[q][b];
                if (s != 0.0) t.emplace_back(F(f, a), F(f, b), s);
            }
    }
    Eigen::SparseMatrix<double> K(n, n);
    K.setFromTriplets(t.begin(), t.end());
    return K;
}

}  // namespace facestation::processing::detail
