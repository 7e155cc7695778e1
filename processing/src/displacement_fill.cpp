// Per-vertex reliability of a displacement matrix and the confidence-weighted Laplacian fill (see
// displacement_fill.h).
#include "facestation/processing/displacement_fill.h"

#include <Eigen/SparseCholesky>
#include <algorithm>
#include <iterator>
#include <cmath>
#include <mutex>
#include <string>

#include "facestation/core/error.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/correspondence.h"
#include "facestation/processing/face_regions.h"
#include "facestation/processing/subdivision.h"
#include "triangle_metric.h"

namespace facestation::processing {

namespace {

constexpr double kPi = 3.14159265358979323846;

[[noreturn]] void invalid(const std::string& message) { throw_error(ErrorCode::kInvalidArgument, message); }

// One-ring neighbours of every vertex, compressed (neighbours of v: ids[start[v] .. start[v + 1])).
struct Adjacency {
    std::vector<int> start, ids;
};

Adjacency adjacency(const Triangles& F, Eigen::Index n) {
    const auto E = unique_edges(F);
    Adjacency a;
    a.start.assign(static_cast<std::size_t>(n) + 1, 0);
    for (Eigen::Index e = 0; e < E.rows(); ++e) {
        ++a.start[static_cast<std::size_t>(E(e, 0)) + 1];
        ++a.start[static_cast<std::size_t>(E(e, 1)) + 1];
    }
    for (std::size_t v = 0; v < static_cast<std::size_t>(n); ++v) a.start[v + 1] += a.start[v];
    a.ids.resize(static_cast<std::size_t>(a.start.back()));
    std::vector<int> fill(a.start.begin(), a.start.end() - 1);
    for (Eigen::Index e = 0; e < E.rows(); ++e) {
        a.ids[static_cast<std::size_t>(fill[static_cast<std::size_t>(E(e, 0))]++)] = E(e, 1);
        a.ids[static_cast<std::size_t>(fill[static_cast<std::size_t>(E(e, 1))]++)] = E(e, 0);
    }
    return a;
}

// The level-4 Loop stencil of the corresponded mesh (9,648 x 2,456): the position the last subdivision
// gives each vertex from the level-3 mesh, before projection.
const Eigen::SparseMatrix<double, Eigen::RowMajor>& last_loop_stencil() {
    static const Eigen::SparseMatrix<double, Eigen::RowMajor> S =
        subdivision_stencil(corresponded_triangles(3), kTableOne[3].vertices, SubdivisionScheme::kLoop).S;
    return S;
}

void mark(VertexReliability& r, Eigen::Index v, UnreliableReason why, double confidence) {
    r.reasons[static_cast<std::size_t>(v)] |= static_cast<std::uint8_t>(why);
    r.confidence(v) = std::min(r.confidence(v), confidence);
}

// Hole and grazing tests of one scan's corresponded vertices.
void scan_tests(const Triangles& F, const ScanEvidence& s, const ReliabilityOptions& o, VertexReliability& r) {
    const Eigen::Index n = r.confidence.size();
    if (s.fallback) {
        if (s.fallback->size() != static_cast<std::size_t>(n)) invalid("reliability: fallback flags for another mesh size");
        for (Eigen::Index v = 0; v < n; ++v)
            if ((*s.fallback)[static_cast<std::size_t>(v)]) mark(r, v, UnreliableReason::kFallback, 0.0);
    }
    if (!s.V || !s.scan) return;
    if (s.V->rows() != n) invalid("reliability: a corresponded mesh of another size");
    const Positions N = vertex_normals(*s.V, F);
    const double min_cos = std::cos(o.grazing_angle_deg * kPi / 180.0);
    // The scan may wind either way round; its majority agreement with the mesh's normals says which.
    std::vector<std::optional<SurfacePoint>> hits(static_cast<std::size_t>(n));
    double agreement = 0.0;
    for (Eigen::Index v = 0; v < n; ++v) {
        auto& h = hits[static_cast<std::size_t>(v)];
        h = s.scan->closest_point(s.V->row(v).transpose(), 4.0 * o.hole_distance_mm + 1.0);
        if (h) agreement += h->normal.dot(N.row(v).transpose());
    }
    const double orientation = agreement >= 0.0 ? 1.0 : -1.0;
    for (Eigen::Index v = 0; v < n; ++v) {
        const auto& h = hits[static_cast<std::size_t>(v)];
        if (!h || h->t > o.hole_distance_mm) {
            mark(r, v, UnreliableReason::kHole, 0.0);
            continue;
        }
        if (N.row(v).squaredNorm() > 0.5 && orientation * h->normal.dot(N.row(v).transpose()) < min_cos)
            mark(r, v, UnreliableReason::kGrazing, 0.0);
    }
}

void validate(const ReliabilityOptions& o) {
    if (!(o.hole_distance_mm > 0.0)) invalid("reliability: hole_distance_mm must be positive");
    if (!(o.grazing_angle_deg > 0.0 && o.grazing_angle_deg <= 90.0)) invalid("reliability: grazing_angle_deg must be in (0, 90]");
    if (!(o.neighbour_jump_mm > 0.0) || !(o.subdivision_jump_mm > 0.0) || !(o.relative_jump >= 0.0))
        invalid("reliability: the jump thresholds must be positive");
    if (!(o.landmark_confidence >= 0.0 && o.landmark_confidence <= 1.0) || !(o.near_confidence >= 0.0 && o.near_confidence <= 1.0))
        invalid("reliability: confidences must be in [0, 1]");
    if (o.grow_rings < 0) invalid("reliability: grow_rings must not be negative");
}

void count(VertexReliability& r) {
    r.untrusted = r.partly = 0;
    r.per_reason.fill(0);
    for (Eigen::Index v = 0; v < r.confidence.size(); ++v) {
        r.untrusted += r.confidence(v) <= 0.0 ? 1 : 0;
        r.partly += r.confidence(v) > 0.0 && r.confidence(v) < 1.0 ? 1 : 0;
        for (int b = 0; b < kUnreliableReasonCount; ++b) r.per_reason[static_cast<std::size_t>(b)] += (r.reasons[static_cast<std::size_t>(v)] >> b) & 1;
    }
}

// Vertices within `rings` of an untrusted one become at most `confidence` (kNearUnreliable).
void grow(const Adjacency& a, int rings, double confidence, VertexReliability& r) {
    const Eigen::Index n = r.confidence.size();
    std::vector<char> front(static_cast<std::size_t>(n), 0);
    for (Eigen::Index v = 0; v < n; ++v) front[static_cast<std::size_t>(v)] = r.confidence(v) <= 0.0;
    for (int ring = 0; ring < rings; ++ring) {
        std::vector<char> next(static_cast<std::size_t>(n), 0);
        for (Eigen::Index v = 0; v < n; ++v) {
            if (!front[static_cast<std::size_t>(v)]) continue;
            for (int k = a.start[static_cast<std::size_t>(v)]; k < a.start[static_cast<std::size_t>(v) + 1]; ++k) {
                const int u = a.ids[static_cast<std::size_t>(k)];
                if (r.confidence(u) > confidence) {
                    mark(r, u, UnreliableReason::kNearUnreliable, confidence);
                    next[static_cast<std::size_t>(u)] = 1;
                }
            }
        }
        front = std::move(next);
    }
}

}  // namespace

VertexReliability vertex_reliability(const Triangles& F, const Positions& displacement, const ScanEvidence& neutral,
                                     const ScanEvidence& expression, const ReliabilityOptions& options) {
    validate(options);
    const Eigen::Index n = displacement.rows();
    if (F.size() > 0 && (F.minCoeff() < 0 || F.maxCoeff() >= n)) invalid("reliability: a triangle index is out of range");
    VertexReliability r;
    r.confidence = Eigen::VectorXd::Ones(n);
    r.reasons.assign(static_cast<std::size_t>(n), 0);
    scan_tests(F, neutral, options, r);
    scan_tests(F, expression, options, r);

    const Adjacency a = adjacency(F, n);
    // On the two boundary loops (the outline, the lips' edge) the neighbours lie on one side: their mean
    // is not a second difference there, and a lip corner that truly moves 12 mm would look like a jump.
    // The subdivision test (boundary rule along the loop) still covers them.
    std::vector<char> boundary(static_cast<std::size_t>(n), 0);
    const auto B = boundary_edges(F);
    for (Eigen::Index e = 0; e < B.rows(); ++e) boundary[static_cast<std::size_t>(B(e, 0))] = boundary[static_cast<std::size_t>(B(e, 1))] = 1;
    for (Eigen::Index v = 0; v < n; ++v) {
        if (boundary[static_cast<std::size_t>(v)]) continue;
        const int begin = a.start[static_cast<std::size_t>(v)], end = a.start[static_cast<std::size_t>(v) + 1];
        if (end == begin) continue;
        Eigen::RowVector3d mean = Eigen::RowVector3d::Zero();
        for (int k = begin; k < end; ++k) mean += displacement.row(a.ids[static_cast<std::size_t>(k)]);
        mean /= static_cast<double>(end - begin);
        if ((displacement.row(v) - mean).norm() > options.neighbour_jump_mm + options.relative_jump * displacement.row(v).norm())
            mark(r, v, UnreliableReason::kNeighbourJump, 0.0);
    }
    if (n == kTableOne[4].vertices && F.rows() == kTableOne[4].triangles) {
        // The displacement the last Loop step would give each vertex from the level-3 vertices' own: a
        // vertex far from it was projected somewhere its coarse neighbourhood did not go.
        const auto& S = last_loop_stencil();
        const Positions predicted = S * displacement.topRows(kTableOne[3].vertices);
        for (Eigen::Index v = 0; v < n; ++v)
            if ((displacement.row(v) - predicted.row(v)).norm() > options.subdivision_jump_mm + options.relative_jump * displacement.row(v).norm())
                mark(r, v, UnreliableReason::kSubdivisionJump, 0.0);
    }
    for (Eigen::Index v = 0; v < std::min<Eigen::Index>(n, BaseFace::kLandmarkCount); ++v)
        mark(r, v, UnreliableReason::kLandmark, options.landmark_confidence);
    grow(a, options.grow_rings, options.near_confidence, r);
    count(r);
    return r;
}

namespace {

// One fill: every vertex with confidence < 1 solved from its neighbours and, in proportion to its
// confidence, its own raw row; trusted vertices are the boundary. The energy is the displacement's
// gradient over the neutral's triangles (the cotangent stiffness K): unlike unit edge weights it
// reproduces a linear field exactly on an irregular mesh, so the thin triangles at the lid margins are
// not tipped over by an uneven pull.
Positions fill_once(const Eigen::SparseMatrix<double>& K, const Positions& D, const Eigen::VectorXd& c, double data_weight) {
    const Eigen::Index n = D.rows();
    std::vector<int> local(static_cast<std::size_t>(n), -1);
    std::vector<int> unknown;
    for (Eigen::Index v = 0; v < n; ++v)
        if (c(v) < 1.0) {
            local[static_cast<std::size_t>(v)] = static_cast<int>(unknown.size());
            unknown.push_back(static_cast<int>(v));
        }
    Positions out = D;
    if (unknown.empty()) return out;
    const auto m = static_cast<Eigen::Index>(unknown.size());
    std::vector<Eigen::Triplet<double>> t;
    t.reserve(unknown.size() * 8);
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(m, 3);
    for (Eigen::Index i = 0; i < m; ++i) {
        const int v = unknown[static_cast<std::size_t>(i)];
        double diagonal = 0.0;
        for (Eigen::SparseMatrix<double>::InnerIterator it(K, v); it; ++it) {
            const auto u = static_cast<int>(it.row());  // K is symmetric: column v lists row v
            if (u == v) diagonal = it.value();
            const int j = local[static_cast<std::size_t>(u)];
            if (j >= 0) t.emplace_back(i, j, it.value());
            else rhs.row(i) -= it.value() * D.row(u);
        }
        // The hold on the raw row, in the units of the vertex's own stiffness; a tiny one keeps an island
        // with no trusted neighbour solvable (it then takes its mean).
        const double scale = std::max(diagonal, 1e-6);
        const double hold = scale * (data_weight * std::max(c(v), 0.0) / std::max(1.0 - c(v), 1e-9) + 1e-9);
        t.emplace_back(i, i, hold);
        rhs.row(i) += hold * D.row(v);
    }
    Eigen::SparseMatrix<double> A(m, m);
    A.setFromTriplets(t.begin(), t.end());
    const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(A);
    if (solver.info() != Eigen::Success) throw_error(ErrorCode::kInternal, "displacement fill: factorisation failed");
    const Eigen::MatrixXd x = solver.solve(rhs);
    for (Eigen::Index i = 0; i < m; ++i) out.row(unknown[static_cast<std::size_t>(i)]) = x.row(i);
    return out;
}

}  // namespace

namespace {

// The fold passes: while the posed face folds, the corners of its folded triangles and `rings` rings
// around them are distrusted (one ring more each pass, so a fold whose neighbourhood itself pulls
// the wrong way is filled from farther out) and the fill runs again from D. Returns the fills run.
// Triangles in `keep` (increasing ids, may be null) are folds the caller accepts and are not counted.
std::vector<int> new_folds(const Positions& neutral, const Positions& posed, const Triangles& F, const MeshQualityOptions& quality,
                           const std::vector<int>* keep) {
    std::vector<int> folded = measure_mesh_quality(neutral, posed, F, quality).folded_ids;
    if (!keep || keep->empty()) return folded;
    std::vector<int> out;
    std::set_difference(folded.begin(), folded.end(), keep->begin(), keep->end(), std::back_inserter(out));
    return out;
}

int fold_passes(const Eigen::SparseMatrix<double>& K, const Adjacency& a, const Positions& neutral, const Triangles& F,
                const Positions& D, int passes, int first_rings, double data_weight, const MeshQualityOptions& quality,
                const std::vector<int>* keep, VertexReliability& reliability, Positions& out) {
    const Eigen::Index n = D.rows();
    int run = 0;
    for (int pass = 0; pass < passes; ++pass) {
        const std::vector<int> folded = new_folds(neutral, neutral + out, F, quality, keep);
        if (folded.empty()) break;
        std::vector<char> front(static_cast<std::size_t>(n), 0);
        for (const int f : folded)
            for (int k = 0; k < 3; ++k) front[static_cast<std::size_t>(F(f, k))] = 1;
        for (int ring = 0; ring < first_rings + pass; ++ring) {
            std::vector<char> next = front;
            for (Eigen::Index v = 0; v < n; ++v)
                if (front[static_cast<std::size_t>(v)])
                    for (int j = a.start[static_cast<std::size_t>(v)]; j < a.start[static_cast<std::size_t>(v) + 1]; ++j)
                        next[static_cast<std::size_t>(a.ids[static_cast<std::size_t>(j)])] = 1;
            front = std::move(next);
        }
        for (Eigen::Index v = 0; v < n; ++v)
            if (front[static_cast<std::size_t>(v)]) mark(reliability, v, UnreliableReason::kFold, 0.0);
        out = fill_once(K, D, reliability.confidence, data_weight);
        ++run;
    }
    return run;
}

}  // namespace

FilledDisplacements fill_displacements(const Positions& neutral, const Triangles& F, const Positions& D,
                                       const VertexReliability& reliability, const FillOptions& options) {
    if (neutral.rows() != D.rows() || reliability.confidence.size() != D.rows() ||
        reliability.reasons.size() != static_cast<std::size_t>(D.rows()))
        invalid("displacement fill: the neutral, the matrix and the reliability differ in vertex count");
    if (!(options.data_weight >= 0.0) || options.fold_passes < 0 || options.fold_rings < 0)
        invalid("displacement fill: options must not be negative");
    if (F.size() > 0 && (F.minCoeff() < 0 || F.maxCoeff() >= D.rows())) invalid("displacement fill: a triangle index is out of range");
    const Adjacency a = adjacency(F, D.rows());
    const Eigen::SparseMatrix<double> K = detail::stiffness_matrix(detail::triangle_metrics(neutral, F), F, D.rows());
    FilledDisplacements out;
    out.reliability = reliability;
    out.D = fill_once(K, D, out.reliability.confidence, options.data_weight);
    out.passes = 1 + fold_passes(K, a, neutral, F, D, options.fold_passes, options.fold_rings, options.data_weight, options.quality,
                                 nullptr, out.reliability, out.D);
    count(out.reliability);
    out.filled = out.reliability.untrusted + out.reliability.partly;
    return out;
}

FoldRepair repair_folds(const Positions& neutral, const Triangles& F, const Positions& D, const FoldRepairOptions& options,
                        const std::vector<int>& keep) {
    if (neutral.rows() != D.rows()) invalid("fold repair: the neutral and the matrix differ in vertex count");
    if (options.passes < 0 || options.rings < 0) invalid("fold repair: options must not be negative");
    if (F.size() > 0 && (F.minCoeff() < 0 || F.maxCoeff() >= D.rows())) invalid("fold repair: a triangle index is out of range");
    if (!std::is_sorted(keep.begin(), keep.end()) || (!keep.empty() && (keep.front() < 0 || keep.back() >= F.rows())))
        invalid("fold repair: the folds to keep must be increasing triangle ids");
    FoldRepair out;
    out.D = D;
    out.folded_before = measure_mesh_quality(neutral, neutral + D, F, options.quality).folded;
    out.added_before = static_cast<int>(new_folds(neutral, neutral + D, F, options.quality, &keep).size());
    out.folded_after = out.folded_before;
    out.added_after = out.added_before;
    if (out.added_before == 0 || options.passes == 0) return out;
    const Adjacency a = adjacency(F, D.rows());
    const Eigen::SparseMatrix<double> K = detail::stiffness_matrix(detail::triangle_metrics(neutral, F), F, D.rows());
    VertexReliability r;
    r.confidence = Eigen::VectorXd::Ones(D.rows());
    r.reasons.assign(static_cast<std::size_t>(D.rows()), 0);
    out.passes = fold_passes(K, a, neutral, F, D, options.passes, options.rings, 0.0, options.quality, &keep, r, out.D);
    count(r);
    out.filled = r.untrusted;
    out.folded_after = measure_mesh_quality(neutral, neutral + out.D, F, options.quality).folded;
    out.added_after = static_cast<int>(new_folds(neutral, neutral + out.D, F, options.quality, &keep).size());
    return out;
}

}  // namespace facestation::processing
