// Rigid alignment, face regions and displacement matrices on faces made from the model.
#include <gtest/gtest.h>

#include <algorithm>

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

TEST(FaceRegions, ExpressionMotionTableGivesEachExpressionItsOwnStillVertices) {
    ASSERT_EQ(expression_motion().size(), 9648u);
    for (const Pose e : kExpressions) ASSERT_EQ(expression_motion(e).size(), 9648u);
    const auto& joy = expression_motion(Pose::kJoy);
    const auto& surprise = expression_motion(Pose::kSurprise);
    const auto& pooled = expression_motion(std::nullopt);
    // Raised brows move the forehead; a smile moves the cheeks and mouth and leaves the forehead still.
    const auto& regions = vertex_regions(4);
    double joy_forehead = 0, surprise_forehead = 0, joy_mouth = 0, surprise_mouth_max = 0;
    for (std::size_t v = 0; v < regions.size(); ++v) {
        if (regions[v] == FaceRegion::kForehead) {
            joy_forehead += joy[v];
            surprise_forehead += surprise[v];
        }
        if (regions[v] == FaceRegion::kMouth) {
            joy_mouth = std::max(joy_mouth, joy[v]);
            surprise_mouth_max = std::max(surprise_mouth_max, surprise[v]);
        }
        EXPECT_GE(pooled[v], 0.0);
    }
    EXPECT_LT(2.0 * joy_forehead, surprise_forehead);
    EXPECT_GT(joy_mouth, 2.0);
    const auto still = least_moving_vertices(Pose::kSurprise, 1000);
    ASSERT_EQ(still.size(), 1000u);
    EXPECT_TRUE(std::is_sorted(still.begin(), still.end()));
    double worst_kept = 0, moved = 0;
    for (const int v : still) worst_kept = std::max(worst_kept, surprise[static_cast<std::size_t>(v)]);
    for (const double m : surprise) moved += m > worst_kept ? 1 : 0;
    EXPECT_GE(moved, 9648 - 1000 - 50) << "the kept vertices are the least moving";
    EXPECT_THROW(least_moving_vertices(Pose::kJoy, 2), Error);
    EXPECT_THROW(least_moving_vertices(Pose::kJoy, 9649), Error);
}

TEST(RobustIcp, IgnoresAPatchThatMovedWherePlainIcpIsPulledAway) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto face = sim::make_resampled_face(model, 10);
    const auto r = correspond(face.scan.mesh, face.landmarks);
    // The face moved rigidly, and a third of it (the top: brows raised) also 3 mm out along its normals.
    const Eigen::Isometry3d moved = motion(3.0, {0.2, 1.0, -0.3}, {4.0, 2.0, -5.0});
    const Positions N = vertex_normals(r.mesh.V, r.mesh.F);
    Positions P = r.mesh.V;
    std::vector<double> y(static_cast<std::size_t>(P.rows()));
    for (Eigen::Index i = 0; i < P.rows(); ++i) y[static_cast<std::size_t>(i)] = P(i, 1);
    std::nth_element(y.begin(), y.begin() + 2 * P.rows() / 3, y.end());
    const double top = y[static_cast<std::size_t>(2 * P.rows() / 3)];
    for (Eigen::Index i = 0; i < P.rows(); ++i)
        if (P(i, 1) > top) P.row(i) += 3.0 * N.row(i);
    P = apply(moved, P);
    // Start half a degree and a millimetre off, turned about the face's centre.
    const Eigen::Vector3d centre = r.mesh.V.colwise().mean().transpose();
    const Eigen::Isometry3d start = Eigen::Translation3d(centre) * motion(0.5, {1, 0, 0}, {0.5, -0.5, 0.5}) *
                                    Eigen::Translation3d(-centre) * moved.inverse();
    const auto error_of = [&](const IcpResult& a) {
        const Eigen::Isometry3d e = a.transform * moved;  // identity when exact
        return rotation_angle_deg(e) + (e * Eigen::Vector3d(0, 0, 100) - Eigen::Vector3d(0, 0, 100)).norm();
    };
    const IcpResult robust = icp_point_to_plane_robust(P, face.scan.mesh, start);
    const IcpResult plain = icp_point_to_plane(P, face.scan.mesh, start);
    EXPECT_TRUE(robust.converged);
    EXPECT_LT(error_of(robust), 0.1);
    EXPECT_GT(error_of(plain), 2.0 * error_of(robust));
    EXPECT_LT(robust.rms_mm, 0.1);
    EXPECT_THROW(icp_point_to_plane_robust(P.topRows(5), face.scan.mesh, start), Error);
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
    for (const auto mask : {AlignmentMask::kStableRegions, AlignmentMask::kWholeFace, AlignmentMask::kLandmarkRegions}) {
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
