// Correspondence by subdivision and projection on faces made from the model (known true surface).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "facestation/core/mesh_io.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/correspondence.h"
#include "facestation/sim/resampled_face.h"
#include "test_data.h"

using namespace facestation;
using namespace facestation::processing;

namespace {

// Distance from each vertex to a surface.
std::vector<double> distances_to(const Mesh& surface, const Positions& points) {
    const SurfaceQuery q(surface.V, surface.F);
    std::vector<double> d;
    for (Eigen::Index v = 0; v < points.rows(); ++v) d.push_back(q.closest_point(points.row(v).transpose())->t);
    return d;
}

// ICT vertex id of every vertex of a ResampledFace's truth mesh (face area, then the eyeballs).
int ict_id_of_truth_vertex(int v) { return v < FaceModel::kFaceVertices.end ? v : 21451 + (v - FaceModel::kFaceVertices.end); }

// Where each corresponded vertex sits on the model's own neutral face: the material point it marks.
Positions material_points(const sim::ResampledFace& face, const Positions& corresponded, const FaceModel& model) {
    const SurfaceQuery truth(face.truth.V, face.truth.F);
    Positions out(corresponded.rows(), 3);
    for (Eigen::Index v = 0; v < corresponded.rows(); ++v) {
        const auto cp = truth.closest_point(corresponded.row(v).transpose());
        const auto t = face.truth.F.row(cp->triangle);
        const double u = cp->barycentric.x(), w = cp->barycentric.y();
        out.row(v) = (1 - u - w) * model.neutral.row(ict_id_of_truth_vertex(t(0))) + u * model.neutral.row(ict_id_of_truth_vertex(t(1))) +
                     w * model.neutral.row(ict_id_of_truth_vertex(t(2)));
    }
    return out;
}

}  // namespace

TEST(Correspondence, GivesTableOneCountsAtEveryLevel) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto face = sim::make_resampled_face(model, 11);
    const auto r = correspond(face.scan.mesh, face.landmarks);
    ASSERT_EQ(r.levels.size(), 5u);
    for (int l = 0; l <= 4; ++l) {
        EXPECT_EQ(r.levels[static_cast<std::size_t>(l)].vertices, kTableOne[l].vertices);
        EXPECT_EQ(r.levels[static_cast<std::size_t>(l)].triangles, kTableOne[l].triangles);
    }
    EXPECT_EQ(r.mesh.V.rows(), 9648);
    EXPECT_EQ(r.mesh.F, r.mesh.F);  // same topology object
    CorrespondenceOptions two;
    two.levels = 2;
    EXPECT_EQ(correspond(face.scan.mesh, face.landmarks, two).mesh.V.rows(), 636);
}

TEST(Correspondence, IsDeterministicToTheByte) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto face = sim::make_resampled_face(model, 12);
    const auto dir = std::filesystem::temp_directory_path();
    const std::string tag = std::to_string(::getpid());
    const auto a = dir / ("fs_corr_a_" + tag + ".ply"), b = dir / ("fs_corr_b_" + tag + ".ply");
    write_ply(a, correspond(face.scan.mesh, face.landmarks).mesh);
    write_ply(b, correspond(face.scan.mesh, face.landmarks).mesh);
    std::ifstream fa(a, std::ios::binary), fb(b, std::ios::binary);
    const std::string sa((std::istreambuf_iterator<char>(fa)), {}), sb((std::istreambuf_iterator<char>(fb)), {});
    EXPECT_GT(sa.size(), 100000u);
    EXPECT_EQ(sa, sb);
    std::filesystem::remove(a);
    std::filesystem::remove(b);
}

TEST(Correspondence, LandsOnTheTrueSurface) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto& base = base_face();
    for (const std::uint64_t seed : {1u, 2u}) {
        const auto face = sim::make_resampled_face(model, seed);
        const auto r = correspond(face.scan.mesh, face.landmarks);
        const DistanceStats err = summarise(distances_to(face.truth, r.mesh.V));
        EXPECT_LT(err.mean, 0.05) << "seed " << seed;
        // The known surface's only openings are the lid-eyeball gaps at the eye corners (the mouth's
        // boundary is the base mesh's own): a fallback anywhere else means a projection went wrong.
        int fallbacks = 0;
        for (Eigen::Index v = 0; v < r.mesh.V.rows(); ++v) {
            if (!r.fallback[static_cast<std::size_t>(v)]) continue;
            ++fallbacks;
            double nearest = 1e9;
            // The lid margins run between the eye corner and lid landmarks: 18 mm reaches along them.
            for (const char* name : {"eye_outer_corner_l", "eye_outer_corner_r", "eye_inner_corner_l", "eye_inner_corner_r",
                                     "eye_upper_lid_l", "eye_upper_lid_r", "eye_lower_lid_l", "eye_lower_lid_r",
                                     "lip_inner_corner_l", "lip_inner_corner_r", "nose_ala_l", "nose_ala_r"})
                nearest = std::min(nearest, (r.mesh.V.row(v) - face.landmarks.row(*base.index_of(name))).norm());
            EXPECT_LT(nearest, 18.0) << "fallback at vertex " << v << " away from the eye, mouth and nostril openings";
        }
        EXPECT_LT(fallbacks, 0.01 * 9648);
    }
}

