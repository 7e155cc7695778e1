// From a simulated scanner's range image to the raw face mesh, with no ground truth involved.
#include <gtest/gtest.h>

#include "facestation/processing/base_face.h"
#include "facestation/processing/correspondence.h"
#include "facestation/processing/scan_mesh.h"
#include "facestation/sim/person_scan.h"
#include "facestation/sim/simulated_operator.h"
#include "test_data.h"

using namespace facestation;
using namespace facestation::processing;

namespace {
struct SimulatedNeutral {
    sim::PersonScan scan;
};
const sim::PersonScan& neutral_scan() {
    static const sim::PersonScan s = [] {
        const auto& model = default_face_model();
        const sim::Person person = sim::make_person(model, 31);
        const sim::AlbedoTexture albedo = sim::paint_albedo(model, person);
        return sim::scan_person(model, person, albedo, Pose::kNeutral, 0);
    }();
    return s;
}
}  // namespace

TEST(ScanMesh, TriangulatesCropsAndKeepsTheFace) {
    FACESTATION_REQUIRE_MODEL(model);
    (void)model;
    const auto& s = neutral_scan();
    const ScanMesh m = mesh_from_range_image(s.scan.scan.range, &s.scan.scan.colour);
    EXPECT_GT(m.mesh.V.rows(), 30000);
    EXPECT_LT(m.mesh.V.rows(), 120000);
    EXPECT_EQ(non_manifold_edge_count(m.mesh.F), 0u);
    EXPECT_EQ(m.mesh.colours.rows(), m.mesh.V.rows());
    // The crop keeps the face: wherever the scanner saw a landmark (the simulator's own raw mesh, cut
    // with ground truth, has a sample near it), the processed mesh has one too.
    const SurfaceQuery q(m.mesh.V, m.mesh.F), truth_cut(s.scan.scan.raw.V, s.scan.scan.raw.F);
    for (int i = 0; i < 48; ++i) {
        const double seen = truth_cut.closest_point(s.truth.landmarks.row(i).transpose())->t;
        const double kept = q.closest_point(s.truth.landmarks.row(i).transpose())->t;
        EXPECT_LT(kept, seen + 1.0) << base_face().landmarks[static_cast<std::size_t>(i)].name;
    }
    // And the correspondence runs on it with the operator's clicks.
    const auto clicks = sim::place_landmarks(m.mesh, s.truth.landmarks);
    const auto r = correspond(m.mesh, clicks.landmarks);
    EXPECT_EQ(r.mesh.V.rows(), 9648);
    // No worse than on the simulator's truth-cut raw mesh (both miss what the scanner could not see).
    const auto raw_clicks = sim::place_landmarks(s.scan.scan.raw, s.truth.landmarks);
    const int raw_fallbacks = correspond(s.scan.scan.raw, raw_clicks.landmarks).levels.back().fallbacks;
    EXPECT_LE(r.levels.back().fallbacks, raw_fallbacks + raw_fallbacks / 5 + 50) << "raw mesh: " << raw_fallbacks;
}

TEST(ScanMesh, RemovesSpikes) {
    FACESTATION_REQUIRE_MODEL(model);
    (void)model;
    RangeImage range = neutral_scan().scan.scan.range;
    const ScanMesh clean = mesh_from_range_image(range);
    // Push one valid sample at the middle of the face 20 mm towards the scanner.
    const std::size_t px = static_cast<std::size_t>(clean.pixel[clean.pixel.size() / 2]);
    range.xyz[3 * px + 2] += 20.0f;
    const ScanMesh spiky = mesh_from_range_image(range);
    EXPECT_EQ(spiky.spikes_removed, clean.spikes_removed + 1);
    EXPECT_EQ(std::count(spiky.pixel.begin(), spiky.pixel.end(), static_cast<int>(px)), 0);
}

TEST(ScanMesh, RejectsEmptyAndInconsistentImages) {
    RangeImage empty;
    empty.width = 8;
    empty.height = 8;
    empty.xyz.assign(8 * 8 * 3, 0.0f);
    empty.valid.assign(8 * 8, 0);
    EXPECT_THROW(mesh_from_range_image(empty), Error);
    RangeImage bad = empty;
    bad.valid.resize(3);
    try {
        mesh_from_range_image(bad);
        FAIL();
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
    }
}
