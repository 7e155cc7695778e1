// Interpolation, blending, weight parsing, caricatures and their errors (animation.h, caricature.h,
// transfer.h's exact invariants), on simulated people in the 9,648-vertex correspondence. The timeline
// reader's own tests are in json_files_test.cpp.
#include <gtest/gtest.h>

#include <cmath>

#include "animation_truth.h"
#include "expect_invalid.h"
#include "facestation/core/error.h"
#include "facestation/processing/animation.h"
#include "facestation/processing/caricature.h"
#include "facestation/processing/transfer.h"
#include "test_data.h"

using namespace facestation;
using namespace facestation::processing;
using facestation::testing::make_subject;
using facestation::testing::moved;
using facestation::testing::expect_invalid;

namespace {

double max_abs(const Positions& A) { return A.cwiseAbs().maxCoeff(); }

const facestation::testing::SimSubject& subject(const FaceModel& model) {
    static const facestation::testing::SimSubject s = make_subject(model, 701);
    return s;
}

}  // namespace

TEST(Interpolation, ZeroIsTheNeutralAndOneThePoseExactly) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto& s = subject(model);
    ASSERT_EQ(s.basis.neutral.rows(), 9648);
    for (std::size_t k = 0; k < s.basis.names.size(); ++k) {
        ASSERT_GT(max_abs(s.basis.displacements[k]), 1.0) << s.basis.names[k] << " should move the face";
        for (const Curve c : {Curve::kLinear, Curve::kEaseInOut}) {
            EXPECT_TRUE(interpolate(s.basis, s.basis.names[k], 0.0, c) == s.basis.neutral) << s.basis.names[k];
            // neutral + M, where M = pose - neutral: the pose up to one rounding per coordinate.
            EXPECT_LE(max_abs(interpolate(s.basis, s.basis.names[k], 1.0, c) - s.poses[k]), 1e-12) << s.basis.names[k];
        }
    }
}

TEST(Interpolation, LinearCurveIsLinearInTheAmountAndEaseIsNot) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto& b = subject(model).basis;
    const Positions p25 = interpolate(b, "joy", 0.25);
    const Positions p50 = interpolate(b, "joy", 0.5);
    const Positions p75 = interpolate(b, "joy", 0.75);
    EXPECT_LE(max_abs(p50 - 0.5 * (p25 + p75)), 1e-12);
    EXPECT_LE(max_abs(p25 - (b.neutral + 0.25 * b.displacements[0])), 1e-12);
    // Ease: symmetric about the middle, slower than linear near the ends.
    EXPECT_LE(max_abs(interpolate(b, "joy", 0.5, Curve::kEaseInOut) - p50), 1e-12);
    EXPECT_LT(apply_curve(0.1, Curve::kEaseInOut), 0.1);
    EXPECT_GT(apply_curve(0.9, Curve::kEaseInOut), 0.9);
    EXPECT_NEAR(apply_curve(0.3, Curve::kEaseInOut) + apply_curve(0.7, Curve::kEaseInOut), 1.0, 1e-15);
    for (int i = 0; i < 20; ++i) EXPECT_LT(apply_curve(0.05 * i, Curve::kEaseInOut), apply_curve(0.05 * (i + 1), Curve::kEaseInOut));
}

