// Subdivision stencils. OpenMesh's LoopT implements the same Loop rules, but on its half-edge mesh:
// converting ~20,000 triangles in and out on every call costs more than the subdivision itself, and it
// cannot express the step once for a topology that every face shares. The stencil is built here and
// checked against OpenMesh's LoopT in tests/processing/subdivision_test.cpp.
#include "facestation/processing/subdivision.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "facestation/core/error.h"

namespace facestation::processing {

namespace {

constexpr double kPi = 3.14159265358979323846;

struct EdgeTable {
    Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor> edges;  // sorted (a < b)
    Triangles triangle_edges;   // per triangle corner k: id of edge (k, k+1)
    std::vector<int> opposite[2];  // per edge: the vertices opposite it in its (up to two) triangles
};

EdgeTable edge_table(const Triangles& F) {
    EdgeTable t;
    t.edges = unique_edges(F);
    const Eigen::Index ne = t.edges.rows();
    // Edges are sorted by (a, b): a binary search finds an edge's id without a map.
    auto find = [&t, ne](int a, int b) {
        const int lo = std::min(a, b), hi = std::max(a, b);
        Eigen::Index first = 0, count = ne;
        while (count > 0) {
            const Eigen::Index step = count / 2, mid = first + step;
            if (t.edges(mid, 0) < lo || (t.edges(mid, 0) == lo && t.edges(mid, 1) < hi)) {
                first = mid + 1;
                count -= step + 1;
            } else {
                count = step;
            }
        }
        return static_cast<int>(first);
    };
    t.triangle_edges.resize(F.rows(), 3);
    t.opposite[0].assign(static_cast<std::size_t>(ne), -1);
    t.opposite[1].assign(static_cast<std::size_t>(ne), -1);
    for (Eigen::Index f = 0; f < F.rows(); ++f)
        for (int k = 0; k < 3; ++k) {
            const int e = find(F(f, k), F(f, (k + 1) % 3));
            t.triangle_edges(f, k) = e;
            const int opp = F(f, (k + 2) % 3);
            auto& o0 = t.opposite[0][static_cast<std::size_t>(e)];
            auto& o1 = t.opposite[1][static_cast<std::size_t>(e)];
            if (o0 < 0) o0 = opp;
            else if (o1 < 0) o1 = opp;
            else throw_error(ErrorCode::kInvalidArgument, "subdivision: edge (" + std::to_string(t.edges(e, 0)) + ", " +
                                                              std::to_string(t.edges(e, 1)) + ") has more than two triangles");
        }
    return t;
}

}  // namespace

SubdivisionStencil subdivision_stencil(const Triangles& F, Eigen::Index vertex_count, SubdivisionScheme scheme) {
    const EdgeTable table = edge_table(F);
    const Eigen::Index nv = vertex_count, ne = table.edges.rows();
    SubdivisionStencil out;
    out.parents.setConstant(nv + ne, 2, -1);
    for (Eigen::Index e = 0; e < ne; ++e) out.parents.row(nv + e) = table.edges.row(e);
    out.F.resize(4 * F.rows(), 3);
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
        const int a = F(f, 0), b = F(f, 1), c = F(f, 2);
        const int ab = static_cast<int>(nv) + table.triangle_edges(f, 0);
        const int bc = static_cast<int>(nv) + table.triangle_edges(f, 1);
        const int ca = static_cast<int>(nv) + table.triangle_edges(f, 2);
        out.F.row(4 * f + 0) << a, ab, ca;
        out.F.row(4 * f + 1) << ab, b, bc;
        out.F.row(4 * f + 2) << ca, bc, c;
        out.F.row(4 * f + 3) << ab, bc, ca;
    }

    std::vector<Eigen::Triplet<double>> w;
    w.reserve(static_cast<std::size_t>(nv * 7 + ne * 4));
    // Old vertices.
    if (scheme == SubdivisionScheme::kLinear) {
        for (Eigen::Index v = 0; v < nv; ++v) w.emplace_back(static_cast<int>(v), static_cast<int>(v), 1.0);
    } else {
        std::vector<std::vector<int>> neighbours(static_cast<std::size_t>(nv)), boundary_neighbours(static_cast<std::size_t>(nv));
        for (Eigen::Index e = 0; e < ne; ++e) {
            const int a = table.edges(e, 0), b = table.edges(e, 1);
            neighbours[static_cast<std::size_t>(a)].push_back(b);
            neighbours[static_cast<std::size_t>(b)].push_back(a);
            if (table.opposite[1][static_cast<std::size_t>(e)] < 0) {
                boundary_neighbours[static_cast<std::size_t>(a)].push_back(b);
                boundary_neighbours[static_cast<std::size_t>(b)].push_back(a);
            }
        }
        for (Eigen::Index v = 0; v < nv; ++v) {
            const auto& bn = boundary_neighbours[static_cast<std::size_t>(v)];
            const auto& nb = neighbours[static_cast<std::size_t>(v)];
            const int row = static_cast<int>(v);
            if (nb.empty()) {
                w.emplace_back(row, row, 1.0);  // isolated vertex: nothing to smooth against
            } else if (!bn.empty()) {
                if (bn.size() != 2) throw_error(ErrorCode::kInvalidArgument, "subdivision: vertex " + std::to_string(v) + " has " +
                                                                                 std::to_string(bn.size()) + " boundary edges");
                w.emplace_back(row, row, 6.0 / 8.0);
                w.emplace_back(row, bn[0], 1.0 / 8.0);
                w.emplace_back(row, bn[1], 1.0 / 8.0);
            } else {
                const double n = static_cast<double>(nb.size());
                const double t = 3.0 + 2.0 * std::cos(2.0 * kPi / n);
                const double alpha = (40.0 - t * t) / 64.0;
                w.emplace_back(row, row, 1.0 - alpha);
                for (const int q : nb) w.emplace_back(row, q, alpha / n);
            }
        }
    }
    // New edge vertices.
    for (Eigen::Index e = 0; e < ne; ++e) {
        const int row = static_cast<int>(nv + e), a = table.edges(e, 0), b = table.edges(e, 1);
        const int c = table.opposite[0][static_cast<std::size_t>(e)], d = table.opposite[1][static_cast<std::size_t>(e)];
        if (scheme == SubdivisionScheme::kLinear || d < 0) {
            w.emplace_back(row, a, 0.5);
            w.emplace_back(row, b, 0.5);
        } else {
            w.emplace_back(row, a, 3.0 / 8.0);
            w.emplace_back(row, b, 3.0 / 8.0);
            w.emplace_back(row, c, 1.0 / 8.0);
            w.emplace_back(row, d, 1.0 / 8.0);
        }
    }
    out.S.resize(nv + ne, nv);
    out.S.setFromTriplets(w.begin(), w.end());
    return out;
}

namespace {
SubdividedMesh apply(const Positions& V, const Triangles& F, SubdivisionScheme scheme) {
    SubdivisionStencil s = subdivision_stencil(F, V.rows(), scheme);
    SubdividedMesh out;
    out.V = s.S * V;
    out.F = std::move(s.F);
    out.parents = std::move(s.parents);
    return out;
}
}  // namespace

SubdividedMesh linear_subdivide(const Positions& V, const Triangles& F) { return apply(V, F, SubdivisionScheme::kLinear); }
SubdividedMesh loop_subdivide(const Positions& V, const Triangles& F) { return apply(V, F, SubdivisionScheme::kLoop); }

}  // namespace facestation::processing
