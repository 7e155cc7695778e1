// The simulated VIVID 910: determinism, sample counts, noise model, dropouts and occlusion holes,
// expression differences, bad parameters, the range image format.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "facestation/core/mesh_io.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/surface_query.h"
#include "facestation/sim/ict_landmarks.h"
#include "facestation/core/image_io.h"
#include "facestation/sim/person_scan.h"
#include "facestation/core/range_image_io.h"
#include "sim_test_support.h"

namespace facestation::sim {
namespace {

using testing::model_or_fail;
using testing::person_fixture;

const PersonScan& default_scan(Pose pose) {
    static std::map<Pose, std::unique_ptr<PersonScan>> cache;
    auto& slot = cache[pose];
    if (!slot) {
        const auto& f = person_fixture(1);
        slot = std::make_unique<PersonScan>(scan_person(model_or_fail(), f.person, f.albedo, pose, 0));
    }
    return *slot;
}

Eigen::Vector3d landmark_rest(const char* name) {
    const Positions L = true_landmarks(model_or_fail().neutral);
    return L.row(*processing::base_face().index_of(name)).transpose();
}

// Rest position (model mean neutral) of the material point a model triangle + barycentric names.
Eigen::Vector3d rest_point(int triangle, const Eigen::Vector3d& w) {
    const auto& m = model_or_fail();
    return w(0) * m.neutral.row(m.triangles(triangle, 0)).transpose() + w(1) * m.neutral.row(m.triangles(triangle, 1)).transpose() +
           w(2) * m.neutral.row(m.triangles(triangle, 2)).transpose();
}

TEST(Scanner, SameSeedSameBytesAnyThreadCount) {
    const auto& f = person_fixture(1);
    ScannerOptions o;
    o.mode = ScanMode::kFast;
    o.threads = 1;
    const PersonScan a = scan_person(model_or_fail(), f.person, f.albedo, Pose::kJoy, 0, o);
    o.threads = 2;
    const PersonScan b = scan_person(model_or_fail(), f.person, f.albedo, Pose::kJoy, 0, o);
    EXPECT_EQ(encode_range_image(a.scan.scan.range), encode_range_image(b.scan.scan.range));
    EXPECT_EQ(a.scan.scan.colour.rgb, b.scan.scan.colour.rgb);
    EXPECT_EQ(a.scan.scan.raw.F, b.scan.scan.raw.F);
}

TEST(Scanner, DifferentSeedsDiffer) {
    const auto& f1 = person_fixture(1);
    const auto& f2 = person_fixture(2);
    ScannerOptions o;
    o.mode = ScanMode::kFast;
    const PersonScan a = scan_person(model_or_fail(), f1.person, f1.albedo, Pose::kNeutral, 0, o);
    const PersonScan b = scan_person(model_or_fail(), f2.person, f2.albedo, Pose::kNeutral, 0, o);
    EXPECT_NE(encode_range_image(a.scan.scan.range), encode_range_image(b.scan.scan.range));
    o.seed = 99;  // same person, other scanner noise
    const PersonScan c = scan_person(model_or_fail(), f1.person, f1.albedo, Pose::kNeutral, 0, o);
    EXPECT_NE(encode_range_image(a.scan.scan.range), encode_range_image(c.scan.scan.range));
}

TEST(Scanner, DefaultConfigurationGivesAboutSixtyThousandFaceVertices) {
    for (std::uint64_t seed : {1, 2, 3}) {
        const auto& f = person_fixture(seed);
        const PersonScan s = scan_person(model_or_fail(), f.person, f.albedo, Pose::kNeutral, 0);
        const auto n = s.scan.scan.raw.V.rows();
        EXPECT_GE(n, 40000) << "seed " << seed;
        EXPECT_LE(n, 80000) << "seed " << seed;
        EXPECT_EQ(s.scan.scan.range.width, 640);
        EXPECT_EQ(s.scan.scan.colour.width, 640);
        EXPECT_EQ(s.scan.truth.vertex_triangle.size(), static_cast<std::size_t>(n));
        validate_mesh(s.scan.scan.raw, "simulated scan");
    }
}

TEST(Scanner, FastHasAQuarterOfFinesSamples) {
    const auto& f = person_fixture(1);
    ScannerOptions o;
    o.mode = ScanMode::kFast;
    const PersonScan fast = scan_person(model_or_fail(), f.person, f.albedo, Pose::kNeutral, 0, o);
    const PersonScan& fine = default_scan(Pose::kNeutral);
    EXPECT_EQ(fast.scan.scan.range.valid.size() * 4, fine.scan.scan.range.valid.size());
    const double ratio = static_cast<double>(fast.scan.scan.range.valid_count()) / static_cast<double>(fine.scan.scan.range.valid_count());
    EXPECT_NEAR(ratio, 0.25, 0.03);
    EXPECT_EQ(fast.scan.scan.colour.width, 640);  // colour stays 640 x 480
}

TEST(Scanner, DepthNoiseOnAFlatPlateMatchesTheModel) {
    // A matte plate 1.2 m in front of the scanner, facing it; no head drift.
    ScanTarget plate;
    plate.V.resize(4, 3);
    plate.V << -200, -200, 0, 200, -200, 0, 200, 200, 0, -200, 200, 0;
    plate.F.resize(2, 3);
    plate.F << 0, 1, 2, 0, 2, 3;
    plate.triangle_id = {0, 1};
    plate.material = {0, 0};
    plate.raw_region = {1, 1};
    SurfaceMaterial m;
    m.noise_factor = 4.0;
    plate.materials = {m};
    plate.corner_uv = TexCoords::Zero(6, 2);
    ScannerOptions o;
    o.drift_speed_mm_s = 0.0;
    o.drift_rotation_deg_s = 0.0;
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.translation() = Eigen::Vector3d(0, 0, -1200);
    const SimulatedScan s = simulate_scan(plate, pose, o);
    double sum_sq = 0.0, expected_sq = 0.0;
    int n = 0;
    for (int row = 200; row < 280; ++row)
        for (int col = 280; col < 360; ++col) {
            const std::size_t p = s.scan.range.pixel(row, col);
            ASSERT_TRUE(s.scan.range.valid[p]);
            const Eigen::Vector3d x(s.scan.range.xyz[3 * p], s.scan.range.xyz[3 * p + 1], s.scan.range.xyz[3 * p + 2]);
            const double dz = -x.z() - 1200.0;
            const Eigen::Vector3d to_laser = (Eigen::Vector3d(0, o.baseline_mm, 0) - x).normalized();
            const double sigma = o.precision_mm * 4.0 * (25.0 / 14.0) * 4.0 / to_laser.z();
            sum_sq += dz * dz;
            expected_sq += sigma * sigma;
            ++n;
        }
    const double measured = std::sqrt(sum_sq / n), expected = std::sqrt(expected_sq / n);
    std::printf("flat plate at 1.2 m, MIDDLE, k = 4: measured sigma %.4f mm, model %.4f mm\n", measured, expected);
    EXPECT_NEAR(measured / expected, 1.0, 0.2);
}

TEST(Scanner, DarkBrowsLeaveHoles) {
    // The first dark-haired person of the population (blond brows do return the laser).
    std::uint64_t seed = 1;
    while (person_fixture(seed).person.appearance.hair_laser > 0.1) ++seed;
    const auto& f = person_fixture(seed);
    const PersonScan s = scan_person(model_or_fail(), f.person, f.albedo, Pose::kNeutral, 0);
    int in_brow = 0, dark = 0;
    for (std::size_t p = 0; p < s.scan.truth.pixel_status.size(); ++p) {
        const int tri = s.scan.truth.pixel_triangle[p];
        if (tri < 0) continue;
        const Eigen::Vector3d c = rest_point(tri, Eigen::Vector3d::Constant(1.0 / 3.0));
        if ((c - landmark_rest("brow_middle_l")).norm() < 2.0 || (c - landmark_rest("brow_middle_r")).norm() < 2.0) {
            ++in_brow;
            dark += s.scan.truth.pixel_status[p] == PixelStatus::kDark;
        }
    }
    std::printf("brow pixels: %d, dark dropouts: %d\n", in_brow, dark);
    ASSERT_GT(in_brow, 20);
    EXPECT_GT(dark, in_brow / 2);
}

TEST(Scanner, ObliqueHeadHidesTheCheekBehindTheNose) {
    const auto& model = model_or_fail();
    const auto& f = person_fixture(1);
    const ScanTarget target = make_face_target(model, f.person, f.albedo, Eigen::VectorXd());
    const Eigen::Isometry3d place = place_face(target.V, 1200.0);
    const Eigen::Vector3d c = head_pivot(model);
    auto measured_behind_nose = [&](double yaw_deg) {
        const Eigen::Isometry3d turn = Eigen::Translation3d(c) * Eigen::AngleAxisd(yaw_deg * 3.14159265358979323846 / 180.0, Eigen::Vector3d::UnitY()) * Eigen::Translation3d(-c);
        const SimulatedScan s = simulate_scan(target, place * turn);
        // Turning the face towards +x hides the subject's left (+x) side of the nose from the camera.
        const Eigen::Vector3d spot = landmark_rest("nose_ala_l") + Eigen::Vector3d(5.0, 0.0, -3.0);
        int n = 0;
        for (std::size_t v = 0; v < s.truth.vertex_triangle.size(); ++v)
            n += (rest_point(s.truth.vertex_triangle[v], s.truth.vertex_barycentric.row(static_cast<Eigen::Index>(v)).transpose()) - spot).norm() < 5.0;
        return n;
    };
    const int frontal = measured_behind_nose(0.0), oblique = measured_behind_nose(40.0);
    std::printf("samples behind the nose: frontal %d, head turned 40 degrees %d\n", frontal, oblique);
    EXPECT_GT(frontal, 50);
    EXPECT_LT(oblique, frontal / 4);
}

// Median distance (model frame, true poses removed) from the expression scan's vertices whose material
// point lies within 10 mm of a landmark to the neutral scan's surface.
double change_near(const PersonScan& neutral, const PersonScan& expr, const char* landmark) {
    Mesh n = neutral.scan.scan.raw;
    for (Eigen::Index v = 0; v < n.V.rows(); ++v) n.V.row(v) = neutral.scan.truth.to_model(n.V.row(v).transpose()).transpose();
    const processing::SurfaceQuery q(n.V, n.F);
    const Eigen::Vector3d spot = landmark_rest(landmark);
    std::vector<double> d;
    const auto& t = expr.scan.truth;
    for (std::size_t v = 0; v < t.vertex_triangle.size(); ++v) {
        if ((rest_point(t.vertex_triangle[v], t.vertex_barycentric.row(static_cast<Eigen::Index>(v)).transpose()) - spot).norm() > 10.0) continue;
        d.push_back(q.closest_point(t.to_model(expr.scan.scan.raw.V.row(static_cast<Eigen::Index>(v)).transpose()))->t);
    }
    if (d.empty()) return -1.0;
    std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
    return d[d.size() / 2];
}

TEST(Scanner, ExpressionsChangeTheFaceWhereTheyShould) {
    const PersonScan& n = default_scan(Pose::kNeutral);
    const PersonScan &surprise = default_scan(Pose::kSurprise), &joy = default_scan(Pose::kJoy), &sad = default_scan(Pose::kSadness);
    const double noise = 0.8;  // mm: skin noise at 1.2 m plus micro-variation
    // Surprise and sadness raise the brows, which legitimately moves the forehead skin; joy must not.
    EXPECT_LT(change_near(n, joy, "forehead_centre"), noise);
    for (const PersonScan* e : {&surprise, &joy, &sad}) EXPECT_LT(change_near(n, *e, "nose_bridge"), noise);
    std::printf("surprise: chin %.2f, lower lip %.2f; joy: lip corner %.2f, cheek %.2f; sadness: inner brow %.2f mm\n",
                change_near(n, surprise, "chin"), change_near(n, surprise, "lip_outer_lower_mid"), change_near(n, joy, "lip_inner_corner_l"),
                change_near(n, joy, "cheek_l"), change_near(n, sad, "brow_inner_l"));
    EXPECT_GT(change_near(n, surprise, "chin"), 2.0);
    EXPECT_GT(change_near(n, surprise, "lip_outer_lower_mid"), 2.0);
    EXPECT_GT(change_near(n, joy, "lip_inner_corner_l"), 1.0);
    EXPECT_GT(change_near(n, joy, "cheek_l"), noise);
    EXPECT_GT(change_near(n, sad, "brow_inner_l"), noise);
}

TEST(Scanner, BadParametersAreRejectedWithTheReason) {
    const auto& f = person_fixture(1);
    ScannerOptions o;
    o.distance_mm = 3000;
    try {
        scan_person(model_or_fail(), f.person, f.albedo, Pose::kNeutral, 0, o);
        FAIL() << "no error for 3000 mm";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
        EXPECT_NE(std::string(e.what()).find("distance"), std::string::npos) << e.what();
    }
    o = {};
    o.threads = 0;
    EXPECT_THROW(validate_scanner_options(o), Error);
    EXPECT_FALSE(parse_lens("fisheye").has_value());
}

TEST(RangeImageFile, RoundTripsBitExactAndRejectsTruncation) {
    const RangeImage& r = default_scan(Pose::kNeutral).scan.scan.range;
    const std::string bytes = encode_range_image(r);
    const RangeImage back = decode_range_image(bytes, "memory");
    EXPECT_EQ(encode_range_image(back), bytes);
    EXPECT_THROW(decode_range_image(bytes.substr(0, bytes.size() - 1), "memory"), Error);
}

}  // namespace
}  // namespace facestation::sim
