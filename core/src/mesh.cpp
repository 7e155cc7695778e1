// Small mesh utilities on the plain Eigen mesh types: normals, edges, boundary loops.
#include "facestation/core/mesh.h"

#include <algorithm>
#include <map>
#include <utility>

namespace facestation {

Positions face_normals(const Positions& V, const Triangles& F) {
    Positions N(F.rows(), 3);
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
        const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
        const Eigen::Vector3d n = (b - a).cross(c - a);
        const double len = n.norm();
        N.row(f) = len > 0.0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
    }
    return N;
}

Positions vertex_normals(const Positions& V, const Triangles& F) {
    Positions N = Positions::Zero(V.rows(), 3);
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
        const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
        // The cross product's length is twice the area: area weighting comes for free.
        const Eigen::Vector3d n = (b - a).cross(c - a);
        for (int k = 0; k < 3; ++k) N.row(F(f, k)) += n.transpose();
    }
    for (Eigen::Index v = 0; v < N.rows(); ++v) {
        const double len = N.row(v).norm();
        if (len > 0.0) N.row(v) /= len;
    }
    return N;
}

Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor> unique_edges(const Triangles& F) {
    std::vector<std::pair<int, int>> edges;
    edges.reserve(static_cast<std::size_t>(F.rows()) * 3);
    for (Eigen::Index f = 0; f < F.rows(); ++f)
        for (int k = 0; k < 3; ++k) {
            const int a = F(f, k), b = F(f, (k + 1) % 3);
            edges.emplace_back(std::min(a, b), std::max(a, b));
        }
    std::sort(edges.begin(), edges.end());
    edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
    Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor> E(static_cast<Eigen::Index>(edges.size()), 2);
    for (std::size_t i = 0; i < edges.size(); ++i) E.row(static_cast<Eigen::Index>(i)) << edges[i].first, edges[i].second;
    return E;
}

namespace {
std::map<std::pair<int, int>, int> undirected_edge_use(const Triangles& F) {
    std::map<std::pair<int, int>, int> use;
    for (Eigen::Index f = 0; f < F.rows(); ++f)
        for (int k = 0; k < 3; ++k) {
            const int a = F(f, k), b = F(f, (k + 1) % 3);
            ++use[{std::min(a, b), std::max(a, b)}];
        }
    return use;
}
}  // namespace

Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor> boundary_edges(const Triangles& F) {
    const auto use = undirected_edge_use(F);
    std::vector<std::pair<int, int>> out;
    for (Eigen::Index f = 0; f < F.rows(); ++f)
        for (int k = 0; k < 3; ++k) {
            const int a = F(f, k), b = F(f, (k + 1) % 3);
            if (use.at({std::min(a, b), std::max(a, b)}) == 1) out.emplace_back(a, b);
        }
    Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor> B(static_cast<Eigen::Index>(out.size()), 2);
    for (std::size_t i = 0; i < out.size(); ++i) B.row(static_cast<Eigen::Index>(i)) << out[i].first, out[i].second;
    return B;
}

std::vector<std::vector<int>> boundary_loops(const Triangles& F) {
    const auto B = boundary_edges(F);
    std::multimap<int, int> next;
    for (Eigen::Index i = 0; i < B.rows(); ++i) next.emplace(B(i, 0), B(i, 1));
    std::vector<std::vector<int>> loops;
    while (!next.empty()) {
        // Start each loop at its smallest remaining vertex so the result does not depend on map order.
        auto it = next.begin();
        const int start = it->first;
        std::vector<int> loop{start};
        int current = it->second;
        next.erase(it);
        while (current != start) {
            loop.push_back(current);
            auto step = next.find(current);
            if (step == next.end()) break;  // open chain: only on non-manifold input
            current = step->second;
            next.erase(step);
        }
        loops.push_back(std::move(loop));
    }
    std::stable_sort(loops.begin(), loops.end(),
                     [](const auto& a, const auto& b) { return a.size() > b.size(); });
    return loops;
}

std::size_t non_manifold_edge_count(const Triangles& F) {
    std::size_t count = 0;
    for (const auto& [edge, n] : undirected_edge_use(F))
        if (n > 2) ++count;
    return count;
}

double mean_edge_length(const Positions& V, const Triangles& F) {
    const auto E = unique_edges(F);
    if (E.rows() == 0) return 0.0;
    double sum = 0.0;
    for (Eigen::Index e = 0; e < E.rows(); ++e) sum += (V.row(E(e, 0)) - V.row(E(e, 1))).norm();
    return sum / static_cast<double>(E.rows());
}

}  // namespace facestation
