// Subdivision. Loop goes through OpenMesh's LoopT (its boundary rules are the textbook ones); OpenMesh
// has no plain 1-to-4 midpoint subdivider (its MidpointT is the mid-edge scheme, a different topology),
// so the linear step is the few lines below. Both number new vertices by the same edge order.
#include "facestation/processing/subdivision.h"

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Subdivider/Uniform/LoopT.hh>

#include <map>

#include "facestation/core/error.h"

namespace facestation::processing {

namespace {

struct TriTraits : public OpenMesh::DefaultTraits {
    using Point = OpenMesh::Vec3d;
    using Normal = OpenMesh::Vec3d;
};
using TriMesh = OpenMesh::TriMesh_ArrayKernelT<TriTraits>;

// Sorted unique undirected edges and, per triangle corner k, the id of edge (k, k+1).
struct EdgeTable {
    Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor> edges;
    Triangles triangle_edges;
};

EdgeTable edge_table(const Triangles& F) {
    EdgeTable t;
    t.edges = unique_edges(F);
    std::map<std::pair<int, int>, int> id;
    for (Eigen::Index e = 0; e < t.edges.rows(); ++e) id[{t.edges(e, 0), t.edges(e, 1)}] = static_cast<int>(e);
    t.triangle_edges.resize(F.rows(), 3);
    for (Eigen::Index f = 0; f < F.rows(); ++f)
        for (int k = 0; k < 3; ++k) {
            const int a = F(f, k), b = F(f, (k + 1) % 3);
            t.triangle_edges(f, k) = id.at({std::min(a, b), std::max(a, b)});
        }
    return t;
}

// The 1-to-4 split shared by both schemes; positions of new vertices are filled by the caller.
SubdividedMesh split_topology(const Positions& V, const Triangles& F, const EdgeTable& table) {
    const Eigen::Index nv = V.rows(), ne = table.edges.rows();
    SubdividedMesh out;
    out.V.resize(nv + ne, 3);
    out.V.topRows(nv) = V;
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
    return out;
}

}  // namespace

SubdividedMesh linear_subdivide(const Positions& V, const Triangles& F) {
    const EdgeTable table = edge_table(F);
    SubdividedMesh out = split_topology(V, F, table);
    for (Eigen::Index e = 0; e < table.edges.rows(); ++e)
        out.V.row(V.rows() + e) = 0.5 * (V.row(table.edges(e, 0)) + V.row(table.edges(e, 1)));
    return out;
}

SubdividedMesh loop_subdivide(const Positions& V, const Triangles& F) {
    // OpenMesh computes the Loop positions; the topology and numbering are ours (split_topology), so
    // both schemes number vertices the same way whatever order OpenMesh creates its edges in.
    TriMesh mesh;
    std::vector<TriMesh::VertexHandle> handles;
    handles.reserve(static_cast<std::size_t>(V.rows()));
    for (Eigen::Index v = 0; v < V.rows(); ++v) handles.push_back(mesh.add_vertex(TriMesh::Point(V(v, 0), V(v, 1), V(v, 2))));
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
        const auto fh = mesh.add_face(handles[static_cast<std::size_t>(F(f, 0))], handles[static_cast<std::size_t>(F(f, 1))],
                                      handles[static_cast<std::size_t>(F(f, 2))]);
        if (!fh.is_valid()) throw_error(ErrorCode::kInvalidArgument, "loop subdivision: triangle " + std::to_string(f) + " makes the mesh non-manifold");
    }
    OpenMesh::Subdivider::Uniform::LoopT<TriMesh> loop;
    loop.attach(mesh);
    loop(1);
    loop.detach();
    // After LoopT, old vertices keep their handles (moved by the smoothing rule); each new vertex sits
    // inside its parent edge's split. Map OpenMesh's new vertices to our edge ids through adjacency:
    // the new vertex of edge (a, b) is the unique new vertex adjacent to both a and b.
    const EdgeTable table = edge_table(F);
    SubdividedMesh out = split_topology(V, F, table);
    for (Eigen::Index v = 0; v < V.rows(); ++v) {
        const auto& p = mesh.point(handles[static_cast<std::size_t>(v)]);
        out.V.row(v) << p[0], p[1], p[2];
    }
    std::map<std::pair<int, int>, int> edge_id;
    for (Eigen::Index e = 0; e < table.edges.rows(); ++e) edge_id[{table.edges(e, 0), table.edges(e, 1)}] = static_cast<int>(e);
    const int nv = static_cast<int>(V.rows());
    std::vector<char> filled(static_cast<std::size_t>(table.edges.rows()), 0);
    for (auto vh : mesh.vertices()) {
        if (vh.idx() < nv) continue;
        int ends[2] = {-1, -1};
        int n = 0;
        for (auto nb : mesh.vv_range(vh))
            if (nb.idx() < nv && n < 2) ends[n++] = nb.idx();
        if (n != 2) throw_error(ErrorCode::kInternal, "loop subdivision: new vertex without two parent vertices");
        const auto it = edge_id.find({std::min(ends[0], ends[1]), std::max(ends[0], ends[1])});
        if (it == edge_id.end()) throw_error(ErrorCode::kInternal, "loop subdivision: new vertex between non-adjacent vertices");
        const auto& p = mesh.point(vh);
        out.V.row(nv + it->second) << p[0], p[1], p[2];
        filled[static_cast<std::size_t>(it->second)] = 1;
    }
    for (char f : filled)
        if (!f) throw_error(ErrorCode::kInternal, "loop subdivision: an edge received no new vertex");
    return out;
}

}  // namespace facestation::processing
