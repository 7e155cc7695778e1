// Faces a person can look at: mesh quality as a measured property (folded and collapsed triangles per
// region), reliable displacements (reliability from what the correspondence knows, the confidence-
// weighted Laplacian fill) and deformation transfer, on simulated people: exact ones from the model
// (animation_truth.h) for the transfer and the fill's invariants, and one person scanned and processed
// end to end for the own poses' fold counts against the truth's; texture by projection against the
// simulator's albedo.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "animation_truth.h"
#include "facestation/core/error.h"
#include "facestation/core/stats.h"
#include "facestation/processing/deformation_transfer.h"
#include "facestation/processing/displacement_fill.h"
#include "facestation/processing/face_model.h"
#include "facestation/processing/face_regions.h"
#include "facestation/processing/mesh_quality.h"
#include "facestation/processing/pipeline.h"
#include "facestation/processing/surface_query.h"
#include "facestation/processing/texture_coordinates.h"
#include "facestation/processing/transfer.h"
#include "facestation/sim/enrolment_eval.h"
#include "facestation/sim/person_scan.h"
#include "facestation/sim/scan_truth_record.h"
#include "facestation/sim/simulated_operator.h"
#include "test_data.h"

namespace facestation::processing {
namespace {

using facestation::testing::make_subject;
using facestation::testing::moved;
using facestation::testing::SimSubject;

template <typename F>
void expect_invalid(F&& f, const std::string& words) {
    try {
        f();
        ADD_FAILURE() << "accepted: " << words;
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument) << e.what();
        EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
}

int folds(const Positions& neutral, const Positions& D) {
    return measure_mesh_quality(neutral, neutral + D, corresponded_triangles()).folded;
}

TEST(MeshQuality, CountsFoldedAndCollapsedTrianglesPerRegion) {
    FACESTATION_REQUIRE_MODEL(model);
    const SimSubject s = make_subject(model, 11);
    const Triangles& F = corresponded_triangles();
    const Positions& N = s.basis.neutral;
    const MeshQuality same = measure_mesh_quality(N, N, F);
    EXPECT_EQ(same.triangles, 18944);
    EXPECT_EQ(same.folded, 0);
    EXPECT_EQ(same.collapsed, 0);
    // Push one nose vertex far through the surface: every triangle around it turns over.
    const auto& regions = vertex_regions();
    int v = 0;
    while (regions[static_cast<std::size_t>(v)] != FaceRegion::kNose || v < 48) ++v;
    Positions posed = N;
    const Positions normals = vertex_normals(N, F);
    posed.row(v) -= 30.0 * normals.row(v);
    const MeshQuality q = measure_mesh_quality(N, posed, F);
    EXPECT_GE(q.folded, 5);
    EXPECT_EQ(q.per_region[static_cast<std::size_t>(FaceRegion::kNose)].folded + q.per_region[static_cast<std::size_t>(FaceRegion::kEyes)].folded +
                  q.per_region[static_cast<std::size_t>(FaceRegion::kCheeks)].folded,
              q.folded);
    int sum = 0, triangles = 0;
    for (const auto& r : q.per_region) sum += r.folded, triangles += r.triangles;
    EXPECT_EQ(sum, q.folded);
    EXPECT_EQ(triangles, 18944);
    for (const int f : q.folded_ids) EXPECT_TRUE(F(f, 0) == v || F(f, 1) == v || F(f, 2) == v) << f;
    // Collapse one triangle onto its first corner.
    Positions flat = N;
    flat.row(F(100, 1)) = flat.row(F(100, 0));
    flat.row(F(100, 2)) = flat.row(F(100, 0));
    EXPECT_GE(measure_mesh_quality(N, flat, F).collapsed, 1);
    EXPECT_NE(mesh_quality_json(q).find("\"nose\""), std::string::npos) << mesh_quality_json(q);
}

TEST(MeshQuality, BadParametersGiveAClearError) {
    const Positions V = Positions::Zero(3, 3);
    Triangles F(1, 3);
    F << 0, 1, 2;
    MeshQualityOptions o;
    o.fold_angle_deg = 0.0;
    expect_invalid([&] { measure_mesh_quality(V, V, F, o); }, "fold_angle_deg");
    o = {};
    o.collapse_area_ratio = 1.5;
    expect_invalid([&] { measure_mesh_quality(V, V, F, o); }, "collapse_area_ratio");
    expect_invalid([&] { measure_mesh_quality(V, Positions::Zero(4, 3), F); }, "vertices");
    F << 0, 1, 7;
    expect_invalid([&] { measure_mesh_quality(V, V, F); }, "out of range");
}

// A smooth true displacement with projection jumps injected (a vertex sent past a neighbour and 3 mm
// off the surface, as a line that found the far wall of a nostril does): the jumps are flagged, the fill brings them back
// near the truth, and every trusted vertex keeps its raw row exactly.
TEST(DisplacementFill, FlagsInjectedJumpsAndKeepsTrustedVerticesExactly) {
    FACESTATION_REQUIRE_MODEL(model);
    const SimSubject s = make_subject(model, 12);
    const Triangles& F = corresponded_triangles();
    const Positions& N = s.basis.neutral;
    const Positions& truth = s.basis.displacements[0];  // joy
    Positions raw = truth;
    const Positions normals = vertex_normals(N, F);
    std::vector<int> jumped;
    for (int v = 200; v < 9648; v += 311) {
        // Past a neighbour and off the surface, as a line that found another sheet does.
        Eigen::Index f = 0;
        while (F(f, 0) != v && F(f, 1) != v && F(f, 2) != v) ++f;
        const int u = F(f, 0) != v ? F(f, 0) : F(f, 1);
        raw.row(v) += 2.0 * (N.row(u) - N.row(v)) + 3.0 * normals.row(v);
        jumped.push_back(v);
    }
    const VertexReliability r = vertex_reliability(F, raw, {}, {});
    for (const int v : jumped) EXPECT_EQ(r.confidence(v), 0.0) << "vertex " << v;
    const FilledDisplacements filled = fill_displacements(N, F, raw, r);
    int trusted = 0;
    for (Eigen::Index v = 0; v < raw.rows(); ++v)
        if (filled.reliability.confidence(v) >= 1.0) {
            ++trusted;
            ASSERT_EQ(filled.D.row(v), raw.row(v)) << "vertex " << v;
        }
    EXPECT_GT(trusted, 8000);
    double worst = 0.0;
    for (const int v : jumped) worst = std::max(worst, (filled.D.row(v) - truth.row(v)).norm());
    std::printf("jumps: %zu injected, %d untrusted, %d partly; raw folds %d, filled %d, truth %d; worst jump after fill %.3f mm\n",
                jumped.size(), r.untrusted, r.partly, folds(N, raw), folds(N, filled.D), folds(N, truth), worst);
    EXPECT_LT(worst, 0.5);
    EXPECT_GT(folds(N, raw), 10);
    EXPECT_LE(folds(N, filled.D), folds(N, truth) + 2);
    // The true motion alone is trusted nearly everywhere (only the landmarks are partly trusted).
    const VertexReliability clean = vertex_reliability(F, truth, {}, {});
    EXPECT_LT(clean.untrusted, 50) << "a smooth true expression should not look like projection jumps";
}

TEST(DisplacementFill, BadParametersGiveAClearError) {
    FACESTATION_REQUIRE_MODEL(model);
    const SimSubject s = make_subject(model, 12);
    const Triangles& F = corresponded_triangles();
    const Positions& D = s.basis.displacements[0];
    ReliabilityOptions o;
    o.hole_distance_mm = 0.0;
    expect_invalid([&] { vertex_reliability(F, D, {}, {}, o); }, "hole_distance_mm");
    o = {};
    o.grazing_angle_deg = 120.0;
    expect_invalid([&] { vertex_reliability(F, D, {}, {}, o); }, "grazing_angle_deg");
    o = {};
    o.landmark_confidence = 2.0;
    expect_invalid([&] { vertex_reliability(F, D, {}, {}, o); }, "confidences");
    const VertexReliability r = vertex_reliability(F, D, {}, {});
    FillOptions f;
    f.fold_passes = -1;
    expect_invalid([&] { fill_displacements(s.basis.neutral, F, D, r, f); }, "negative");
    expect_invalid([&] { fill_displacements(s.basis.neutral.topRows(100), F, D, r); }, "vertex count");
}

// A true expression with folds planted (vertices of the eyes and nose pushed past a neighbour, as a
// base whose slivers do not fit the target's neutral makes): the repair removes every planted fold,
// leaves the truth's own folds (given as kept) and every row it did not refill, and brings the refilled
// vertices back near the truth.
TEST(DisplacementFill, FoldRepairRemovesPlantedFoldsAndKeepsTheRest) {
    FACESTATION_REQUIRE_MODEL(model);
    const SimSubject s = make_subject(model, 14);
    const Triangles& F = corresponded_triangles();
    const Positions& N = s.basis.neutral;
    const Positions& truth = s.basis.displacements[0];
    const auto& regions = vertex_regions();
    const Positions normals = vertex_normals(N, F);
    Positions D = truth;
    int planted = 0;
    for (int v = 48; v < N.rows() && planted < 10; v += 97)
        if (regions[static_cast<std::size_t>(v)] == FaceRegion::kEyes || regions[static_cast<std::size_t>(v)] == FaceRegion::kNose) {
            // Past a neighbour, as a base's displacement on a thinner lid does.
            Eigen::Index f = 0;
            while (F(f, 0) != v && F(f, 1) != v && F(f, 2) != v) ++f;
            const int u = F(f, 0) != v ? F(f, 0) : F(f, 1);
            D.row(v) += 2.5 * (N.row(u) - N.row(v)) - 1.0 * normals.row(v);
            ++planted;
        }
    ASSERT_EQ(planted, 10);
    const std::vector<int> own = measure_mesh_quality(N, N + truth, F).folded_ids;
    const FoldRepair r = repair_folds(N, F, D, {}, own);
    std::printf("fold repair: %d folds (%d added to the truth's %zu) -> %d (%d added) after %d passes, %d vertices refilled\n",
                r.folded_before, r.added_before, own.size(), r.folded_after, r.added_after, r.passes, r.filled);
    EXPECT_GE(r.added_before, 20);
    EXPECT_EQ(r.added_after, 0);
    EXPECT_EQ(r.folded_after, folds(N, r.D));
    EXPECT_LE(r.folded_after, static_cast<int>(own.size()));
    EXPECT_LT(r.filled, 600) << "the repair should stay near the folds";
    int kept = 0;
    double worst = 0.0;
    for (Eigen::Index v = 0; v < N.rows(); ++v) {
        if (r.D.row(v) == D.row(v)) ++kept;
        else worst = std::max(worst, (r.D.row(v) - truth.row(v)).norm());
    }
    EXPECT_GE(kept, N.rows() - r.filled);
    EXPECT_LT(worst, 2.0) << "a refilled vertex should come back near the true motion";
    // Nothing added: nothing changes.
    const FoldRepair same = repair_folds(N, F, truth, {}, own);
    EXPECT_EQ(same.passes, 0);
    EXPECT_EQ(same.D, truth);
    FoldRepairOptions bad;
    bad.passes = -1;
    expect_invalid([&] { repair_folds(N, F, D, bad); }, "negative");
    expect_invalid([&] { repair_folds(N.topRows(10), F, D); }, "vertex count");
    expect_invalid([&] { repair_folds(N, F, D, {}, {5, 3}); }, "increasing");
}

TEST(DeformationTransfer, OfASubjectOntoItselfGivesBackItsOwnPoses) {
    FACESTATION_REQUIRE_MODEL(model);
    const SimSubject s = make_subject(model, 13);
    // In a turned frame of its own, so the rigid fit is exercised too.
    const Eigen::Isometry3d T(Eigen::AngleAxisd(0.2, Eigen::Vector3d(0.3, 1, 0.1).normalized()) * Eigen::Translation3d(5, -3, 40));
    TransferOptions o;
    o.method = TransferMethod::kDeformation;
    o.deformation.sliver_shape = 0.0;  // every triangle's own gradient: the method itself is exact
    const TransferResult r = transfer_poses(s.basis, moved(T, s.basis.neutral), o);
    TransferOptions guarded;
    guarded.method = TransferMethod::kDeformation;  // the default guard: slivers borrow their neighbours' gradient
    const TransferResult g = transfer_poses(s.basis, moved(T, s.basis.neutral), guarded);
    ASSERT_EQ(r.target.displacements.size(), s.basis.displacements.size());
    for (std::size_t k = 0; k < s.basis.names.size(); ++k) {
        const Positions expected = s.basis.displacements[k] * T.linear().transpose();
        const double worst = (r.target.displacements[k] - expected).rowwise().norm().maxCoeff();
        // Within a micron: the hold that keeps sliver-only vertices solvable pulls 1e-9 towards the neutral.
        EXPECT_LT(worst, 1e-3) << s.basis.names[k] << ": " << worst << " mm";
        const Eigen::VectorXd e = (g.target.displacements[k] - expected).rowwise().norm();
        std::printf("%-11s onto itself: exact %.2g mm max; with the sliver guard %.4f mean, %.3f max mm\n", s.basis.names[k].c_str(), worst,
                    e.mean(), e.maxCoeff());
        EXPECT_LT(e.mean(), 0.1) << s.basis.names[k];
    }
}

TEST(DeformationTransfer, SolversAgreeAndBadParametersGiveAClearError) {
    FACESTATION_REQUIRE_MODEL(model);
    const SimSubject a = make_subject(model, 14), b = make_subject(model, 15);
    const Triangles& F = corresponded_triangles();
    const std::vector<int> anchors = stable_vertices();
    const Positions anchored = Positions::Zero(static_cast<Eigen::Index>(anchors.size()), 3);
    DeformationTransferOptions cholmod;
    cholmod.solver = SparseSolver::kCholmodSupernodal;
    const DeformationTransfer ldlt_dt(a.basis.neutral, b.basis.neutral, F, anchors);
    const DeformationTransfer cholmod_dt(a.basis.neutral, b.basis.neutral, F, anchors, cholmod);
    const Positions x = ldlt_dt.transfer(a.basis.displacements[2], anchored), y = cholmod_dt.transfer(a.basis.displacements[2], anchored);
    EXPECT_LT((x - y).rowwise().norm().maxCoeff(), 1e-6);
    expect_invalid([&] { DeformationTransfer(a.basis.neutral, b.basis.neutral, F, {}); }, "anchor");
    DeformationTransferOptions o;
    o.anchor_weight = 0.0;
    expect_invalid([&] { DeformationTransfer(a.basis.neutral, b.basis.neutral, F, anchors, o); }, "anchor_weight");
    o = {};
    o.solver = SparseSolver::kConjugateGradient;
    expect_invalid([&] { DeformationTransfer(a.basis.neutral, b.basis.neutral, F, anchors, o); }, "factorisation");
    o = {};
    o.sliver_shape = 1.0;
    expect_invalid([&] { DeformationTransfer(a.basis.neutral, b.basis.neutral, F, anchors, o); }, "sliver_shape");
    expect_invalid([&] { DeformationTransfer(a.basis.neutral, b.basis.neutral.topRows(9000), F, anchors); }, "vertex count");
    expect_invalid([&] { ldlt_dt.transfer(a.basis.displacements[0], anchored.topRows(3)); }, "anchor displacements");
    TransferOptions t;
    t.method = TransferMethod::kDeformation;
    PoseBasis small{a.basis.neutral.topRows(48), {"joy"}, {a.basis.displacements[0].topRows(48)}};
    expect_invalid([&] { transfer_poses(small, b.basis.neutral.topRows(48), t); }, "9648-vertex");
    EXPECT_EQ(parse_transfer_method("deformation"), TransferMethod::kDeformation);
    EXPECT_EQ(parse_transfer_method("box"), TransferMethod::kBoundingBox);
    EXPECT_FALSE(parse_transfer_method("sumner"));
}

// Leave one person out over six exact simulated people with their own expression styles: per pose,
// deformation transfer beside bounding-box transfer (single-person base, each other person in turn),
// error against the target's own true pose and the folds of every transfer.
TEST(DeformationTransfer, LeaveOnePersonOutTableAgainstBoundingBoxTransfer) {
    FACESTATION_REQUIRE_MODEL(model);
    constexpr int kPeople = 6;
    std::vector<SimSubject> P;
    std::vector<Eigen::Isometry3d> pose;
    std::vector<PoseBasis> bases;
    for (int i = 0; i < kPeople; ++i) {
        P.push_back(make_subject(model, 900 + static_cast<std::uint64_t>(i)));
        pose.push_back(sim::scan_variation(model, P.back().person, Pose::kNeutral, 0).head_offset);
        PoseBasis b;
        b.neutral = moved(pose.back(), P.back().basis.neutral);
        b.names = P.back().basis.names;
        for (const Positions& M : P.back().basis.displacements) b.displacements.push_back(M * pose.back().linear().transpose());
        bases.push_back(std::move(b));
    }
    const std::size_t K = bases[0].names.size();
    std::vector<std::vector<double>> err[2];
    std::vector<int> worst_folds(2, 0), truth_folds_max(1, 0);
    err[0].resize(K + 1);
    err[1].resize(K + 1);
    for (int t = 0; t < kPeople; ++t)
        for (int b = 0; b < kPeople; ++b) {
            if (b == t) continue;
            for (int m = 0; m < 2; ++m) {
                TransferOptions o;
                o.method = m == 0 ? TransferMethod::kBoundingBox : TransferMethod::kDeformation;
                const auto r = transfer_poses(bases[static_cast<std::size_t>(b)], bases[static_cast<std::size_t>(t)].neutral, o);
                for (std::size_t k = 0; k < K; ++k) {
                    const Positions& truth = bases[static_cast<std::size_t>(t)].displacements[k];
                    const Eigen::VectorXd d = (r.target.displacements[k] - truth).rowwise().norm();
                    err[m][k].insert(err[m][k].end(), d.data(), d.data() + d.size());
                    err[m][K].insert(err[m][K].end(), d.data(), d.data() + d.size());
                    worst_folds[static_cast<std::size_t>(m)] =
                        std::max(worst_folds[static_cast<std::size_t>(m)], folds(bases[static_cast<std::size_t>(t)].neutral, r.target.displacements[k]));
                    truth_folds_max[0] = std::max(truth_folds_max[0], folds(bases[static_cast<std::size_t>(t)].neutral, truth));
                }
            }
        }
    std::printf("Leave one person out, 30 ordered pairs of 6 exact people (mean / p95 mm per vertex)\n%-12s %20s %20s\n", "pose",
                "bounding box", "deformation");
    int wins = 0;
    for (std::size_t k = 0; k <= K; ++k) {
        const DistanceStats a = summarise(err[0][k]), b = summarise(err[1][k]);
        std::printf("%-12s   %7.3f / %7.3f     %7.3f / %7.3f\n", k < K ? bases[0].names[k].c_str() : "all", a.mean, a.p95, b.mean, b.p95);
        wins += b.mean < a.mean && b.p95 < a.p95 ? 1 : 0;
    }
    std::printf("folds, worst transfer: bounding box %d, deformation %d (truth's worst own pose %d)\n", worst_folds[0], worst_folds[1],
                truth_folds_max[0]);
    // Exact people have no scanning errors to carry over: here the box transfer's per-axis scaling is a
    // little better pooled (1.35 against 1.45 mm mean on these six), and both fold the slivers over the eye openings
    // about as the truth does. Scanned people (face_quality_eval, README) are where the two differ.
    EXPECT_LE(worst_folds[1], worst_folds[0]);
    const DistanceStats a = summarise(err[0][K]), b = summarise(err[1][K]);
    EXPECT_LT(b.mean, 1.15 * a.mean) << "deformation transfer should stay near bounding-box transfer on exact people";
    EXPECT_LT(b.p95, 1.05 * a.p95);
    std::printf("deformation transfer wins mean and p95 in %d of %zu rows\n", wins, K + 1);
}

// One person scanned in joy and eyes closed (the pose that folds most) and processed as the station does (simulated
// operator clicks, NICP): the filled matrices fold at most 10 triangles and at most the truth's count
// plus 10, and the filled matrices are not worse than the raw against the true displacement.
TEST(DisplacementFill, OwnPosesOfAScannedPersonFoldNoMoreThanTheTruth) {
    FACESTATION_REQUIRE_MODEL(model);
    const std::uint64_t seed = 3;
    const sim::Person person = sim::make_person(model, seed);
    const sim::AlbedoTexture albedo = sim::paint_albedo(model, person);
    const std::vector<Pose> poses{Pose::kNeutral, Pose::kJoy, Pose::kEyesClosed};
    std::vector<sim::PersonScan> scans;
    std::vector<PoseScan> inputs;
    for (const auto pose : poses) {
        scans.push_back(sim::scan_person(model, person, albedo, pose, 0));
        sim::OperatorOptions oo;
        oo.seed = seed * 1000 + sim::seed_index(pose);
        inputs.push_back({std::string(pose_name(pose)), scans.back().scan.scan.range, std::nullopt,
                          sim::place_landmarks(scans.back().scan.scan.raw, scans.back().truth.landmarks, oo).landmarks});
    }
    const SubjectResult result = process_subject(inputs);
    std::vector<sim::ScanTruthRecord> records;
    for (const auto& s : scans) records.push_back(sim::make_truth_record(s, seed, 1, "still"));
    std::vector<sim::PoseTruthInput> truth_inputs;
    for (std::size_t k = 0; k < result.scans.size(); ++k)
        truth_inputs.push_back({&records[k + 1], &scans[k + 1].truth.face_vertices, &result.scans[k].correspondence.mesh.V});
    const Positions& N = result.neutral.correspondence.mesh.V;
    const auto truths = sim::evaluate_subject_poses(model, records[0], scans[0].truth.face_vertices, N, truth_inputs);
    for (std::size_t k = 0; k < result.poses.size(); ++k) {
        const PoseResult& r = result.poses[k];
        const int truth = folds(N, truths[k].true_displacement);
        const double raw_rms = std::sqrt((r.raw_displacement - truths[k].true_displacement).rowwise().squaredNorm().mean());
        const double rms = std::sqrt((r.displacement - truths[k].true_displacement).rowwise().squaredNorm().mean());
        std::printf("%-11s folds raw %d, filled %d, truth %d; filled %d vertices; matrix RMS raw %.3f, filled %.3f mm\n", r.pose.c_str(),
                    r.raw_mesh_quality.folded, r.mesh_quality.folded, truth, r.filled, raw_rms, rms);
        std::printf("  untrusted %d, partly %d; per reason (fallback, hole, grazing, neighbour, subdivision, landmark, near, fold):",
                    r.reliability.untrusted, r.reliability.partly);
        for (const int c : r.reliability.per_reason) std::printf(" %d", c);
        std::printf("\n");
        EXPECT_LE(r.mesh_quality.folded, 10) << r.pose;
        EXPECT_LE(r.mesh_quality.folded, truth + 10) << r.pose;
        EXPECT_LE(r.mesh_quality.folded, r.raw_mesh_quality.folded) << r.pose;
        EXPECT_LE(rms, raw_rms * 1.01) << r.pose;
        // Trusted vertices keep the raw matrix's rows.
        for (Eigen::Index v = 0; v < N.rows(); ++v) {
            if (r.reliability.confidence(v) >= 1.0) {
                ASSERT_EQ(r.displacement.row(v), r.raw_displacement.row(v)) << r.pose << " vertex " << v;
            }
        }
    }
}

// Texture by projection: one person's neutral scanned as the station scans it (FINE, middle lens, the
// laser dropping out on the dark brows), corresponded as the pipeline does it, and every brow vertex
// textured from the colour image by projection through the scan's camera (what the pipeline stores) and
// by the closest raw-scan point (before). The simulator's truth is the colour image where each vertex's
// material point (the closest point on the true face) appears: where that is a dark brow pixel, the
// vertex's texture must be dark too.
TEST(TextureCoordinates, ProjectionPutsTheBrowsDarkPixelsOnTheBrowsVertices) {
    FACESTATION_REQUIRE_MODEL(model);
    const std::uint64_t seed = 4;
    sim::Person person = sim::make_person(model, seed);
    // Dark, dense, wide brows (the simulator's darkest hair): the laser drops out on them.
    person.appearance.hair = {0.02, 0.015, 0.01};
    person.appearance.hair_laser = 0.035;
    person.appearance.brow_density = 1.0;
    person.appearance.brow_thickness_mm = 7.0;
    const sim::AlbedoTexture albedo = sim::paint_albedo(model, person);
    // Held still: the colour image (taken at the sweep's start) and each range row then see the same face,
    // so the truth below is the texture's alone, not the head's drift during the sweep.
    sim::ScannerOptions still;
    still.drift_speed_mm_s = 0.0;
    still.drift_rotation_deg_s = 0.0;
    const sim::PersonScan scan = sim::scan_person(model, person, albedo, Pose::kNeutral, 0, still);
    const auto& truth = scan.scan.truth;
    const ColourImage& colour = scan.scan.scan.colour;
    const RangeImage& range = scan.scan.scan.range;

    // The camera the range image gives is the simulator's (its pinhole: u = 1/2 + (d / (pitch W)) x / -z).
    const ScanCamera camera = scan_camera(range);
    const double f_true = truth.image_distance_mm / truth.pixel_pitch_mm;
    EXPECT_NEAR(camera.fu, f_true / truth.width, 1e-4 * camera.fu);
    EXPECT_NEAR(camera.fv, f_true / truth.height, 1e-4 * camera.fv);
    EXPECT_NEAR(camera.u0, 0.5, 1e-4);
    EXPECT_NEAR(camera.v0, 0.5, 1e-4);

    sim::OperatorOptions oo;
    oo.seed = seed * 1000;
    const PoseScan ps{"neutral", range, colour, sim::place_landmarks(scan.scan.scan.raw, scan.truth.landmarks, oo).landmarks};
    const CorrespondedScan cs = correspond_scan(ps);
    const Positions& V = cs.correspondence.mesh.V;
    ASSERT_EQ(cs.correspondence.mesh.uv.rows(), V.rows());
    const TexCoords closest = texture_coordinates(cs.raw.mesh, V);

    // The simulator's truth: each vertex's material point (the closest point on the true face) seen
    // through the simulator's own camera, and the colour image's brightness (sRGB mean) at a uv.
    Eigen::Index face_triangles = 0;
    while (face_triangles < model.triangles.rows() &&
           model.triangle_polygon[static_cast<std::size_t>(face_triangles)] < FaceModel::kFacePolygons.end)
        ++face_triangles;
    const SurfaceQuery true_face(scan.truth.face_vertices.topRows(FaceModel::kFaceVertices.end), model.triangles.topRows(face_triangles));
    const ScanCamera simulator{f_true / truth.width, f_true / truth.height, 0.5, 0.5};
    const auto true_uv = [&](Eigen::Index i) {
        const auto hit = true_face.closest_point(truth.to_model(V.row(i).transpose()));
        return Eigen::RowVector2d(simulator.project(truth.to_scanner(hit->point)).transpose());
    };
    const auto brightness = [&](const Eigen::RowVector2d& uv) {
        const int x = std::clamp(static_cast<int>(std::lround(uv(0) * colour.width - 0.5)), 0, colour.width - 1);
        const int y = std::clamp(static_cast<int>(std::lround((1.0 - uv(1)) * colour.height - 0.5)), 0, colour.height - 1);
        const std::size_t k = (static_cast<std::size_t>(y) * static_cast<std::size_t>(colour.width) + static_cast<std::size_t>(x)) * 3;
        return (colour.rgb[k] + colour.rgb[k + 1] + colour.rgb[k + 2]) / 3.0;
    };
    const auto& regions = vertex_regions(4);
    std::vector<double> skin;
    for (Eigen::Index i = 0; i < V.rows(); ++i)
        if (regions[static_cast<std::size_t>(i)] == FaceRegion::kForehead) skin.push_back(brightness(true_uv(i)));
    std::nth_element(skin.begin(), skin.begin() + static_cast<long>(skin.size() / 2), skin.end());
    const double dark = 0.7 * skin[skin.size() / 2];  // under 70 % of the forehead's median: brow hair
    // The brow vertices whose material point the camera sees dark, and how each method textures them.
    int hair = 0, dark_projected = 0, dark_closest = 0, moved = 0;
    for (Eigen::Index i = 0; i < V.rows(); ++i) {
        if (regions[static_cast<std::size_t>(i)] != FaceRegion::kBrows || brightness(true_uv(i)) >= dark) continue;
        ++hair;
        dark_projected += brightness(cs.correspondence.mesh.uv.row(i)) < dark;
        dark_closest += brightness(closest.row(i)) < dark;
        moved += (cs.correspondence.mesh.uv.row(i) - closest.row(i)).norm() * range.width > 0.5;
    }
    std::printf("brow vertices on dark brow pixels (simulator truth) %d: textured dark by projection %d, by the closest raw point %d; "
                "%d textured more than half a range pixel apart by the two\n",
                hair, dark_projected, dark_closest, moved);
    ASSERT_GT(hair, 40) << "the simulated brows should cover many vertices";
    EXPECT_GE(dark_projected, 0.85 * hair);
    EXPECT_GT(dark_projected, dark_closest);
    // Where the laser saw the skin, projection and the closest point agree (the vertex lies on its ray).
    int agree = 0, seen = 0;
    for (Eigen::Index i = 0; i < V.rows(); ++i) {
        if (regions[static_cast<std::size_t>(i)] != FaceRegion::kCheeks) continue;
        ++seen;
        agree += (cs.correspondence.mesh.uv.row(i) - closest.row(i)).norm() * range.width < 0.25;
    }
    EXPECT_GE(agree, 0.95 * seen);

    expect_invalid([&] { scan_camera(RangeImage{}); }, "at least 6");
    Positions behind = V.topRows(1);
    behind(0, 2) = 10.0;
    expect_invalid([&] { texture_coordinates(camera, range, cs.raw.mesh, behind); }, "behind the camera");
    expect_invalid([&] { texture_coordinates(camera, range, Mesh{}, V); }, "uv");
}

}  // namespace
}  // namespace facestation::processing
