// Optimal-step non-rigid ICP of the corresponded neutral onto a raw expression scan (see nonrigid_refinement.h).
//
// Unknowns: X, 4n x 3, vertex i's affine transform as a 4 x 3 block (x_i = [p_i 1] X_i, p_i the neutral
// vertex centred and scaled). Energy per level (Amberg et al. 2007, eq. 4-7):
//   sum_i w_i |[p_i 1] X_i - u_i|^2 + alpha sum_edges |G (X_i - X_j)|^2 + beta sum_landmarks |[p_l 1] X_l - L_l|^2
// with G = diag(1, 1, 1, gamma). The normal equations are one 4n x 4n SPD matrix for the three
// columns of X. Point-to-plane distance: the target u_i is the current position moved along the scan
// normal onto the tangent plane at its closest point, so each solve is a proximal step of the
// point-to-plane energy and the three columns keep one matrix (the 12n x 12n coupled system of an exact
// point-to-plane term would cost ~27x the factorisation for the same fixed point).
#include "facestation/processing/nonrigid_refinement.h"

#include <Eigen/CholmodSupport>
#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCholesky>
#include <chrono>
#include <cmath>

#include "facestation/core/error.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/rigid_alignment.h"

namespace facestation::processing {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kScaleMm = 100.0;  // coordinates are (v - centroid) / kScaleMm inside the solve

using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

void require_positive(double value, const char* name) {
    if (!(value > 0.0) || !std::isfinite(value))
        throw_error(ErrorCode::kInvalidArgument, std::string("nonrigid refinement: ") + name + " must be positive and finite");
}

// The lower triangle of the 4n x 4n matrix with dense 4 x 4 diagonal blocks (data and landmark terms)
// and the diagonal of each edge's off-diagonal block (G is diagonal). Built once; each solve only
// rewrites the values, so the symbolic analysis is done once per refinement.
struct Pattern {
    SparseMatrix A;
    std::vector<int> diag_index;  // n x 10: value index of block (i, i) entry (r >= c), row-major lower
    std::vector<int> off_index;   // E x 4: value index of entry (4i + k, 4j + k), i > j
    std::vector<int> self_index;  // n x 4: value index of entry (4i + k, 4i + k), inside diag_index
};

Pattern build_pattern(Eigen::Index n, const Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor>& E) {
    std::vector<Eigen::Triplet<double>> t;
    t.reserve(static_cast<std::size_t>(n * 10 + E.rows() * 4));
    for (Eigen::Index i = 0; i < n; ++i)
        for (int r = 0; r < 4; ++r)
            for (int c = 0; c <= r; ++c) t.emplace_back(static_cast<int>(4 * i + r), static_cast<int>(4 * i + c), 1.0);
    for (Eigen::Index e = 0; e < E.rows(); ++e) {
        const int a = std::max(E(e, 0), E(e, 1)), b = std::min(E(e, 0), E(e, 1));
        for (int k = 0; k < 4; ++k) t.emplace_back(4 * a + k, 4 * b + k, 1.0);
    }
    Pattern p;
    p.A.resize(4 * n, 4 * n);
    p.A.setFromTriplets(t.begin(), t.end());
    p.A.makeCompressed();
    const auto index_of = [&](int row, int col) {
        const int* begin = p.A.innerIndexPtr() + p.A.outerIndexPtr()[col];
        const int* end = p.A.innerIndexPtr() + p.A.outerIndexPtr()[col + 1];
        return static_cast<int>(std::lower_bound(begin, end, row) - p.A.innerIndexPtr());
    };
    p.diag_index.resize(static_cast<std::size_t>(n * 10));
    p.self_index.resize(static_cast<std::size_t>(n * 4));
    for (Eigen::Index i = 0; i < n; ++i) {
        int k = 0;
        for (int r = 0; r < 4; ++r)
            for (int c = 0; c <= r; ++c) {
                p.diag_index[static_cast<std::size_t>(i * 10 + k++)] = index_of(static_cast<int>(4 * i + r), static_cast<int>(4 * i + c));
                if (r == c) p.self_index[static_cast<std::size_t>(i * 4 + r)] = p.diag_index[static_cast<std::size_t>(i * 10 + k - 1)];
            }
    }
    p.off_index.resize(static_cast<std::size_t>(E.rows() * 4));
    for (Eigen::Index e = 0; e < E.rows(); ++e) {
        const int a = std::max(E(e, 0), E(e, 1)), b = std::min(E(e, 0), E(e, 1));
        for (int k = 0; k < 4; ++k) p.off_index[static_cast<std::size_t>(e * 4 + k)] = index_of(4 * a + k, 4 * b + k);
    }
    return p;
}

// Factorises and solves with the chosen backend; the symbolic analysis happens on the first call.
class Solver {
public:
    Solver(SparseSolver kind, double tolerance) : kind_(kind), options_tolerance_(tolerance) {}
    void factorise(const SparseMatrix& A) {
        if (kind_ == SparseSolver::kConjugateGradient) {
            cg_.setTolerance(options_tolerance_);
            cg_.setMaxIterations(400);
            cg_.compute(A);
            ok_ = cg_.info() == Eigen::Success;
        } else if (kind_ == SparseSolver::kSimplicialLdlt) {
            if (!analysed_) ldlt_.analyzePattern(A);
            ldlt_.factorize(A);
            ok_ = ldlt_.info() == Eigen::Success;
        } else {
            if (!analysed_) cholmod_.analyzePattern(A);
            cholmod_.factorize(A);
            ok_ = cholmod_.info() == Eigen::Success;
        }
        analysed_ = true;
        if (!ok_) throw_error(ErrorCode::kInternal, "nonrigid refinement: the normal equations are not positive definite");
    }
    Eigen::MatrixXd solve(const Eigen::MatrixXd& B, const Eigen::MatrixXd& guess) {
        if (kind_ == SparseSolver::kConjugateGradient) {
            Eigen::MatrixXd X(B.rows(), B.cols());
            for (Eigen::Index c = 0; c < B.cols(); ++c) {
                X.col(c) = cg_.solveWithGuess(B.col(c), guess.col(c));
                iterations_ += static_cast<int>(cg_.iterations());
            }
            return X;
        }
        return kind_ == SparseSolver::kSimplicialLdlt ? Eigen::MatrixXd(ldlt_.solve(B)) : Eigen::MatrixXd(cholmod_.solve(B));
    }

private:
    SparseSolver kind_;
    double options_tolerance_;
    bool analysed_ = false, ok_ = false;
    Eigen::SimplicialLDLT<SparseMatrix, Eigen::Lower, Eigen::AMDOrdering<int>> ldlt_;
    Eigen::CholmodSupernodalLLT<SparseMatrix, Eigen::Lower> cholmod_;
    Eigen::ConjugateGradient<SparseMatrix, Eigen::Lower, Eigen::DiagonalPreconditioner<double>> cg_;

public:
    int iterations_ = 0;  // conjugate-gradient iterations, summed
};

}  // namespace

