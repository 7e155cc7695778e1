// Subdivision stencils: Table I counts, invariants, and Loop equal to OpenMesh's LoopT.
#include <gtest/gtest.h>

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Subdivider/Uniform/LoopT.hh>

#include "facestation/processing/base_face.h"
#include "facestation/processing/correspondence.h"
#include "facestation/processing/subdivision.h"
#include "facestation/sim/ict_landmarks.h"
#include "test_data.h"

using namespace facestation;
using namespace facestation::processing;

namespace {
struct Traits : OpenMesh::DefaultTraits {
    using Point = OpenMesh::Vec3d;
    using Normal = OpenMesh::Vec3d;
};
using TriMesh = OpenMesh::TriMesh_ArrayKernelT<Traits>;

Positions base_positions() {
    // A smooth, non-planar stand-in when the model is not needed: the landmarks on a sphere cap.
    Positions P(48, 3);
    for (int i = 0; i < 48; ++i) {
        const double a = 0.37 * i, r = 20.0 + i;
        P.row(i) << r * std::cos(a), r * std::sin(a), 0.01 * r * r;
    }
    return P;
}
}  // namespace

TEST(Subdivision, ReproducesTableOneAndKeepsEulerCharacteristic) {
    Positions V = base_positions();
    Triangles F = base_face().triangles;
    const SubdivisionScheme schedule[4] = {SubdivisionScheme::kLinear, SubdivisionScheme::kLinear, SubdivisionScheme::kLoop,
                                           SubdivisionScheme::kLoop};
    for (int level = 1; level <= 4; ++level) {
        const auto s = subdivision_stencil(F, V.rows(), schedule[level - 1]);
        V = s.S * V;
        F = s.F;
        EXPECT_EQ(V.rows(), kTableOne[level].vertices);
        EXPECT_EQ(F.rows(), kTableOne[level].triangles);
        EXPECT_EQ(V.rows() - unique_edges(F).rows() + F.rows(), 0) << "level " << level;
        EXPECT_EQ(boundary_edges(F).rows(), 22 << level);
        EXPECT_EQ(boundary_loops(F).size(), 2u);
        EXPECT_EQ(non_manifold_edge_count(F), 0u);
    }
}

TEST(Subdivision, LinearKeepsOldVerticesAndAddsMidpoints) {
    const Positions V = base_positions();
    const auto s = linear_subdivide(V, base_face().triangles);
    EXPECT_EQ(s.V.topRows(48), V);
    for (Eigen::Index v = 48; v < s.V.rows(); ++v)
        EXPECT_LT((s.V.row(v) - 0.5 * (V.row(s.parents(v, 0)) + V.row(s.parents(v, 1)))).norm(), 1e-12);
}

TEST(Subdivision, LoopStencilEqualsOpenMeshLoopT) {
    FACESTATION_REQUIRE_MODEL(model);
    // Two levels on the real base face, so the second runs on a mesh whose new vertices have valence 6
    // and whose boundary has new vertices too.
    Positions V = sim::true_landmarks(model.neutral);
    Triangles F = base_face().triangles;
    const auto lin = linear_subdivide(V, F);
    V = lin.V;
    F = lin.F;
    const auto ours = loop_subdivide(V, F);

    TriMesh mesh;
    std::vector<TriMesh::VertexHandle> h;
    for (Eigen::Index v = 0; v < V.rows(); ++v) h.push_back(mesh.add_vertex({V(v, 0), V(v, 1), V(v, 2)}));
    for (Eigen::Index f = 0; f < F.rows(); ++f)
        ASSERT_TRUE(mesh.add_face(h[static_cast<std::size_t>(F(f, 0))], h[static_cast<std::size_t>(F(f, 1))], h[static_cast<std::size_t>(F(f, 2))]).is_valid());
    OpenMesh::Subdivider::Uniform::LoopT<TriMesh> loop;
    loop.attach(mesh);
    loop(1);
    loop.detach();
    ASSERT_EQ(static_cast<Eigen::Index>(mesh.n_vertices()), ours.V.rows());
    // Old vertices keep their handles in OpenMesh; every new OpenMesh vertex must equal one of ours.
    double worst = 0.0;
    for (Eigen::Index v = 0; v < V.rows(); ++v) {
        const auto& p = mesh.point(h[static_cast<std::size_t>(v)]);
        worst = std::max(worst, (ours.V.row(v) - Eigen::RowVector3d(p[0], p[1], p[2])).norm());
    }
    for (auto vh : mesh.vertices()) {
        if (vh.idx() < V.rows()) continue;
        const auto& p = mesh.point(vh);
        const double d = (ours.V.bottomRows(ours.V.rows() - V.rows()).rowwise() - Eigen::RowVector3d(p[0], p[1], p[2]))
                             .rowwise().norm().minCoeff();
        worst = std::max(worst, d);
    }
    EXPECT_LT(worst, 1e-9);
}

TEST(Subdivision, RejectsNonManifoldTopology) {
    Triangles F(3, 3);
    F << 0, 1, 2, 1, 0, 3, 0, 1, 4;  // edge (0, 1) in three triangles
    EXPECT_THROW(subdivision_stencil(F, 5, SubdivisionScheme::kLoop), Error);
}
