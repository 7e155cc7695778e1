// The base face: 48 landmarks, 74 triangles, a disc with one hole, well shaped on the ICT neutral face.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "facestation/processing/base_face.h"
#include "facestation/sim/ict_landmarks.h"
#include "test_data.h"

using namespace facestation;
using processing::base_face;

TEST(BaseFace, HasTableOneTopology) {
    const auto& face = base_face();
    ASSERT_EQ(face.landmarks.size(), 48u);
    ASSERT_EQ(face.triangles.rows(), 74);
    const auto E = unique_edges(face.triangles);
    EXPECT_EQ(E.rows(), 122);
    EXPECT_EQ(48 - E.rows() + 74, 0);  // Euler characteristic of a disc with one hole
    EXPECT_EQ(boundary_edges(face.triangles).rows(), 22);
    EXPECT_EQ(non_manifold_edge_count(face.triangles), 0u);
    ASSERT_EQ(boundary_loops(face.triangles).size(), 2u);
    EXPECT_EQ(face.outer_loop.size(), 14u);
    EXPECT_EQ(face.mouth_loop.size(), 8u);
}

TEST(BaseFace, IsConsistentlyOriented) {
    // Every directed edge appears at most once: neighbouring triangles wind the same way.
    std::set<std::pair<int, int>> directed;
    const auto& F = base_face().triangles;
    for (Eigen::Index f = 0; f < F.rows(); ++f)
        for (int k = 0; k < 3; ++k) EXPECT_TRUE(directed.insert({F(f, k), F(f, (k + 1) % 3)}).second);
}

TEST(BaseFace, NamesAreUniqueAndMouthLoopIsInnerLips) {
    const auto& face = base_face();
    std::set<std::string> names;
    for (const auto& lm : face.landmarks) EXPECT_TRUE(names.insert(lm.name).second) << lm.name;
    for (const int id : face.mouth_loop) EXPECT_EQ(face.landmarks[static_cast<std::size_t>(id)].name.rfind("lip_inner", 0), 0u);
    EXPECT_EQ(face.index_of("nose_tip").value(), 37);
    EXPECT_FALSE(face.index_of("third_eye").has_value());
}

TEST(BaseFace, IsWellShapedAndFacesOutOnTheNeutralModel) {
    FACESTATION_REQUIRE_MODEL(model);
    const Positions P = sim::true_landmarks(model.neutral);
    const auto& F = base_face().triangles;
    const Positions n = face_normals(P, F);
    double min_angle = 180.0;
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
        for (int k = 0; k < 3; ++k) {
            const Eigen::Vector3d a = P.row(F(f, k)), b = P.row(F(f, (k + 1) % 3)), c = P.row(F(f, (k + 2) % 3));
            const double angle = std::acos((b - a).normalized().dot((c - a).normalized())) * 180.0 / M_PI;
            min_angle = std::min(min_angle, angle);
        }
        // Out of the face: the model's +z points out of the face; every triangle faces the viewer.
        EXPECT_GT(n(f, 2), 0.0) << "triangle " << f << " faces into the head";
    }
    EXPECT_GE(min_angle, 10.0);
}
