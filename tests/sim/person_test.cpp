// The population model: seeded people, personal expression styles, scan-to-scan variation.
#include <gtest/gtest.h>

#include "facestation/sim/person.h"
#include "facestation/sim/person_scan.h"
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
    const auto joy = seed_index(Pose::kJoy);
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

// The simulator numbers the poses itself (seed_index: its own order, not core's enrolment order), and
// every seed that depends on the pose is drawn from that number. Person 5's head offset and expression
// weights of scan 0 per pose, and one FAST surprise scan, as recorded: a pose numbered by another order
// draws another head and face, and a changed scan seed other depths.
TEST(Person, PoseSeedsKeepTheSimulatorsOwnNumbers) {
    static_assert(seed_index(Pose::kNeutral) == 0 && seed_index(Pose::kJoy) == 1 && seed_index(Pose::kSadness) == 2 &&
                  seed_index(Pose::kSurprise) == 3 && seed_index(Pose::kFear) == 4 && seed_index(Pose::kAnger) == 5 &&
                  seed_index(Pose::kDisgust) == 6 && seed_index(Pose::kEyesClosed) == 7);
    struct Recorded {
        Pose pose;
        double x, y, z, weights;
    };
    const Recorded recorded[] = {
        {Pose::kNeutral, 3.7129238530312674, 2.3092847519123438, 1.0898034221758088, 0.31558775305567677},
        {Pose::kJoy, 3.9889092993878519, -1.8387263685146067, -4.3069581372737034, 3.5370600639979646},
        {Pose::kSadness, 7.7153546736471181, -2.2798148850687028, -1.8737704282926977, 3.2368154762102161},
        {Pose::kSurprise, 4.0223379301002922, 4.6007078082836657, -5.5673249128341311, 5.9996874306225916},
        {Pose::kFear, 2.7397083289436539, -6.6227940993869723, 2.4203890847482654, 7.5510121811499316},
        {Pose::kAnger, 3.4334257898121301, 7.2180107387368295, -1.3908989914718006, 5.566976498348235},
        {Pose::kDisgust, -2.1689574977806361, 3.8160513951784765, 1.3550261576098102, 6.0329155553928384},
        {Pose::kEyesClosed, -3.900009680384811, -7.4592915732550154, -3.3105243814994481, 2.1722304191447606},
    };
    const auto& model = model_or_fail();
    const Person p = make_person(model, 5);
    for (const Recorded& r : recorded) {
        const ScanVariation v = scan_variation(model, p, r.pose, 0);
        EXPECT_NEAR(v.head_offset.translation().x(), r.x, 1e-9) << pose_name(r.pose);
        EXPECT_NEAR(v.head_offset.translation().y(), r.y, 1e-9) << pose_name(r.pose);
        EXPECT_NEAR(v.head_offset.translation().z(), r.z, 1e-9) << pose_name(r.pose);
        EXPECT_NEAR(v.expression_weights.sum(), r.weights, 1e-9) << pose_name(r.pose);
    }
    ScannerOptions o;
    o.mode = ScanMode::kFast;
    const PersonScan s = scan_person(model, p, paint_albedo(model, p), Pose::kSurprise, 0, o);
    double z = 0;
    for (std::size_t i = 0; i < s.scan.scan.range.valid.size(); ++i)
        if (s.scan.scan.range.valid[i]) z += s.scan.scan.range.xyz[3 * i + 2];
    EXPECT_EQ(s.scan.scan.range.valid_count(), 22355u);
    EXPECT_NEAR(z / 22355.0, -28586060.021850586 / 22355.0, 1e-6);  // mean depth, mm
    EXPECT_EQ(s.scan.scan.raw.V.rows(), 12888);
}

TEST(Person, BadOptionsAreRejected) {
    const auto& model = model_or_fail();
    PersonOptions o;
    o.identity_sigma = -1;
    EXPECT_THROW(make_person(model, 1, o), Error);
}

}  // namespace
}  // namespace facestation::sim