std::string_view refine_method_name(RefineMethod method) {
    switch (method) {
        case RefineMethod::kNone: return "none";
        case RefineMethod::kNicp: return "nicp";
        case RefineMethod::kFlow: return "flow";
        case RefineMethod::kBoth: return "both";
    }
    return "none";
}

std::optional<RefineMethod> parse_refine_method(std::string_view name) {
    for (const auto m : {RefineMethod::kNone, RefineMethod::kNicp, RefineMethod::kFlow, RefineMethod::kBoth})
        if (refine_method_name(m) == name) return m;
    return std::nullopt;
}

void validate_nonrigid_options(const NonrigidOptions& o) {
    if (o.stiffness.empty()) throw_error(ErrorCode::kInvalidArgument, "nonrigid refinement: the stiffness schedule is empty");
    for (std::size_t k = 0; k < o.stiffness.size(); ++k) {
        require_positive(o.stiffness[k], "every stiffness");
        if (k > 0 && o.stiffness[k] > o.stiffness[k - 1])
            throw_error(ErrorCode::kInvalidArgument, "nonrigid refinement: the stiffness schedule must not increase (stiff to loose)");
    }
    if (o.iterations_per_level < 1 || o.iterations_per_level > 100)
        throw_error(ErrorCode::kInvalidArgument, "nonrigid refinement: iterations_per_level must be 1..100");
    require_positive(o.gamma, "gamma");
    if (!(o.landmark_weight >= 0.0) || !std::isfinite(o.landmark_weight))
        throw_error(ErrorCode::kInvalidArgument, "nonrigid refinement: landmark_weight must be >= 0 and finite");
    require_positive(o.max_distance_mm, "max_distance_mm");
    require_positive(o.robust_scale_mm, "robust_scale_mm");
    if (!(o.prior_weight >= 0.0) || !std::isfinite(o.prior_weight))
        throw_error(ErrorCode::kInvalidArgument, "nonrigid refinement: prior_weight must be >= 0 and finite");
    if (!(o.cg_tolerance > 0.0 && o.cg_tolerance < 1.0))
        throw_error(ErrorCode::kInvalidArgument, "nonrigid refinement: cg_tolerance must be in (0, 1)");
    if (!(o.max_normal_angle_deg > 0.0 && o.max_normal_angle_deg <= 180.0))
        throw_error(ErrorCode::kInvalidArgument, "nonrigid refinement: max_normal_angle_deg must be in (0, 180]");
}

