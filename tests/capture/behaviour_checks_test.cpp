// Each quality check meets the simulated behaviour it guards against: a person who
// moves during the sweep fails "stillness", a blink fails "eyes_open", a faint expression fails
// "expression_change", and a person who holds still passes every check. The scans come from the
// simulated subject (sim/simulated_subject.h) with its behaviour forced; the checks are the pipeline's.
#include <gtest/gtest.h>

#include <cstdio>

#include "../processing/test_data.h"
#include "facestation/processing/pipeline.h"
#include "facestation/sim/simulated_operator.h"
#include "facestation/sim/simulated_subject.h"

namespace facestation {
namespace {

processing::CorrespondedScan scan_as(sim::SimulatedSubject& subject, const std::string& pose) {
    subject.take_pose(pose);
    const sim::PersonScan s = subject.scan(sim::ScannerOptions{});
    processing::PoseScan p{pose, s.scan.scan.range, s.scan.scan.colour, {}};
    const auto raw = processing::mesh_from_range_image(p.range);
    p.landmarks = sim::place_landmarks(raw.mesh, s.truth.landmarks).landmarks;
    return processing::correspond_scan(p);
}

const processing::QualityCheck* find(const processing::QualityReport& r, const std::string& name) {
    for (const auto& c : r.checks)
        if (c.name == name) return &c;
    return nullptr;
}

processing::QualityReport judge(const processing::FaceModel& model, std::uint64_t seed, sim::Behaviour behaviour, const std::string& pose) {
    sim::SubjectScript still;
    still.force = sim::Behaviour::kStill;
    sim::SimulatedSubject calm(model, seed, still);
    const auto neutral = scan_as(calm, "neutral");
    sim::SubjectScript script;
    script.force = behaviour;
    sim::SimulatedSubject subject(model, seed, script);
    const auto scan = scan_as(subject, pose);
    processing::QualityReport report = scan.quality;
    if (pose != "neutral") {
        const auto related = processing::relate_to_neutral(scan, neutral);
        report.merge(related.quality);
    }
    std::printf("seed %llu %-11s %-10s", static_cast<unsigned long long>(seed), pose.c_str(), std::string(sim::behaviour_name(behaviour)).c_str());
    for (const auto& c : report.checks) std::printf(" %s=%.2f%s", c.name.c_str(), c.value, c.passed ? "" : "!");
    std::printf("\n");
    return report;
}

TEST(BehaviourChecks, StillPersonPassesEveryCheck) {
    FACESTATION_REQUIRE_MODEL(model);
    for (const char* pose : {"neutral", "joy", "sadness", "fear", "anger", "surprise", "disgust", "eyes_closed"}) {
        const auto r = judge(model, 31, sim::Behaviour::kStill, pose);
        EXPECT_TRUE(r.passed()) << pose << ": " << r.reasons();
    }
}

TEST(BehaviourChecks, MovingDuringTheSweepFailsStillness) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto r = judge(model, 32, sim::Behaviour::kMoves, "anger");
    const auto* c = find(r, "stillness");
    ASSERT_NE(c, nullptr);
    EXPECT_FALSE(c->passed) << "stable regions moved " << c->value << " mm";
    EXPECT_NE(c->reason.find("hold still"), std::string::npos);
}

TEST(BehaviourChecks, BlinkFailsEyesOpen) {
    FACESTATION_REQUIRE_MODEL(model);
    for (const char* pose : {"neutral", "joy"}) {
        const auto r = judge(model, 33, sim::Behaviour::kBlinks, pose);
        const auto* c = find(r, "eyes_open");
        ASSERT_NE(c, nullptr) << pose;
        EXPECT_FALSE(c->passed) << pose << ": lid gap " << c->value << " mm";
        EXPECT_NE(c->reason.find("keep your eyes open"), std::string::npos) << c->reason;
    }
}

TEST(BehaviourChecks, FaintExpressionFailsExpressionChange) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto r = judge(model, 34, sim::Behaviour::kUnderActs, "surprise");
    const auto* c = find(r, "expression_change");
    ASSERT_NE(c, nullptr);
    EXPECT_FALSE(c->passed) << c->value << " mm";
    EXPECT_NE(c->reason.find("show the expression more"), std::string::npos);
}

}  // namespace
}  // namespace facestation
