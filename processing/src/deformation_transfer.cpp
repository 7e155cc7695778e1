// Deformation transfer: per-triangle gradients of the base's pose fitted on the target (see
// deformation_transfer.h).
#include "facestation/processing/deformation_transfer.h"

#include <Eigen/CholmodSupport>
#include <Eigen/LU>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "facestation/core/error.h"
#include "triangle_metric.h"

namespace facestation::processing {

namespace {

using SparseMatrix = Eigen::SparseMatrix<double>;

[[noreturn]] void invalid(const std::string& message) { throw_error(ErrorCode::kInvalidArgument, message); }


// [e1 e2 n] of triangle f, with n the unit normal scaled by sqrt(|e1 x e2|) (Sumner and Popovic's
// fourth vertex), so the frame scales like the triangle in every direction.
Eigen::Matrix3d frame(const Positions& V, const Triangles& F, Eigen::Index f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    const Eigen::Vector3d e1 = b - a, e2 = c - a, cr = e1.cross(e2);
    const double len = cr.norm();
    Eigen::Matrix3d M;
    M.col(0) = e1;
    M.col(1) = e2;
    M.col(2) = len > 0.0 ? Eigen::Vector3d(cr / std::sqrt(len)) : Eigen::Vector3d::Zero();
    return M;
}

}  // namespace

struct DeformationTransfer::Impl {
    Triangles F;
    std::vector<int> anchors;
    double anchor_weight = 0.0;
    double regularisation = 0.0;
    Positions base_neutral;
    Positions target_neutral;
    std::vector<Eigen::Matrix3d> base_inverse;              // per triangle: [e1 e2 n]^-1 of the base neutral (zero: sliver)
    std::vector<char> sliver;                               // per triangle: the base's is too thin to carry a gradient
    std::vector<std::array<int, 3>> across;                 // per triangle: the triangle across each edge, or -1
    std::vector<detail::TriangleMetric> target;             // per triangle: edges and weight of the target neutral
    SparseSolver kind = SparseSolver::kSimplicialLdlt;
    Eigen::SimplicialLDLT<SparseMatrix, Eigen::Lower, Eigen::AMDOrdering<int>> ldlt;
    Eigen::CholmodSupernodalLLT<SparseMatrix, Eigen::Lower> cholmod;
};

DeformationTransfer::DeformationTransfer(const Positions& base_neutral, const Positions& target_neutral, const Triangles& F,
                                         std::vector<int> anchors, const DeformationTransferOptions& options)
    : impl_(std::make_unique<Impl>()) {
    const Eigen::Index n = target_neutral.rows();
    if (base_neutral.rows() != n) invalid("deformation transfer: the neutrals differ in vertex count");
    if (F.rows() == 0 || F.minCoeff() < 0 || F.maxCoeff() >= n) invalid("deformation transfer: no triangles, or an index out of range");
    if (anchors.empty()) invalid("deformation transfer: at least one anchor vertex is needed");
    for (const int a : anchors)
        if (a < 0 || a >= n) invalid("deformation transfer: anchor " + std::to_string(a) + " is out of range");
    if (!(options.anchor_weight > 0.0)) invalid("deformation transfer: anchor_weight must be positive");
    if (!(options.sliver_shape >= 0.0 && options.sliver_shape < 1.0)) invalid("deformation transfer: sliver_shape must be in [0, 1)");
    if (options.solver == SparseSolver::kConjugateGradient) invalid("deformation transfer: the solver must be a factorisation");
    Impl& m = *impl_;
    m.F = F;
    m.anchors = std::move(anchors);
    m.anchor_weight = options.anchor_weight;
    m.base_neutral = base_neutral;
    m.target_neutral = target_neutral;
    m.kind = options.solver;
    const auto nf = static_cast<std::size_t>(F.rows());
    m.base_inverse.resize(nf);
    m.sliver.assign(nf, 0);
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
        const auto i = static_cast<std::size_t>(f);
        const Eigen::Matrix3d B = frame(base_neutral, F, f);
        // A sliver of a scanned neutral (a lid margin, a fallback) has a gradient that blows any noise up;
        // its gradient is taken from its neighbours instead (transfer()).
        const double shape = 4.0 * std::sqrt(3.0) * 0.5 * B.col(2).squaredNorm() /
                             std::max(B.col(0).squaredNorm() + B.col(1).squaredNorm() + (B.col(1) - B.col(0)).squaredNorm(), 1e-300);
        bool invertible = false;
        double det = 0.0;
        B.computeInverseAndDetWithCheck(m.base_inverse[i], det, invertible, 1e-12);
        if (!invertible || shape < options.sliver_shape) {
            m.base_inverse[i].setZero();
            m.sliver[i] = 1;
        }
    }
    // Triangles across each edge, for the slivers' borrowed gradients.
    m.across.assign(nf, {-1, -1, -1});
    {
        std::vector<std::array<int, 4>> half;  // (smaller id, larger id, triangle, corner)
        half.reserve(nf * 3);
        for (Eigen::Index f = 0; f < F.rows(); ++f)
            for (int k = 0; k < 3; ++k) {
                const int a = F(f, k), b = F(f, (k + 1) % 3);
                half.push_back({std::min(a, b), std::max(a, b), static_cast<int>(f), k});
            }
        std::sort(half.begin(), half.end());
        for (std::size_t h = 0; h + 1 < half.size(); ++h)
            if (half[h][0] == half[h + 1][0] && half[h][1] == half[h + 1][1]) {
                m.across[static_cast<std::size_t>(half[h][2])][static_cast<std::size_t>(half[h][3])] = half[h + 1][2];
                m.across[static_cast<std::size_t>(half[h + 1][2])][static_cast<std::size_t>(half[h + 1][3])] = half[h][2];
            }
    }
    m.target = detail::triangle_metrics(target_neutral, F);
    SparseMatrix A = detail::stiffness_matrix(m.target, F, n);
    for (const int a : m.anchors) A.coeffRef(a, a) += m.anchor_weight;
    // A scanned neutral can hold slivers that carry no gradient; a vertex (or a patch) held only by them
    // would leave the system singular. A hold far below every real weight keeps such a vertex where the
    // neutral has it and changes nothing else measurably.
    m.regularisation = 1e-9 * A.diagonal().mean();
    for (Eigen::Index v = 0; v < n; ++v) A.coeffRef(v, v) += m.regularisation;
    bool ok = false;
    if (m.kind == SparseSolver::kSimplicialLdlt) {
        m.ldlt.compute(A);
        ok = m.ldlt.info() == Eigen::Success;
    } else {
        m.cholmod.compute(A);
        ok = m.cholmod.info() == Eigen::Success;
    }
    if (!ok) throw_error(ErrorCode::kInternal, "deformation transfer: the target's system could not be factorised");
}

