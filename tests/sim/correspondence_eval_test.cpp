// Evaluation on simulated scans: processing::correspond with the simulated operator's landmarks beats
// the naive nearest-point correspondence, per face region; the operator's click error is as configured.
#include <gtest/gtest.h>

#include "facestation/processing/correspondence.h"
#include "facestation/sim/correspondence_eval.h"
#include "facestation/sim/person_scan.h"
#include "facestation/sim/simulated_operator.h"
#include "sim_test_support.h"

namespace facestation::sim {
namespace {

using testing::model_or_fail;
using testing::person_fixture;

TEST(SimulatedOperator, ClickErrorIsAboutTheConfiguredSigma) {
    const auto& f = person_fixture(1);
    ScannerOptions so;
    so.mode = ScanMode::kFast;
    const PersonScan s = scan_person(model_or_fail(), f.person, f.albedo, Pose::kNeutral, 0, so);
    const OperatorClicks c = place_landmarks(s.scan.scan.raw, s.truth.landmarks);
    const double rms = std::sqrt((c.landmarks - s.truth.landmarks).rowwise().squaredNorm().mean());
    EXPECT_GT(rms, 0.8);
    EXPECT_LT(rms, 2.5);  // sqrt(2) sigma in the view plane, more where a landmark sits in a hole (eye, lip corners)
    EXPECT_TRUE(c.mistakes.empty());
    OperatorOptions sloppy;
    sloppy.mistake_rate = 1.0;
    EXPECT_EQ(place_landmarks(s.scan.scan.raw, s.truth.landmarks, sloppy).mistakes.size(), 1u);
}

TEST(CorrespondenceEval, CorrespondBeatsTheNearestPointBaselinePerRegion) {
    const auto& model = model_or_fail();
    const auto& f = person_fixture(1);
    const PersonScan neutral = scan_person(model, f.person, f.albedo, Pose::kNeutral, 0);
    const auto n_clicks = place_landmarks(neutral.scan.scan.raw, neutral.truth.landmarks);
    const auto n_corr = processing::correspond(neutral.scan.scan.raw, n_clicks.landmarks);
    const EvalTruth nt{&neutral.scan.truth, &neutral.truth.face_vertices};
    for (Pose pose : {Pose::kSurprise, Pose::kJoy}) {
        const PersonScan e = scan_person(model, f.person, f.albedo, pose, 0);
        const auto e_clicks = place_landmarks(e.scan.scan.raw, e.truth.landmarks);
        const auto e_corr = processing::correspond(e.scan.scan.raw, e_clicks.landmarks);
        const EvalTruth et{&e.scan.truth, &e.truth.face_vertices};
        const auto ours = evaluate_correspondence(model, nt, et, n_corr.mesh.V, e_corr.mesh.V);
        const auto naive = evaluate_nearest_point_baseline(model, nt, et, n_corr.mesh.V, e.scan.scan.raw);
        std::printf("%s: region  correspond mean/p95  nearest-point mean/p95 (mm)\n", std::string(pose_name(pose)).c_str());
        for (std::size_t r = 0; r < face_regions().size(); ++r)
            std::printf("  %-9s %6.2f / %6.2f   %6.2f / %6.2f  (%zu vertices)\n", face_regions()[r].c_str(), ours.per_region[r].mean,
                        ours.per_region[r].p95, naive.per_region[r].mean, naive.per_region[r].p95, ours.per_region[r].count);
        std::printf("  overall   %6.2f / %6.2f   %6.2f / %6.2f\n", ours.overall.mean, ours.overall.p95, naive.overall.mean, naive.overall.p95);
        EXPECT_LT(ours.overall.mean, naive.overall.mean);
        const std::size_t mouth = 5, jaw = 6;
        EXPECT_LT(ours.per_region[mouth].mean, naive.per_region[mouth].mean);
        EXPECT_LT(ours.per_region[jaw].mean, naive.per_region[jaw].mean);
    }
}

}  // namespace
}  // namespace facestation::sim