NonrigidResult refine_nonrigid(const Positions& neutral_V, const Triangles& F, const CorrespondenceResult& bare,
                               const SurfaceQuery& scan, const NonrigidOptions& options) {
    const auto t_start = Clock::now();
    validate_nonrigid_options(options);
    const Eigen::Index n = neutral_V.rows();
    const Positions& B0 = bare.mesh.V;
    if (n < BaseFace::kLandmarkCount || B0.rows() != n || static_cast<Eigen::Index>(bare.fallback.size()) != n)
        throw_error(ErrorCode::kInvalidArgument, "nonrigid refinement: the neutral has " + std::to_string(n) + " vertices, the bare result " +
                                                     std::to_string(B0.rows()) + " (and " + std::to_string(bare.fallback.size()) +
                                                     " fallback flags); they must match and hold the 48 landmarks");
    if (F.rows() == 0 || F.minCoeff() < 0 || F.maxCoeff() >= n)
        throw_error(ErrorCode::kInvalidArgument, "nonrigid refinement: the triangles do not index the template's vertices");
    if (!neutral_V.allFinite() || !B0.allFinite())
        throw_error(ErrorCode::kInvalidArgument, "nonrigid refinement: a vertex position is not finite");

    // Centre and scale (the affine transforms' translation part must be comparable with the linear part).
    const Eigen::RowVector3d centre = neutral_V.colwise().mean();
    Eigen::MatrixXd P(n, 4);  // [p_i 1]
    P.leftCols<3>() = (neutral_V.rowwise() - centre) / kScaleMm;
    P.col(3).setOnes();

    // Start: the rigid motion neutral -> bare expression over the vertices the bare method placed.
    std::vector<Eigen::Index> placed;
    for (Eigen::Index i = 0; i < n; ++i)
        if (!bare.fallback[static_cast<std::size_t>(i)]) placed.push_back(i);
    if (placed.size() < 3) throw_error(ErrorCode::kInvalidArgument, "nonrigid refinement: the bare result placed fewer than 3 vertices");
    Positions from(static_cast<Eigen::Index>(placed.size()), 3), to(static_cast<Eigen::Index>(placed.size()), 3);
    for (std::size_t k = 0; k < placed.size(); ++k) {
        from.row(static_cast<Eigen::Index>(k)) = neutral_V.row(placed[k]);
        to.row(static_cast<Eigen::Index>(k)) = B0.row(placed[k]);
    }
    const Eigen::Isometry3d rigid = rigid_fit(from, to);
    const Eigen::Matrix3d R = rigid.linear();
    const Eigen::Vector3d t = (R * centre.transpose() + rigid.translation() - centre.transpose()) / kScaleMm;
    Eigen::MatrixXd X(4 * n, 3);
    for (Eigen::Index i = 0; i < n; ++i) {
        X.block<3, 3>(4 * i, 0) = R.transpose();
        X.row(4 * i + 3) = t.transpose();
    }
    const auto deformed = [&](const Eigen::MatrixXd& Xs) {
        Positions x(n, 3);
        for (Eigen::Index i = 0; i < n; ++i) x.row(i) = P.row(i) * Xs.block<4, 3>(4 * i, 0);
        return x;  // normalised
    };
    // Landmark targets: the bare result's first 48 vertices (normalised, expression frame).
    const Positions L = (B0.topRows(BaseFace::kLandmarkCount).rowwise() - centre) / kScaleMm;

    const auto E = unique_edges(F);
    Pattern pattern = build_pattern(n, E);
    Solver solver(options.solver, options.cg_tolerance);
    const double g2[4] = {1.0, 1.0, 1.0, options.gamma * options.gamma};
    const double min_cos = std::cos(options.max_normal_angle_deg * kPi / 180.0);

    // The scan's winding relative to the template's (as correspond() learns it at level 0).
    double orientation = 1.0;
    {
        const Positions N = vertex_normals(neutral_V, F);
        double agreement = 0.0;
        for (std::size_t k = 0; k < placed.size(); k += 7) {
            const auto cp = scan.closest_point(B0.row(placed[k]).transpose(), options.max_distance_mm);
            if (cp) agreement += cp->normal.dot(R * N.row(placed[k]).transpose());
        }
        orientation = agreement >= 0.0 ? 1.0 : -1.0;
    }

    // Point-to-plane targets and robust weights at the current deformation.
    Eigen::VectorXd w(n);
    Positions U(n, 3);
    const auto find_targets = [&](const Positions& x) {
        const Positions mm = (x * kScaleMm).rowwise() + centre;
        const Positions N = vertex_normals(mm, F);
        for (Eigen::Index i = 0; i < n; ++i) {
            w(i) = 0.0;
            U.row(i) = x.row(i);
            if (bare.fallback[static_cast<std::size_t>(i)]) continue;
            const Eigen::Vector3d p = mm.row(i).transpose();
            const auto cp = scan.closest_point(p, options.max_distance_mm);
            if (!cp) continue;
            const Eigen::Vector3d sn = orientation * cp->normal;
            if (sn.dot(N.row(i).transpose()) < min_cos) continue;
            const Eigen::Vector3d off = p - cp->point;
            const double d = off.norm();
            // A closest point on the scan's border (its offset not along the scan normal): no data there.
            if (d > 0.25 && std::abs(off.dot(sn)) < 0.9 * d) continue;
            const double dn = (cp->point - p).dot(sn);  // signed point-to-plane distance
            w(i) = 1.0 / (1.0 + (d / options.robust_scale_mm) * (d / options.robust_scale_mm));
            U.row(i) = x.row(i) + (dn / kScaleMm) * sn.transpose();
        }
        if (options.prior_weight > 0.0) {
            const double bw = options.prior_weight;
            for (Eigen::Index i = 0; i < n; ++i) {
                if (bare.fallback[static_cast<std::size_t>(i)]) continue;
                const Eigen::RowVector3d b = (B0.row(i) - centre) / kScaleMm;
                U.row(i) = (w(i) * U.row(i) + bw * b) / (w(i) + bw);
                w(i) += bw;
            }
        }
    };

    NonrigidResult result;
    Positions x = deformed(X);
    const double alpha0 = options.stiffness.front();
    for (const double alpha : options.stiffness) {
        const double beta = options.landmark_decay ? options.landmark_weight * alpha / alpha0 : options.landmark_weight;
        for (int it = 0; it < options.iterations_per_level; ++it) {
            find_targets(x);
            double* values = pattern.A.valuePtr();
            std::fill(values, values + pattern.A.nonZeros(), 0.0);
            Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(4 * n, 3);
            // Stiffness: kron(graph Laplacian, G^2).
            for (Eigen::Index e = 0; e < E.rows(); ++e)
                for (int k = 0; k < 4; ++k) {
                    values[pattern.off_index[static_cast<std::size_t>(e * 4 + k)]] -= alpha * g2[k];
                    values[pattern.self_index[static_cast<std::size_t>(E(e, 0) * 4 + k)]] += alpha * g2[k];
                    values[pattern.self_index[static_cast<std::size_t>(E(e, 1) * 4 + k)]] += alpha * g2[k];
                }
            // Data and landmark terms: weight x [p 1]^T [p 1] on the diagonal block.
            for (Eigen::Index i = 0; i < n; ++i) {
                double wi = w(i);
                Eigen::RowVector3d target = wi * U.row(i);
                if (i < BaseFace::kLandmarkCount) {
                    wi += beta;
                    target += beta * L.row(i);
                }
                if (wi == 0.0) continue;
                int k = 0;
                for (int r = 0; r < 4; ++r)
                    for (int c = 0; c <= r; ++c) values[pattern.diag_index[static_cast<std::size_t>(i * 10 + k++)]] += wi * P(i, r) * P(i, c);
                for (int r = 0; r < 4; ++r) rhs.row(4 * i + r) += P(i, r) * target;
            }
            const auto t_f = Clock::now();
            solver.factorise(pattern.A);
            X = solver.solve(rhs, X);
            result.factorise_ms += ms_since(t_f);
            x = deformed(X);
            ++result.iterations;
        }
        ++result.levels;
    }

    // Residuals of the last solve.
    {
        std::vector<double> data, lm;
        for (Eigen::Index i = 0; i < n; ++i)
            if (w(i) > 0.0) data.push_back((x.row(i) - U.row(i)).norm() * kScaleMm);
        for (int l = 0; l < BaseFace::kLandmarkCount; ++l) lm.push_back((x.row(l) - L.row(l)).norm() * kScaleMm);
        result.data_mm = summarise(std::move(data));
        result.landmark_mm = summarise(std::move(lm));
    }

    // Back to mm; onto the scan; vertices with no scan under them keep the bare position.
    result.V = (x * kScaleMm).rowwise() + centre;
    const Positions N = vertex_normals(result.V, F);
    result.kept.assign(static_cast<std::size_t>(n), 0);
    std::vector<double> moved;
    moved.reserve(static_cast<std::size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) {
        bool keep = bare.fallback[static_cast<std::size_t>(i)] != 0;
        if (!keep) {
            const Eigen::Vector3d p = result.V.row(i).transpose();
            const auto cp = scan.closest_point(p, options.max_distance_mm);
            keep = !cp || orientation * cp->normal.dot(N.row(i).transpose()) < min_cos;
            if (!keep) {
                const Eigen::Vector3d off = p - cp->point;
                const double d = off.norm();
                keep = d > 0.25 && std::abs(off.dot(orientation * cp->normal)) < 0.9 * d;
                if (!keep && options.snap_to_scan) result.V.row(i) = cp->point.transpose();
            }
        }
        if (keep) {
            result.V.row(i) = B0.row(i);
            result.kept[static_cast<std::size_t>(i)] = 1;
            ++result.kept_count;
        }
        moved.push_back((result.V.row(i) - B0.row(i)).norm());
    }
    result.moved_mm = summarise(std::move(moved));
    result.total_ms = ms_since(t_start);
    return result;
}

}  // namespace facestation::processing