TEST(Blending, IsLinearInTheWeights) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto& b = subject(model).basis;
    const Positions joy = blend(b, {{"joy", 0.6}});
    const Positions surprise = blend(b, {{"surprise", 0.3}});
    const Positions both = blend(b, parse_pose_weights("joy=0.6,surprise=0.3"));
    // Superposition of displacements: (N + 0.6 J) + (N + 0.3 S) - N.
    EXPECT_LE(max_abs(both - (joy + surprise - b.neutral)), 1e-12);
    EXPECT_LE(max_abs(blend(b, {{"joy", 1.0}}) - interpolate(b, "joy", 1.0)), 1e-12);
    EXPECT_TRUE(blend(b, {}) == b.neutral);
    // The block-wise hot path against a plain sum over every pose.
    Eigen::VectorXd w(static_cast<Eigen::Index>(b.names.size()));
    for (Eigen::Index k = 0; k < w.size(); ++k) w(k) = 0.1 + 0.1 * static_cast<double>(k);
    Positions expected = b.neutral;
    for (Eigen::Index k = 0; k < w.size(); ++k) expected += w(k) * b.displacements[static_cast<std::size_t>(k)];
    Positions out;
    blend_into(b, w, out);
    EXPECT_LE(max_abs(out - expected), 1e-12);
    // The packed float form for playback: the same face to float precision.
    const PackedPoses packed = pack_poses(b);
    EXPECT_EQ(packed.names, b.names);
    Positions fast;
    blend_into(packed, w, fast);
    EXPECT_LE(max_abs(fast - expected), 1e-4);
    blend_into(packed, Eigen::VectorXd::Zero(w.size()), fast);
    EXPECT_TRUE(fast == b.neutral);
}

TEST(Blending, BadInputGivesClearErrors) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto& b = subject(model).basis;
    expect_invalid([&] { interpolate(b, "smile", 0.5); }, "unknown pose 'smile' (known: joy, sadness");
    expect_invalid([&] { interpolate(b, "joy", 1.5); }, "between 0 and 1");
    expect_invalid([&] { interpolate(b, "joy", std::nan("")); }, "between 0 and 1");
    expect_invalid([&] { blend(b, {{"joy", 0.5}, {"joy", 0.2}}); }, "twice");
    expect_invalid([&] { blend(b, {{"grin", 0.5}}); }, "unknown pose 'grin'");
    PoseBasis broken = b;
    broken.displacements.pop_back();
    expect_invalid([&] { blend(broken, {}); }, "names for");
    broken = b;
    broken.displacements[2] = Positions::Zero(10, 3);
    expect_invalid([&] { interpolate(broken, "joy", 0.5); }, "displacements of 'surprise' have 10 rows");
}

TEST(PoseWeights, ParsesNamesAndNumbers) {
    const PoseWeights w = parse_pose_weights(" joy = 0.6, surprise=0.3 ,eyes_closed=1");
    ASSERT_EQ(w.size(), 3u);
    EXPECT_EQ(w[0].pose, "joy");
    EXPECT_DOUBLE_EQ(w[0].weight, 0.6);
    EXPECT_EQ(w[1].pose, "surprise");
    EXPECT_DOUBLE_EQ(w[1].weight, 0.3);
    EXPECT_EQ(w[2].pose, "eyes_closed");
    EXPECT_DOUBLE_EQ(w[2].weight, 1.0);
    EXPECT_TRUE(parse_pose_weights("").empty());
}

TEST(PoseWeights, RejectsWhatDoesNotParse) {
    expect_invalid([] { parse_pose_weights("joy"); }, "'joy' is not pose=weight");
    expect_invalid([] { parse_pose_weights("joy=abc"); }, "'abc' (for 'joy') is not a number");
    expect_invalid([] { parse_pose_weights("joy=0.5x"); }, "'0.5x' (for 'joy') is not a number");
    expect_invalid([] { parse_pose_weights("joy="); }, "is not a number");
    expect_invalid([] { parse_pose_weights("=0.5"); }, "has no pose name");
    expect_invalid([] { parse_pose_weights("joy=0.6;surprise=0.3"); }, "is not a number");
    expect_invalid([] { parse_pose_weights("joy=0.6,,surprise=0.3"); }, "is not pose=weight");
    expect_invalid([] { parse_pose_weights("joy=1.2"); }, "between 0 and 1");
    expect_invalid([] { parse_pose_weights("joy=-0.1"); }, "between 0 and 1");
    expect_invalid([] { parse_pose_weights("joy=0.1,joy=0.2"); }, "given twice");
}

