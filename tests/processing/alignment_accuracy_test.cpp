// Alignment of expression scans to the neutral against the simulator's true head poses (at mid-sweep),
// 2 people (seeds 51, 52) x 6 expressions. Error = rotation angle of (estimate x truth^-1), and how far
// that moves the neutral's nose tip. Methods:
//   stable      the 1,000 vertices this expression moves least (processing/data/expression_motion.txt,
//               made from other simulated people), robust ICP: the station's default
//   pooled      the same, the expression not named (the table pooled over all six)
//   landmark    the earlier mask (forehead, temple and nose-bridge landmarks), PCL's ICP
//   whole face  all 9,648 vertices, PCL's ICP: the baseline, pulled away by the jaw, lips and brows
// "Held still" is a seated person with a head rest: drift 0.3 mm/s and 0.06 deg/s during the 2.5 s FINE
// sweep; "default" is the simulator's 1.5 mm/s and 0.3 deg/s, which shears each scan by ~3.8 mm over
// the sweep in a way no rigid motion undoes. Measured (deg / mm, mean of the two people):
//
//   held still   stable        pooled        landmark      whole face
//   joy          0.28 / 0.12   0.61 / 0.26   0.30 / 0.30   2.14 / 1.57
//   sadness      0.17 / 0.27   0.27 / 0.54   0.59 / 0.62   0.57 / 0.86
//   surprise     0.32 / 0.39   0.71 / 0.98   2.21 / 1.17   1.55 / 1.79
//   fear         0.21 / 0.48   0.19 / 0.88   0.93 / 0.56   1.39 / 1.08
//   anger        0.26 / 0.19   0.38 / 0.37   0.92 / 1.07   0.25 / 0.36
//   disgust      0.24 / 0.36   0.47 / 1.28   0.67 / 0.73   0.70 / 2.04
//   mean         0.24 / 0.30   0.44 / 0.72   0.94 / 0.74   1.10 / 1.28
//
//   default      stable        pooled        landmark      whole face
//   joy          0.60 / 0.50   0.53 / 0.40   0.76 / 0.62   1.79 / 1.61
//   sadness      0.42 / 0.92   0.81 / 1.06   0.45 / 1.01   1.31 / 1.17
//   surprise     0.75 / 0.84   1.02 / 1.41   1.83 / 1.67   1.35 / 2.18
//   fear         0.53 / 0.98   0.43 / 1.25   0.91 / 1.11   1.06 / 1.40
//   anger        0.91 / 0.53   0.71 / 0.59   1.03 / 1.00   0.72 / 0.49
//   disgust      0.40 / 1.26   0.95 / 1.59   1.43 / 0.99   1.38 / 2.49
//   mean         0.60 / 0.84   0.74 / 1.05   1.07 / 1.07   1.27 / 1.56
//
// The station's target (<= 0.5 deg and <= 0.5 mm mean, better than whole-face ICP) is asserted for the
// held-still case; the default drift has regression bounds. The test prints the table it measured.
// (Choosing the vertices by their true residual instead, under 0.3 mm, a robust ICP of this kind reached
// 0.10 deg / 0.19 mm held still: what is left is skin the expression moved, not the ICP itself.)
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <future>
#include <string>
#include <utility>

#include "facestation/processing/base_face.h"
#include "facestation/processing/correspondence.h"
#include "facestation/processing/pose_alignment.h"
#include "facestation/processing/scan_mesh.h"
#include "facestation/sim/person_scan.h"
#include "facestation/sim/simulated_operator.h"
#include "test_data.h"

using namespace facestation;
using namespace facestation::processing;