DeformationTransfer::~DeformationTransfer() = default;
DeformationTransfer::DeformationTransfer(DeformationTransfer&&) noexcept = default;
DeformationTransfer& DeformationTransfer::operator=(DeformationTransfer&&) noexcept = default;

Positions DeformationTransfer::transfer(const Positions& base_displacement, const Positions& anchor_displacement) const {
    const Impl& m = *impl_;
    const Eigen::Index n = m.target_neutral.rows();
    if (base_displacement.rows() != n) invalid("deformation transfer: the base's displacement has another vertex count");
    if (anchor_displacement.rows() != static_cast<Eigen::Index>(m.anchors.size()))
        invalid("deformation transfer: " + std::to_string(anchor_displacement.rows()) + " anchor displacements for " +
                std::to_string(m.anchors.size()) + " anchors");
    const Positions posed = m.base_neutral + base_displacement;
    const auto nf = static_cast<std::size_t>(m.F.rows());
    std::vector<Eigen::Matrix3d> Q(nf);
    std::vector<char> known(nf, 0);
    for (std::size_t i = 0; i < nf; ++i)
        if (!m.sliver[i]) {
            Q[i] = frame(posed, m.F, static_cast<Eigen::Index>(i)) * m.base_inverse[i];
            known[i] = 1;
        }
    // A sliver borrows the mean gradient of its neighbours across edges, spreading a few rings; one that
    // none reaches keeps the target's triangle as it is (the identity).
    for (int pass = 0; pass < 8; ++pass) {
        std::vector<std::size_t> newly;
        for (std::size_t i = 0; i < nf; ++i) {
            if (known[i]) continue;
            Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
            int count = 0;
            for (const int j : m.across[i])
                if (j >= 0 && known[static_cast<std::size_t>(j)] == 1) {
                    sum += Q[static_cast<std::size_t>(j)];
                    ++count;
                }
            if (count) {
                Q[i] = sum / count;
                newly.push_back(i);
            }
        }
        if (newly.empty()) break;
        for (const std::size_t i : newly) known[i] = 1;
    }
    for (std::size_t i = 0; i < nf; ++i)
        if (!known[i]) Q[i].setIdentity();
    // Right-hand side D^T W y, y_t = Q_t E_t: the base's gradient applied to the target's edges.
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n, 3);
    for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
        const auto i = static_cast<std::size_t>(f);
        const Eigen::Matrix<double, 3, 2> y = Q[i] * m.target[i].E;
        const Eigen::Matrix<double, 3, 2> wy = y * m.target[i].W;  // columns: W y for the two edges, per coordinate
        const int a = m.F(f, 0), b = m.F(f, 1), c = m.F(f, 2);
        rhs.row(a) -= (wy.col(0) + wy.col(1)).transpose();
        rhs.row(b) += wy.col(0).transpose();
        rhs.row(c) += wy.col(1).transpose();
    }
    for (std::size_t k = 0; k < m.anchors.size(); ++k) {
        const int a = m.anchors[k];
        rhs.row(a) += m.anchor_weight * (m.target_neutral.row(a) + anchor_displacement.row(static_cast<Eigen::Index>(k)));
    }
    rhs += m.regularisation * m.target_neutral;
    const Eigen::MatrixXd x = m.kind == SparseSolver::kSimplicialLdlt ? Eigen::MatrixXd(m.ldlt.solve(rhs)) : Eigen::MatrixXd(m.cholmod.solve(rhs));
    Positions out(n, 3);
    out = x;
    out -= m.target_neutral;
    return out;
}

}  // namespace facestation::processing