TEST(Timeline, UnknownPoseIsAnErrorAgainstTheBasis) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto& b = subject(model).basis;
    const Timeline t = parse_timeline(R"({"keys": [{"t": 0, "weights": {"joy": 0, "smirk": 0.2}}]})");
    expect_invalid([&] { pose_indices(b, timeline_poses(t)); }, "unknown pose 'smirk'");
}

TEST(Transfer, ToItselfAndToARigidlyMovedCopyIsExact) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto& s = subject(model);
    const Eigen::Isometry3d T = Eigen::Translation3d(4, -7, 12) * Eigen::AngleAxisd(0.08, Eigen::Vector3d(1, 2, 3).normalized());
    const TransferResult r = transfer_poses(s.basis, moved(T, s.basis.neutral));
    EXPECT_LE((r.scale - Eigen::Vector3d::Ones()).cwiseAbs().maxCoeff(), 1e-9);
    for (std::size_t k = 0; k < s.poses.size(); ++k)
        EXPECT_LE(max_abs(interpolate(r.target, s.basis.names[k], 1.0) - moved(T, s.poses[k])), 1e-8) << s.basis.names[k];
}

TEST(Transfer, ScaledCopyIsExactOnlyWithTargetOverBase) {
    // The check behind the paper's equations (4)-(6): a face scaled by s makes displacements scaled by s.
    FACESTATION_REQUIRE_MODEL(model);
    const auto& s = subject(model);
    const double k = 1.15;
    const Eigen::Isometry3d T = Eigen::Translation3d(-3, 2, 5) * Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY());
    const Positions target = moved(T, k * s.basis.neutral);
    double err[3] = {0, 0, 0};
    const BoxRatio ratios[3] = {BoxRatio::kTargetOverBase, BoxRatio::kNone, BoxRatio::kBaseOverTarget};
    for (int m = 0; m < 3; ++m) {
        TransferOptions o;
        o.ratio = ratios[m];
        const TransferResult r = transfer_poses(s.basis, target, o);
        err[m] = max_abs(interpolate(r.target, "joy", 1.0) - moved(T, k * s.poses[0]));
    }
    EXPECT_LE(err[0], 1e-8);
    EXPECT_GT(err[1], 0.1);
    EXPECT_GT(err[2], err[1]);
}

TEST(Transfer, BadInputGivesClearErrors) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto& b = subject(model).basis;
    expect_invalid([&] { transfer_poses(b, Positions::Zero(100, 3)); }, "the target has 100 vertices");
    PoseBasis small;
    small.neutral = Positions::Random(50, 3);
    expect_invalid([&] { transfer_poses(small, small.neutral); }, "needs the 9648-vertex corresponded mesh");
    TransferOptions all;
    all.fit = FitVertices::kAll;
    EXPECT_NO_THROW(transfer_poses(small, small.neutral, all));
    expect_invalid([] { average_pose_basis({}); }, "no subjects");
    PoseBasis lacking = b;
    lacking.names.resize(2);
    lacking.displacements.resize(2);
    expect_invalid([&] { average_pose_basis({b, lacking}); }, "subject 1 has no pose 'surprise'");
}

TEST(AverageBase, OfOneSubjectAndItsMovedCopyIsThatSubject) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto& b = subject(model).basis;
    PoseBasis copy = b;
    const Eigen::Isometry3d T = Eigen::Translation3d(10, 0, -4) * Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ());
    copy.neutral = moved(T, b.neutral);
    for (auto& M : copy.displacements) M = M * T.linear().transpose();
    const PoseBasis avg = average_pose_basis({b, copy});
    EXPECT_LE(max_abs(avg.neutral - b.neutral), 1e-8);
    for (std::size_t k = 0; k < b.names.size(); ++k) EXPECT_LE(max_abs(avg.displacements[k] - b.displacements[k]), 1e-8);
}

