// Mesh utilities: normals, edges, boundary loops.
#include <gtest/gtest.h>

#include "facestation/core/mesh.h"
#include "facestation/core/stats.h"

using namespace facestation;

namespace {
// A 3 x 3 grid of vertices as 8 triangles in the z = 0 plane, counter-clockwise from +z.
Mesh grid() {
    Mesh m;
    m.V.resize(9, 3);
    for (int j = 0; j < 3; ++j)
        for (int i = 0; i < 3; ++i) m.V.row(3 * j + i) << i, j, 0;
    m.F.resize(8, 3);
    int f = 0;
    for (int j = 0; j < 2; ++j)
        for (int i = 0; i < 2; ++i) {
            const int a = 3 * j + i;
            m.F.row(f++) << a, a + 1, a + 3;
            m.F.row(f++) << a + 1, a + 4, a + 3;
        }
    return m;
}
}  // namespace

TEST(Mesh, NormalsPointAlongZ) {
    const Mesh m = grid();
    const Positions n = vertex_normals(m.V, m.F);
    for (Eigen::Index v = 0; v < n.rows(); ++v) EXPECT_NEAR(n(v, 2), 1.0, 1e-12);
}

TEST(Mesh, EdgesAndBoundary) {
    const Mesh m = grid();
    EXPECT_EQ(unique_edges(m.F).rows(), 16);
    EXPECT_EQ(boundary_edges(m.F).rows(), 8);
    const auto loops = boundary_loops(m.F);
    ASSERT_EQ(loops.size(), 1u);
    EXPECT_EQ(loops[0].size(), 8u);
    EXPECT_EQ(non_manifold_edge_count(m.F), 0u);
    EXPECT_NEAR(mean_edge_length(m.V, m.F), (12.0 + 4.0 * std::sqrt(2.0)) / 16.0, 1e-12);
}

TEST(Stats, MeanP95Max) {
    std::vector<double> v;
    for (int i = 1; i <= 100; ++i) v.push_back(i);
    const auto s = summarise(v);
    EXPECT_DOUBLE_EQ(s.mean, 50.5);
    EXPECT_DOUBLE_EQ(s.p95, 95.0);
    EXPECT_DOUBLE_EQ(s.max, 100.0);
    EXPECT_EQ(summarise({}).count, 0u);
}
