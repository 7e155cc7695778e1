// Rigid alignment, face regions and displacement matrices on faces made from the model.
#include <gtest/gtest.h>

#include "facestation/processing/base_face.h"
#include "facestation/processing/correspondence.h"
#include "facestation/processing/face_regions.h"
#include "facestation/processing/pose_alignment.h"
#include "facestation/sim/resampled_face.h"
#include "test_data.h"

using namespace facestation;
using namespace facestation::processing;

namespace {
Eigen::Isometry3d motion(double degrees, const Eigen::Vector3d& axis, const Eigen::Vector3d& t) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(degrees * M_PI / 180.0, axis.normalized()).toRotationMatrix();
    T.translation() = t;
    return T;
}
Positions apply(const Eigen::Isometry3d& T, const Positions& P) {
    return (P * T.linear().transpose()).rowwise() + T.translation().transpose();
}
}  // namespace

TEST(RigidFit, RecoversAKnownMotion) {
    Positions P(6, 3);
    P << 0, 0, 0, 50, 0, 0, 0, 60, 0, 0, 0, 40, 20, 30, 10, -15, 5, 25;
    const Eigen::Isometry3d T = motion(7.0, {1, 2, 3}, {4, -5, 6});
    const Eigen::Isometry3d fit = rigid_fit(P, apply(T, P));
    EXPECT_LT((fit.matrix() - T.matrix()).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_THROW(rigid_fit(P.topRows(2), P.topRows(2)), Error);
}

TEST(FaceRegions, CoverEveryVertexAndGiveAStableMaskAboveTheEyes) {
    const auto& regions = vertex_regions(4);
    ASSERT_EQ(regions.size(), 9648u);
    std::array<int, kFaceRegionCount> count{};
    for (const auto r : regions) ++count[static_cast<std::size_t>(r)];
    for (int r = 0; r < kFaceRegionCount; ++r) EXPECT_GT(count[static_cast<std::size_t>(r)], 100) << face_region_name(static_cast<FaceRegion>(r));
    const auto& W = landmark_weights(4);
    for (Eigen::Index v = 0; v < W.rows(); v += 97) EXPECT_NEAR(W.row(v).sum(), 1.0, 1e-12);
    const auto stable = stable_vertices(0.6, 4);
    EXPECT_GT(stable.size(), 500u);
    EXPECT_LT(stable.size(), 9648u / 3);
    FACESTATION_REQUIRE_MODEL(model);
    const auto face = sim::make_resampled_face(model, 7);
    const auto r = correspond(face.scan.mesh, face.landmarks);
    const double eye_y = face.landmarks(*base_face().index_of("eye_inner_corner_l"), 1);
    for (const int v : stable) EXPECT_GT(r.mesh.V(v, 1), eye_y - 12.0) << "stable vertex " << v << " below the eyes";
}

TEST(PoseAlignment, IcpOfAFaceOntoItselfIsTheIdentity) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto face = sim::make_resampled_face(model, 8);
    const auto r = correspond(face.scan.mesh, face.landmarks);
    const PoseAlignment a = align_pose_to_neutral(r.mesh.V, r.mesh.V, face.scan.mesh);
    // Within float precision (PCL works in float) and the faceting of the scan against its vertex normals.
    EXPECT_LT(rotation_angle_deg(a.expression_to_neutral), 0.05);
    EXPECT_LT(a.expression_to_neutral.translation().norm(), 0.1);
    EXPECT_LT(displacement_matrix(r.mesh.V, r.mesh.V, a.expression_to_neutral).cwiseAbs().maxCoeff(), 0.15);
}

TEST(PoseAlignment, RecoversTheHeadMotionBetweenScans) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto face = sim::make_resampled_face(model, 9);
    const auto neutral = correspond(face.scan.mesh, face.landmarks);
    // The same face scanned again after the head moved (about the scanner's limits: 5 degrees, 10 mm).
    const Eigen::Isometry3d moved = motion(5.0, {0.3, 1.0, 0.2}, {6.0, -4.0, 7.0});
    Mesh scan2 = face.scan.mesh;
    scan2.V = apply(moved, scan2.V);
    const auto second = correspond(scan2, apply(moved, face.landmarks));
    for (const auto mask : {AlignmentMask::kStableRegions, AlignmentMask::kWholeFace}) {
        PoseAlignmentOptions options;
        options.mask = mask;
        const PoseAlignment a = align_pose_to_neutral(second.mesh.V, neutral.mesh.V, face.scan.mesh, options);
        const Eigen::Isometry3d error = a.expression_to_neutral * moved;  // identity when exact
        EXPECT_LT(rotation_angle_deg(error), 0.1) << "mask " << static_cast<int>(mask);
        EXPECT_LT((error * Eigen::Vector3d(0, 0, 100) - Eigen::Vector3d(0, 0, 100)).norm(), 0.2);
        // Same face, no expression: the displacement matrix is (nearly) zero.
        const Positions M = displacement_matrix(second.mesh.V, neutral.mesh.V, a.expression_to_neutral);
        EXPECT_LT(std::sqrt(M.rowwise().squaredNorm().mean()), 0.3);
        EXPECT_TRUE(a.converged);
    }
}

TEST(PoseAlignment, RejectsMismatchedMeshes) {
    Mesh scan;
    EXPECT_THROW(align_pose_to_neutral(Positions::Zero(10, 3), Positions::Zero(9648, 3), scan), Error);
    EXPECT_THROW(displacement_matrix(Positions::Zero(10, 3), Positions::Zero(11, 3), Eigen::Isometry3d::Identity()), Error);
}
