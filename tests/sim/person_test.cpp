// The population model: seeded people, personal expression styles, scan-to-scan variation.
#include <gtest/gtest.h>

#include "facestation/sim/person.h"
#include "sim_test_support.h"

namespace facestation::sim {
namespace {

using testing::model_or_fail;

TEST(Person, SameSeedGivesTheSamePerson) {
    const auto& model = model_or_fail();
    const Person a = make_person(model, 5), b = make_person(model, 5);
    EXPECT_EQ(a.identity_weights, b.identity_weights);
    EXPECT_EQ(a.style.pose_weights[1], b.style.pose_weights[1]);
    EXPECT_EQ(a.appearance.texture_seed, b.appearance.texture_seed);
}

TEST(Person, DifferentSeedsGiveDifferentPeopleAndStyles) {
    const auto& model = model_or_fail();
    const Person a = make_person(model, 5), b = make_person(model, 6);
    EXPECT_NE(a.identity_weights, b.identity_weights);
    const auto joy = static_cast<std::size_t>(Pose::kJoy);
    EXPECT_GT((a.style.pose_weights[joy] - b.style.pose_weights[joy]).norm(), 0.05);
    EXPECT_NE(a.style.axis_scale, b.style.axis_scale);
}

TEST(Person, SmileIsPersonalNotTheSharedDelta) {
    // The trap for evaluation: the same weights on two people must not give the same displacement.
    const auto& model = model_or_fail();
    const Person a = make_person(model, 5), b = make_person(model, 6);
    Eigen::VectorXd w = Eigen::VectorXd::Zero(model.expression_count());
    w(*model.expression_index("mouthSmile_L")) = 1.0;
    const Positions da = person_vertices(model, a, w) - person_vertices(model, a, Eigen::VectorXd());
    const Positions db = person_vertices(model, b, w) - person_vertices(model, b, Eigen::VectorXd());
    EXPECT_GT((da - db).rowwise().norm().maxCoeff(), 1.0);  // mm
}

TEST(Person, HeadMovesBetweenScansWithinLimits) {
    const auto& model = model_or_fail();
    const Person p = make_person(model, 5);
    const Eigen::Vector3d pivot = head_pivot(model);
    double largest_angle = 0.0;
    for (int i = 0; i < 20; ++i) {
        const ScanVariation v = scan_variation(model, p, Pose::kNeutral, i);
        const double angle = Eigen::AngleAxisd(v.head_offset.linear()).angle() * 180.0 / 3.14159265358979323846;
        largest_angle = std::max(largest_angle, angle);
        EXPECT_LE(angle, 5.0 + 1e-9);
        EXPECT_LE((v.head_offset * pivot - pivot).norm(), 10.0 + 1e-9);
    }
    EXPECT_GT(largest_angle, 1.0);
}

TEST(Person, NeutralVariesSlightlyFromScanToScan) {
    const auto& model = model_or_fail();
    const Person p = make_person(model, 5);
    const auto a = scan_variation(model, p, Pose::kNeutral, 0), b = scan_variation(model, p, Pose::kNeutral, 1);
    EXPECT_GT((a.expression_weights - b.expression_weights).norm(), 0.0);
    EXPECT_LT(a.expression_weights.maxCoeff(), 0.2);
}

TEST(Person, BadOptionsAreRejected) {
    const auto& model = model_or_fail();
    PersonOptions o;
    o.identity_sigma = -1;
    EXPECT_THROW(make_person(model, 1, o), Error);
}

}  // namespace
}  // namespace facestation::sim
