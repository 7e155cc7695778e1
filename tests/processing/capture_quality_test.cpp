// Each quality check triggered by the simulated behaviour it guards against, and quiet on a good scan.
#include <gtest/gtest.h>

#include <cstdio>

#include <map>

#include "facestation/processing/capture_quality.h"
#include "facestation/processing/pose_alignment.h"
#include "facestation/sim/person_scan.h"
#include "facestation/sim/simulated_operator.h"
#include "test_data.h"

using namespace facestation;
using namespace facestation::processing;

namespace {

// One scan through the station's own processing: raw mesh from the range image, the operator's
// landmarks on it, correspondence.
struct Processed {
    sim::PersonScan sim;
    ScanMesh mesh;
    CorrespondenceResult corr;
};

Processed process(Pose pose, const sim::ScannerOptions& scanner = {}, int index = 0) {
    const auto& model = default_face_model();
    static const sim::Person person = sim::make_person(model, 41);
    static const sim::AlbedoTexture albedo = sim::paint_albedo(model, person);
    Processed p{sim::scan_person(model, person, albedo, pose, index, scanner), {}, {}};
    p.mesh = mesh_from_range_image(p.sim.scan.scan.range, &p.sim.scan.scan.colour);
    p.corr = correspond(p.mesh.mesh, sim::place_landmarks(p.mesh.mesh, p.sim.truth.landmarks).landmarks);
    return p;
}

const Processed& neutral() {
    static const Processed n = process(Pose::kNeutral);
    return n;
}

QualityReport against_neutral(const std::string& pose_name, const Processed& p) {
    const auto& n = neutral();
    const PoseAlignment a = align_pose_to_neutral(p.corr.mesh.V, n.corr.mesh.V, n.mesh.mesh);
    return check_against_neutral(pose_name, displacement_matrix(p.corr.mesh.V, n.corr.mesh.V, a.expression_to_neutral), p.corr.mesh.V);
}

const QualityCheck& find(const QualityReport& r, const std::string& name) {
    for (const auto& c : r.checks)
        if (c.name == name) return c;
    throw std::runtime_error("no check " + name);
}

}  // namespace

TEST(CaptureQuality, AGoodNeutralScanPasses) {
    FACESTATION_REQUIRE_MODEL(model);
    (void)model;
    const auto& n = neutral();
    const QualityReport r = check_scan(n.sim.scan.scan.range, n.mesh, n.corr);
    EXPECT_TRUE(r.passed()) << r.reasons();
    EXPECT_EQ(r.reasons(), "");
}

TEST(CaptureQuality, DistanceOutOfTheWorkingRangeSaysWhichWay) {
    FACESTATION_REQUIRE_MODEL(model);
    (void)model;
    const auto& n = neutral();
    QualityOptions near_range;
    near_range.max_distance_mm = 1000.0;  // the person sits at 1.2 m: too far for this range
    const QualityReport r = check_scan(n.sim.scan.scan.range, n.mesh, n.corr, near_range);
    EXPECT_FALSE(find(r, "in_view").passed);
    EXPECT_NE(r.reasons().find("move closer"), std::string::npos) << r.reasons();
}

TEST(CaptureQuality, AFaceTooLargeForTheViewIsCutOff) {
    FACESTATION_REQUIRE_MODEL(model);
    sim::ScannerOptions tele;
    tele.lens = sim::Lens::kTele;  // 169 mm field of view at 1.2 m: the face does not fit
    const Processed p = process(Pose::kNeutral, tele);
    const QualityReport r = check_scan(p.sim.scan.scan.range, p.mesh, p.corr);
    EXPECT_FALSE(find(r, "in_view").passed) << r.reasons();
    EXPECT_NE(r.reasons().find("edge of the view"), std::string::npos);
}

TEST(CaptureQuality, DimLampsAndADarkRoomLoseCoverage) {
    FACESTATION_REQUIRE_MODEL(model);
    sim::ScannerOptions weak;
    weak.detection_threshold = 0.3;  // a weak laser return: much of the face drops out
    const Processed p = process(Pose::kNeutral, weak);
    const QualityReport r = check_scan(p.sim.scan.scan.range, p.mesh, p.corr);
    EXPECT_FALSE(r.passed());
    EXPECT_TRUE(!find(r, "coverage").passed || !find(r, "holes").passed) << r.reasons();
}

TEST(CaptureQuality, MotionDuringTheSweepFailsStillness) {
    FACESTATION_REQUIRE_MODEL(model);
    (void)model;
    const QualityCheck calm = find(against_neutral("neutral", process(Pose::kNeutral, {}, 1)), "stillness");
    EXPECT_TRUE(calm.passed) << calm.value;
    sim::ScannerOptions restless;
    restless.drift_speed_mm_s = 12.0;  // the head drifts 30 mm over the 2.5 s sweep
    restless.drift_rotation_deg_s = 2.0;
    // The drift's direction is random; drift along the line of sight only tilts the scan (a rigid
    // motion), so most, not all, restless scans are caught.
    int caught = 0;
    for (int index = 1; index <= 3; ++index) {
        const QualityCheck c = find(against_neutral("neutral", process(Pose::kNeutral, restless, index)), "stillness");
        std::printf("restless scan %d: shear %.2f mm\n", index, c.value);
        if (!c.passed) {
            ++caught;
            EXPECT_NE(c.reason.find("hold still"), std::string::npos);
        }
    }
    EXPECT_GE(caught, 2);
}

TEST(CaptureQuality, AnExpressionMustChangeTheFace) {
    FACESTATION_REQUIRE_MODEL(model);
    (void)model;
    for (const auto& [name, pose] : std::map<std::string, Pose>{{"joy", Pose::kJoy}, {"surprise", Pose::kSurprise}}) {
        const QualityReport r = against_neutral(name, process(pose));
        EXPECT_TRUE(find(r, "expression_change").passed) << name << ": " << r.reasons();
    }
    // A neutral face offered as joy is refused.
    const QualityCheck c = find(against_neutral("joy", process(Pose::kNeutral, {}, 2)), "expression_change");
    EXPECT_FALSE(c.passed) << c.value;
}

TEST(CaptureQuality, EyesClosedIsChecked) {
    FACESTATION_REQUIRE_MODEL(model);
    (void)model;
    const QualityCheck closed = find(against_neutral("eyes_closed", process(Pose::kEyesClosed)), "eyes_closed");
    EXPECT_TRUE(closed.passed) << closed.value;
    const QualityCheck c = find(against_neutral("eyes_closed", process(Pose::kNeutral, {}, 3)), "eyes_closed");
    EXPECT_FALSE(c.passed) << c.value;
    EXPECT_NE(c.reason.find("close your eyes"), std::string::npos);
}