TEST(Caricature, OneIsTheSubjectZeroTheAverageTwoDoublesTheDifference) {
    FACESTATION_REQUIRE_MODEL(model);
    std::vector<Positions> faces;
    for (std::uint64_t seed = 711; seed < 716; ++seed) faces.push_back(make_subject(model, seed).basis.neutral);
    const Positions avg = average_face(faces);
    // Alignment first: copies of one face in three head poses average to that face, in the first one's frame.
    const Eigen::Isometry3d T1 = Eigen::Translation3d(8, 1, 3) * Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX());
    const Eigen::Isometry3d T2 = Eigen::Translation3d(-6, 9, 0) * Eigen::AngleAxisd(-0.08, Eigen::Vector3d::UnitY());
    EXPECT_LE(max_abs(average_face({faces[0], moved(T1, faces[0]), moved(T2, faces[0])}) - faces[0]), 1e-8);
    // A subject outside the set, turned and moved: results stay in its frame.
    const Eigen::Isometry3d T = Eigen::Translation3d(5, 5, -20) * Eigen::AngleAxisd(0.07, Eigen::Vector3d(0, 1, 1).normalized());
    const Positions v = moved(T, make_subject(model, 720).basis.neutral);
    EXPECT_LE(max_abs(caricature(v, avg, 1.0) - v), 1e-9);
    const Positions a = caricature(v, avg, 0.0);
    // alpha = 0 is the average up to a rigid motion (into the subject's frame).
    EXPECT_LE(max_abs(moved(fit_corresponded(a, avg, FitVertices::kAll), a) - avg), 1e-8);
    EXPECT_LE(max_abs(a - moved(T, avg)), 3.0);
    const Positions c = caricature(v, avg, 2.0);
    EXPECT_LE(max_abs((c - a) - 2.0 * (v - a)), 1e-9);
    const Positions anti = caricature(v, avg, -1.0);
    EXPECT_LE(max_abs((anti - a) + (v - a)), 1e-9);
    expect_invalid([&] { caricature(v, avg, std::nan("")); }, "finite");
    expect_invalid([&] { caricature(v, avg.topRows(100), 1.5); }, "the average 100");
    expect_invalid([&] { caricature(v, avg, Eigen::VectorXd::Ones(3)); }, "3 factors for 9648 vertices");
    expect_invalid([] { average_face({}); }, "no faces");
}

TEST(Caricature, RegionAlphasAreSmoothAndExactInsideARegion) {
    std::array<double, kFaceRegionCount> alpha{};
    alpha.fill(1.0);
    EXPECT_LE((region_alphas(alpha).array() - 1.0).abs().maxCoeff(), 1e-12);
    alpha[static_cast<int>(FaceRegion::kNose)] = 2.0;
    const Eigen::VectorXd a = region_alphas(alpha);
    ASSERT_EQ(a.size(), 9648);
    EXPECT_GE(a.minCoeff(), 1.0 - 1e-12);
    EXPECT_LE(a.maxCoeff(), 2.0 + 1e-12);
    const auto& regions = vertex_regions();
    int nose = 0, at_two = 0, elsewhere_changed = 0;
    for (Eigen::Index i = 0; i < a.size(); ++i) {
        if (regions[static_cast<std::size_t>(i)] == FaceRegion::kNose) {
            ++nose;
            at_two += std::abs(a(i) - 2.0) < 1e-12;
            EXPECT_GT(a(i), 1.0 + 1.0 / 3.0 - 1e-9) << "vertex " << i << " has the nose as its heaviest landmark";
        } else if (regions[static_cast<std::size_t>(i)] == FaceRegion::kForehead) {
            elsewhere_changed += a(i) > 1.0 + 1e-12;
        }
    }
    EXPECT_GT(at_two, 0);
    EXPECT_LT(at_two, nose);                // the border blends rather than jumps
    EXPECT_LT(elsewhere_changed, nose);     // only forehead vertices next to the nose bridge
}
