// The bare correspondence in the method's reference conditions (no depth or colour noise, no drift,
// the model's plain expressions, exact landmarks) on simulated people held out from its tuning: the
// error against the simulator's truth, as `eval-correspondence --reference` measures it.
#include <gtest/gtest.h>

#include "facestation/processing/pipeline.h"
#include "facestation/sim/albedo.h"
#include "facestation/sim/correspondence_eval.h"
#include "facestation/sim/person_scan.h"
#include "facestation/sim/reference_conditions.h"
#include "test_data.h"

using namespace facestation;

namespace {

struct ReferenceFigures {
    std::vector<double> error;  // every vertex of every expression
    std::vector<int> region;
};

// People `seeds`, neutral and the six expressions, scanned in the reference conditions and corresponded
// from their true landmarks through the station's pipeline (range image -> raw mesh -> correspondence).
ReferenceFigures reference_errors(const processing::FaceModel& model, const std::vector<std::uint64_t>& seeds) {
    const sim::PersonOptions people = sim::plain_expression_options();
    const sim::ScannerOptions so = sim::reference_scanner_options();
    processing::PipelineOptions po;
    po.correspondence = processing::with_reference_rules(po.correspondence);
    po.correspondence.max_landmark_distance_mm = 15.0;  // true jaw landmarks may lie just off the scan
    ReferenceFigures out;
    for (const std::uint64_t seed : seeds) {
        const sim::Person person = sim::make_person(model, seed, people);
        const sim::AlbedoTexture albedo = sim::paint_albedo(model, person);
        const auto scan = [&](Pose pose) { return sim::scan_person(model, person, albedo, pose, 0, so, people); };
        const auto corresponded = [&](const sim::PersonScan& s) {
            processing::PoseScan ps{"scan", s.scan.scan.range, s.scan.scan.colour, s.truth.landmarks};
            return processing::correspond_scan(ps, po).correspondence.mesh.V;
        };
        const sim::PersonScan neutral = scan(Pose::kNeutral);
        const Positions neutral_V = corresponded(neutral);
        for (const Pose pose : sim::kAllPoses) {
            if (pose == Pose::kNeutral || pose == Pose::kEyesClosed) continue;
            const sim::PersonScan e = scan(pose);
            const auto ev = sim::evaluate_correspondence(model, {&neutral.scan.truth, &neutral.truth.face_vertices},
                                                         {&e.scan.truth, &e.truth.face_vertices}, neutral_V, corresponded(e));
            out.error.insert(out.error.end(), ev.error_mm.begin(), ev.error_mm.end());
            out.region.insert(out.region.end(), ev.region.begin(), ev.region.end());
        }
    }
    return out;
}

}  // namespace

TEST(CorrespondenceReference, HeldOutPeopleMeetTheMethodsReferenceFigure) {
    // People 7301, 7351 and 7400: three of the held-out seeds, never used for tuning (the tuning used
    // people 1-10). Limits: the goal of the method at its reference for the mean and p95 (0.88 mm, 2.8 mm;
    // an independent implementation measured 0.80 / 2.52). The goal's 0.5 % over 5 mm and its regions
    // within 15 % of the cheeks are not met yet (processing/README.md: the eye openings over the eyeball
    // and the closed neutral's inner lip); the limits here are the rules before this change (1.5 %
    // over 5 mm, brows at 2.1 x the cheeks on the tuning people; brows now 1.2 x), so a return to them fails.
    FACESTATION_REQUIRE_MODEL(model);
    const ReferenceFigures f = reference_errors(model, {7301, 7351, 7400});
    const DistanceStats s = summarise(f.error);
    std::size_t over = 0;
    for (const double e : f.error) over += e > 5.0 ? 1 : 0;
    const double over_share = static_cast<double>(over) / static_cast<double>(f.error.size());
    std::vector<std::vector<double>> per_region(sim::face_regions().size());
    for (std::size_t i = 0; i < f.error.size(); ++i) per_region[static_cast<std::size_t>(f.region[i])].push_back(f.error[i]);
    std::printf("reference conditions, people 7301 7351 7400: %.3f / %.2f mm, %.2f %% over 5 mm\n", s.mean, s.p95, 100.0 * over_share);
    std::vector<double> region_mean;
    for (std::size_t r = 0; r < per_region.size(); ++r) {
        region_mean.push_back(summarise(per_region[r]).mean);
        std::printf("  %-9s %.3f mm\n", sim::face_regions()[r].c_str(), region_mean.back());
    }
    RecordProperty("reference_mean_mm", std::to_string(s.mean));
    EXPECT_LE(s.mean, 0.88);
    EXPECT_LE(s.p95, 2.8);
    EXPECT_LE(over_share, 0.01);
    const double cheeks = region_mean[4];
    for (const std::size_t r : {std::size_t{1}, std::size_t{2}, std::size_t{5}, std::size_t{6}})
        EXPECT_LE(region_mean[r], 2.0 * cheeks) << sim::face_regions()[r] << " against the cheeks' " << cheeks << " mm";
    EXPECT_LE(region_mean[1], 1.4 * cheeks) << "brows: kept over their dropout since the landmarks stay off the rim";
}