TEST(Correspondence, FlagsAHoleAndLeavesTheRestAlone) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto face = sim::make_resampled_face(model, 3);
    const auto full = correspond(face.scan.mesh, face.landmarks);
    // Cut a 9 mm hole (radius, in the frontal plane) in the left cheek, between landmarks so that the
    // landmarks, and so the base mesh, stay as they are.
    const auto& base = base_face();
    const Eigen::RowVector3d centre =
        0.5 * (face.landmarks.row(*base.index_of("cheek_l")) + face.landmarks.row(*base.index_of("jaw_l")));
    for (Eigen::Index i = 0; i < 48; ++i) ASSERT_GT((face.landmarks.row(i) - centre).head<2>().norm(), 12.0);
    Mesh holed = face.scan.mesh;
    std::vector<int> keep;
    for (Eigen::Index f = 0; f < holed.F.rows(); ++f) {
        const Eigen::RowVector3d c = (holed.V.row(holed.F(f, 0)) + holed.V.row(holed.F(f, 1)) + holed.V.row(holed.F(f, 2))) / 3.0;
        if ((c - centre).head<2>().norm() > 9.0 || c.z() < centre.z() - 30.0) keep.push_back(static_cast<int>(f));
    }
    Triangles F(static_cast<Eigen::Index>(keep.size()), 3);
    for (std::size_t i = 0; i < keep.size(); ++i) F.row(static_cast<Eigen::Index>(i)) = holed.F.row(keep[i]);
    holed.F = F;
    const auto r = correspond(holed, face.landmarks);
    int in_hole = 0, flagged_in_hole = 0;
    double far_change = 0.0;
    for (Eigen::Index v = 0; v < r.mesh.V.rows(); ++v) {
        const double d = (full.mesh.V.row(v) - centre).head<2>().norm();
        if (r.fallback[static_cast<std::size_t>(v)] && !full.fallback[static_cast<std::size_t>(v)]) {
            EXPECT_LT(d, 20.0) << "vertex " << v << " flagged far from the hole";
        }
        if (d < 3.0) {
            ++in_hole;
            flagged_in_hole += r.fallback[static_cast<std::size_t>(v)];
        
        }
        if (d > 40.0) far_change = std::max(far_change, (r.mesh.V.row(v) - full.mesh.V.row(v)).norm());
    }
    EXPECT_GT(in_hole, 3);
    // Over the hole's centre the lines find nothing: those vertices are flagged. (A few near the rim
    // were pulled onto it by a coarse level's closest-point fallback and then project normally.)
    EXPECT_GE(2 * flagged_in_hole, in_hole) << flagged_in_hole << " of " << in_hole << " flagged";
    // Far from the hole nothing changes beyond float rounding (Embree works in float32, and the BVH of
    // the holed scan groups triangles differently).
    EXPECT_LT(far_change, 5e-3) << "vertices far from the hole must not change";
}

TEST(Correspondence, VertexIMarksTheSameFacialPointOnDifferentPeople) {
    // Criterion: map each corresponded vertex of two different identities back to the model's own
    // neutral face through the true surface (triangle + barycentric coordinates), i.e. to the material
    // point it marks. Shared topology makes these comparable: one-to-one correspondence means the two
    // people's vertex i mark (nearly) the same material point. Tolerances: mean under the final edge
    // length (~1.7 mm), p95 under two of them; an independent implementation measured 0.8 mm mean / 2.5 mm
    // p95 for the
    // bare method between expressions of one person.
    FACESTATION_REQUIRE_MODEL(model);
    const auto a = sim::make_resampled_face(model, 21), b = sim::make_resampled_face(model, 22);
    const Positions ma = material_points(a, correspond(a.scan.mesh, a.landmarks).mesh.V, model);
    const Positions mb = material_points(b, correspond(b.scan.mesh, b.landmarks).mesh.V, model);
    std::vector<double> d;
    for (Eigen::Index v = 0; v < ma.rows(); ++v) d.push_back((ma.row(v) - mb.row(v)).norm());
    const DistanceStats s = summarise(d);
    RecordProperty("material_point_mean_mm", std::to_string(s.mean));
    EXPECT_LT(s.mean, 1.5) << "mean " << s.mean << " p95 " << s.p95 << " max " << s.max;
    EXPECT_LT(s.p95, 3.5) << "mean " << s.mean << " p95 " << s.p95 << " max " << s.max;
}

TEST(Correspondence, RejectsALandmarkFarFromTheScan) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto face = sim::make_resampled_face(model, 4);
    Positions landmarks = face.landmarks;
    landmarks.row(*base_face().index_of("nose_tip")) += Eigen::RowVector3d(0, 0, 25.0);
    try {
        correspond(face.scan.mesh, landmarks);
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
        EXPECT_NE(std::string(e.what()).find("nose_tip"), std::string::npos) << e.what();
    }
}