namespace {

struct Method {
    const char* name;
    PoseAlignmentOptions options;
    bool knows_expression;
};

std::vector<Method> methods() {
    std::vector<Method> out(4);
    out[0] = {"stable", {}, true};
    out[1] = {"pooled", {}, false};
    out[2].name = "landmark";
    out[2].options.mask = AlignmentMask::kLandmarkRegions;
    out[2].options.method = IcpMethod::kPcl;
    out[3].name = "whole face";
    out[3].options.mask = AlignmentMask::kWholeFace;
    out[3].options.method = IcpMethod::kPcl;
    return out;
}

struct Errors {
    std::vector<std::array<double, 2>> mean;  // per method: deg, mm
    int unconverged = 0;                      // robust ICP runs stopped by the iteration limit
};

// Mean errors per method over 2 people x 6 expressions, with the per-expression table printed.
Errors measure(const FaceModel& model, const char* label, double drift_mm_s, double drift_deg_s) {
    const Pose poses[] = {Pose::kJoy, Pose::kSadness, Pose::kSurprise, Pose::kFear, Pose::kAnger, Pose::kDisgust};
    sim::ScannerOptions scanner;
    scanner.drift_speed_mm_s = drift_mm_s;
    scanner.drift_rotation_deg_s = drift_deg_s;
    const auto ms = methods();
    using Table = std::vector<std::vector<std::array<double, 2>>>;  // [expression][method][deg, mm]
    // One person per thread (2 cores; everything shared is built once, thread-safely).
    const auto person_errors = [&](std::uint64_t seed) {
        Table sum(6, std::vector<std::array<double, 2>>(ms.size(), {0.0, 0.0}));
        int unconverged = 0;
        const sim::Person person = sim::make_person(model, seed);
        const sim::AlbedoTexture albedo = sim::paint_albedo(model, person);
        const sim::PersonScan ns = sim::scan_person(model, person, albedo, Pose::kNeutral, 0, scanner);
        const ScanMesh nm = mesh_from_range_image(ns.scan.scan.range, &ns.scan.scan.colour);
        const auto nc = correspond(nm.mesh, sim::place_landmarks(nm.mesh, ns.truth.landmarks).landmarks);
        const Eigen::Vector3d nose = nc.mesh.V.row(*base_face().index_of("nose_tip")).transpose();
        for (std::size_t e = 0; e < 6; ++e) {
            const sim::PersonScan es = sim::scan_person(model, person, albedo, poses[e], 0, scanner);
            const ScanMesh em = mesh_from_range_image(es.scan.scan.range, &es.scan.scan.colour);
            const auto ec = correspond(em.mesh, sim::place_landmarks(em.mesh, es.truth.landmarks).landmarks);
            // The true rigid motion from the expression scan's frame to the neutral's, at mid-sweep.
            const Eigen::Isometry3d truth = ns.scan.truth.pose_at_row(0.5 * ns.scan.truth.height) *
                                            es.scan.truth.pose_at_row(0.5 * es.scan.truth.height).inverse();
            for (std::size_t m = 0; m < ms.size(); ++m) {
                PoseAlignmentOptions options = ms[m].options;
                if (ms[m].knows_expression) options.expression = poses[e];
                const auto a = align_pose_to_neutral(ec.mesh.V, nc.mesh.V, nm.mesh, options);
                if (options.method == IcpMethod::kRobust && !a.converged) ++unconverged;
                const Eigen::Isometry3d error = a.expression_to_neutral * truth.inverse();
                sum[e][m][0] += rotation_angle_deg(error);
                sum[e][m][1] += (error * nose - nose).norm();
            }
        }
        return std::pair{sum, unconverged};
    };
    auto second = std::async(std::launch::async, person_errors, 52u);
    auto [sum, unconverged] = person_errors(51u);
    const auto [other, other_unconverged] = second.get();
    for (std::size_t e = 0; e < 6; ++e)
        for (std::size_t m = 0; m < ms.size(); ++m)
            for (int k = 0; k < 2; ++k) sum[e][m][static_cast<std::size_t>(k)] += other[e][m][static_cast<std::size_t>(k)];
    const char* names[] = {"joy", "sadness", "surprise", "fear", "anger", "disgust"};
    Errors out;
    out.mean.assign(ms.size(), {0.0, 0.0});
    out.unconverged = unconverged + other_unconverged;
    std::printf("//   %-12s", label);
    for (const auto& m : ms) std::printf(" %-13s", m.name);
    std::printf("\n");
    for (std::size_t e = 0; e < 6; ++e) {
        std::printf("//   %-12s", names[e]);
        for (std::size_t m = 0; m < ms.size(); ++m) {
            const double r = sum[e][m][0] / 2.0, t = sum[e][m][1] / 2.0;
            out.mean[m][0] += r / 6.0;
            out.mean[m][1] += t / 6.0;
            std::printf(" %4.2f / %4.2f  ", r, t);
        }
        std::printf("\n");
    }
    std::printf("//   %-12s", "mean");
    for (const auto& m : out.mean) std::printf(" %4.2f / %4.2f  ", m[0], m[1]);
    std::printf("\n");
    std::printf("robust ICP runs stopped by the iteration limit: %d of 24\n", out.unconverged);
    std::fflush(stdout);
    return out;
}

}  // namespace

TEST(AlignmentAccuracy, HeldStillStableMaskMeetsTheTargetAndBeatsWholeFaceIcp) {
    FACESTATION_REQUIRE_MODEL(model);
    const Errors e = measure(model, "held still", 0.3, 0.06);
    EXPECT_LE(e.mean[0][0], 0.5) << "stable mask, deg (measured 0.24)";
    EXPECT_LE(e.mean[0][1], 0.5) << "stable mask, mm at the nose tip (measured 0.30)";
    EXPECT_EQ(e.unconverged, 0);
    EXPECT_LT(e.mean[0][0], e.mean[3][0]) << "the stable mask should beat whole-face ICP (deg)";
    EXPECT_LT(e.mean[0][1], e.mean[3][1]) << "the stable mask should beat whole-face ICP (mm)";
    // Without the expression's name the pooled table still beats the earlier forehead mask.
    EXPECT_LT(e.mean[1][0] + e.mean[1][1], e.mean[2][0] + e.mean[2][1]);
}

TEST(AlignmentAccuracy, DefaultDriftRegressionBounds) {
    FACESTATION_REQUIRE_MODEL(model);
    const Errors e = measure(model, "default", 1.5, 0.3);
    EXPECT_LE(e.mean[0][0], 0.75) << "stable mask, deg (measured 0.60)";
    EXPECT_LE(e.mean[0][1], 1.0) << "stable mask, mm at the nose tip (measured 0.84)";
    EXPECT_LT(e.mean[0][0] + e.mean[0][1], e.mean[3][0] + e.mean[3][1]) << "the stable mask should beat whole-face ICP";
}
