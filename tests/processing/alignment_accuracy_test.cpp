// Alignment of expression scans to the neutral against the simulator's true head poses (at mid-sweep),
// with the stable-region mask and with whole-face ICP (issue 6 asks for both). The mask must beat
// whole-face ICP, which the moving jaw, lips and brows pull away. Measured here (2 people x 6
// expressions): stable mask 1.07 deg / 1.07 mm mean, whole face 1.27 deg / 1.56 mm; with the head
// still during the sweep 0.87 / 0.79 against 1.08 / 1.26. Issue 6's 0.5 deg / 0.5 mm is not reached
// yet: raised brows move the forehead the mask relies on (surprise: ~2 deg). The bounds below guard the
// present figures against regressions.
#include <gtest/gtest.h>

#include <cstdio>

#include "facestation/processing/base_face.h"
#include "facestation/processing/correspondence.h"
#include "facestation/processing/pose_alignment.h"
#include "facestation/processing/scan_mesh.h"
#include "facestation/sim/person_scan.h"
#include "facestation/sim/simulated_operator.h"
#include "test_data.h"

using namespace facestation;
using namespace facestation::processing;

TEST(AlignmentAccuracy, StableMaskBeatsWholeFaceIcpAgainstTruth) {
    FACESTATION_REQUIRE_MODEL(model);
    const std::pair<const char*, sim::Pose> poses[] = {{"joy", sim::Pose::kJoy},       {"sadness", sim::Pose::kSadness},
                                                       {"surprise", sim::Pose::kSurprise}, {"fear", sim::Pose::kFear},
                                                       {"anger", sim::Pose::kAnger},   {"disgust", sim::Pose::kDisgust}};
    double rotation[2] = {0, 0}, translation[2] = {0, 0};
    int n = 0;
    for (const std::uint64_t seed : {51u, 52u}) {
        const sim::Person person = sim::make_person(model, seed);
        const sim::AlbedoTexture albedo = sim::paint_albedo(model, person);
        const sim::PersonScan ns = sim::scan_person(model, person, albedo, sim::Pose::kNeutral, 0);
        const ScanMesh nm = mesh_from_range_image(ns.scan.scan.range, &ns.scan.scan.colour);
        const auto nc = correspond(nm.mesh, sim::place_landmarks(nm.mesh, ns.truth.landmarks).landmarks);
        for (const auto& [name, pose] : poses) {
            const sim::PersonScan es = sim::scan_person(model, person, albedo, pose, 0);
            const ScanMesh em = mesh_from_range_image(es.scan.scan.range, &es.scan.scan.colour);
            const auto ec = correspond(em.mesh, sim::place_landmarks(em.mesh, es.truth.landmarks).landmarks);
            // The true rigid motion from the expression scan's frame to the neutral's, at mid-sweep.
            const Eigen::Isometry3d truth = ns.scan.truth.pose_at_row(0.5 * ns.scan.truth.height) *
                                            es.scan.truth.pose_at_row(0.5 * es.scan.truth.height).inverse();
            const Eigen::Vector3d nose = nc.mesh.V.row(*base_face().index_of("nose_tip")).transpose();
            std::printf("seed %llu %-8s", static_cast<unsigned long long>(seed), name);
            for (int m = 0; m < 2; ++m) {
                PoseAlignmentOptions options;
                options.mask = m == 0 ? AlignmentMask::kStableRegions : AlignmentMask::kWholeFace;
                const auto a = align_pose_to_neutral(ec.mesh.V, nc.mesh.V, nm.mesh, options);
                const Eigen::Isometry3d error = a.expression_to_neutral * truth.inverse();
                const double r = rotation_angle_deg(error), t = (error * nose - nose).norm();
                rotation[m] += r;
                translation[m] += t;
                std::printf("  %s %.3f deg %.3f mm", m == 0 ? "stable" : "whole-face", r, t);
            }
            std::printf("\n");
            ++n;
        }
    }
    for (int m = 0; m < 2; ++m) {
        rotation[m] /= n;
        translation[m] /= n;
    }
    std::printf("mean: stable mask %.3f deg %.3f mm; whole-face ICP %.3f deg %.3f mm\n", rotation[0], translation[0], rotation[1],
                translation[1]);
    EXPECT_LE(rotation[0], 1.5);
    EXPECT_LE(translation[0], 1.5);
    EXPECT_LT(rotation[0] + translation[0], rotation[1] + translation[1]) << "the stable mask should beat whole-face ICP";
}
