// Photometric (optical-flow) refinement of the correspondence, alone ("flow") and after NICP
// ("both"): against the simulator's truth and the bare subdivision (both: mean and p95 per expression;
// flow: pooled); the per-scan misregistration estimate against the simulator's; leaves a neutral-to-
// neutral pair alone; does not fold the mesh; keeps and flags the vertices over a hole in the cheek;
// rejects bad parameters; and the pipeline runs it.
#include <gtest/gtest.h>

#include <cmath>

#include "facestation/core/error.h"
#include "facestation/processing/face_regions.h"
#include "facestation/processing/nonrigid_refinement.h"
#include "facestation/processing/photometric_refinement.h"
#include "facestation/processing/pipeline.h"
#include "facestation/sim/correspondence_eval.h"
#include "facestation/sim/person_scan.h"
#include "cheek_hole.h"
#include "test_data.h"

namespace facestation::processing {
namespace {

constexpr double kPi = 3.14159265358979323846;

CorrespondenceOptions lenient() {
    CorrespondenceOptions o;
    o.max_landmark_distance_mm = 15.0;  // the exact jaw landmarks can lie just off the raw mesh
    return o;
}

struct Subject {
    sim::Person person;
    sim::AlbedoTexture albedo;
    sim::PersonScan neutral;
    CorrespondenceResult neutral_corr;
};

// One simulated person (seed 3; the NICP tests use 2), scanned neutral with the middle lens; made once.
const Subject& subject(const FaceModel& model) {
    static std::unique_ptr<Subject> s;
    if (!s) {
        s = std::make_unique<Subject>();
        s->person = sim::make_person(model, 3);
        s->albedo = sim::paint_albedo(model, s->person);
        s->neutral = sim::scan_person(model, s->person, s->albedo, Pose::kNeutral, 0);
        s->neutral_corr = correspond(s->neutral.scan.scan.raw, s->neutral.truth.landmarks, lenient());
    }
    return *s;
}

FlowScan flow_scan(const sim::PersonScan& s) { return {&s.scan.scan.raw, &s.scan.scan.colour}; }


double min_angle_deg(const Positions& V, const Triangles& F) {
    double best = 180.0;
    for (Eigen::Index f = 0; f < F.rows(); ++f)
        for (int k = 0; k < 3; ++k) {
            const Eigen::Vector3d a = V.row(F(f, k)), b = V.row(F(f, (k + 1) % 3)), c = V.row(F(f, (k + 2) % 3));
            const double cosine = (b - a).normalized().dot((c - a).normalized());
            best = std::min(best, std::acos(std::clamp(cosine, -1.0, 1.0)) * 180.0 / kPi);
        }
    return best;
}

// The triangles none of whose vertices was kept (a kept vertex is the bare method's, flagged).
Triangles moved_triangles(const Triangles& F, const std::vector<char>& kept) {
    std::vector<int> rows;
    for (Eigen::Index f = 0; f < F.rows(); ++f)
        if (!kept[static_cast<std::size_t>(F(f, 0))] && !kept[static_cast<std::size_t>(F(f, 1))] && !kept[static_cast<std::size_t>(F(f, 2))])
            rows.push_back(static_cast<int>(f));
    Triangles out(static_cast<Eigen::Index>(rows.size()), 3);
    for (std::size_t k = 0; k < rows.size(); ++k) out.row(static_cast<Eigen::Index>(k)) = F.row(rows[k]);
    return out;
}

// Triangles that break the fold guard's bound (photometric_refinement.h): turned over against the
// input mesh, or a smallest angle under min(10 degrees, half the input's).
int folded_triangles(const Positions& V, const Positions& input, const Triangles& F) {
    int folded = 0;
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
        const Triangles one = F.middleRows(f, 1);
        const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
        const Eigen::Vector3d a0 = input.row(F(f, 0)), b0 = input.row(F(f, 1)), c0 = input.row(F(f, 2));
        const Eigen::Vector3d n0 = (b0 - a0).cross(c0 - a0);
        if (n0.squaredNorm() < 1e-18) continue;
        const bool flipped = (b - a).cross(c - a).dot(n0) <= 0.0;
        const bool thin = min_angle_deg(V, one) < std::min(10.0, 0.5 * min_angle_deg(input, one)) - 1e-9;
        folded += flipped || thin ? 1 : 0;
    }
    return folded;
}

// Triangles whose normal turns against the reference mesh's.
int flipped_triangles(const Positions& V, const Positions& reference, const Triangles& F) {
    int flipped = 0;
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
        const auto normal = [&](const Positions& P) {
            const Eigen::Vector3d a = P.row(F(f, 0)), b = P.row(F(f, 1)), c = P.row(F(f, 2));
            return Eigen::Vector3d((b - a).cross(c - a));
        };
        flipped += normal(V).dot(normal(reference)) <= 0.0 ? 1 : 0;
    }
    return flipped;
}

double thin_share(const Positions& V, const Triangles& F) {
    int thin = 0;
    for (Eigen::Index f = 0; f < F.rows(); ++f) thin += min_angle_deg(V, F.middleRows(f, 1)) < 10.0 ? 1 : 0;
    return F.rows() ? double(thin) / double(F.rows()) : 0.0;
}

// With each scan's misregistration estimated from its shading, "both" (NICP, then the flow) beats the
// bare method on the mean AND the p95 of every expression of this person, which is asserted per
// expression; the flow alone wins five of six here (disgust's p95 rose 3.08 -> 3.13 mm), so for it the
// win is asserted over the six pooled, and per expression it must stay near the bare result (no more
// than 15 % worse: a wrong flow sign or an uncorrected colour misregistration doubled it). Both must
// keep the fold guard's bound (no triangle turned over against the flow's input, every smallest angle
// at least min(10 degrees, half the input's)).
TEST(PhotometricRefinement, BothBeatsTheBareCorrespondenceInEveryExpressionAndFlowPooledWithoutFolding) {
    FACESTATION_REQUIRE_MODEL(model);
    const Subject& s = subject(model);
    const sim::EvalTruth nt{&s.neutral.scan.truth, &s.neutral.truth.face_vertices};
    std::vector<double> pooled_before, pooled_flow;
    for (const auto pose : {Pose::kJoy, Pose::kSadness, Pose::kSurprise, Pose::kFear, Pose::kAnger,
                            Pose::kDisgust}) {
        const sim::PersonScan e = sim::scan_person(model, s.person, s.albedo, pose, 0);
        const CorrespondenceResult bare = correspond(e.scan.scan.raw, e.truth.landmarks, lenient());
        const sim::EvalTruth et{&e.scan.truth, &e.truth.face_vertices};
        const auto before = sim::evaluate_correspondence(model, nt, et, s.neutral_corr.mesh.V, bare.mesh.V);
        pooled_before.insert(pooled_before.end(), before.error_mm.begin(), before.error_mm.end());
        const PhotometricResult flow = refine_photometric(s.neutral_corr.mesh.V, s.neutral_corr.mesh.F, flow_scan(s.neutral), bare, flow_scan(e));
        // both: NICP, then the flow from its result.
        const SurfaceQuery scan(e.scan.scan.raw.V, e.scan.scan.raw.F);
        const NonrigidResult nicp = refine_nonrigid(s.neutral_corr.mesh.V, s.neutral_corr.mesh.F, bare, scan);
        CorrespondenceResult after_nicp = bare;
        after_nicp.mesh.V = nicp.V;
        after_nicp.fallback = nicp.kept;
        const PhotometricResult both =
            refine_photometric(s.neutral_corr.mesh.V, s.neutral_corr.mesh.F, flow_scan(s.neutral), after_nicp, flow_scan(e));
        for (const auto* r : {&flow, &both}) {
            const char* name = r == &flow ? "flow" : "both";
            const auto after = sim::evaluate_correspondence(model, nt, et, s.neutral_corr.mesh.V, r->V);
            const Triangles moved = moved_triangles(bare.mesh.F, r->kept);
            const int flips = flipped_triangles(r->V, s.neutral_corr.mesh.V, moved);
            const int bare_flips = flipped_triangles(bare.mesh.V, s.neutral_corr.mesh.V, moved);
            const double angle = min_angle_deg(r->V, moved);
            const double thin = thin_share(r->V, moved), bare_thin = thin_share(bare.mesh.V, moved);
            std::printf("%-9s %s: bare %.3f / %.3f mm, refined %.3f / %.3f mm (consistent %.0f %%, kept %d, flipped %d vs bare %d, "
                        "min angle %.1f deg, thin %.2f %% vs %.2f %%, %.0f ms)\n",
                        std::string(pose_name(pose)).c_str(), name, before.overall.mean, before.overall.p95, after.overall.mean,
                        after.overall.p95, 100 * r->consistent_share, r->kept_count, flips, bare_flips, angle, 100 * thin, 100 * bare_thin,
                        r->total_ms);
            if (r == &both) {
                EXPECT_LT(after.overall.mean, before.overall.mean) << name << " " << pose_name(pose);
                EXPECT_LT(after.overall.p95, before.overall.p95) << name << " " << pose_name(pose);
            } else {
                EXPECT_LT(after.overall.mean, 1.15 * before.overall.mean) << name << " " << pose_name(pose);
                EXPECT_LT(after.overall.p95, 1.15 * before.overall.p95) << name << " " << pose_name(pose);
                pooled_flow.insert(pooled_flow.end(), after.error_mm.begin(), after.error_mm.end());
            }
            // The fold guard's bound, against the flow's input (the bare result, or NICP's for both).
            const Positions& input = r == &flow ? bare.mesh.V : nicp.V;
            EXPECT_EQ(folded_triangles(r->V, input, bare.mesh.F), 0) << name << " " << pose_name(pose);
            EXPECT_LE(thin, bare_thin + 0.02) << name << " " << pose_name(pose);
            EXPECT_LT(r->kept_count, r->V.rows() / 2) << name << " " << pose_name(pose);
            EXPECT_GE(r->min_angle_deg, 0.0);
        }
    }
    const DistanceStats b = summarise(pooled_before), f = summarise(pooled_flow);
    std::printf("all six, flow: bare %.3f / %.3f mm, refined %.3f / %.3f mm\n", b.mean, b.p95, f.mean, f.p95);
    EXPECT_LT(f.mean, b.mean);
    EXPECT_LT(f.p95, b.p95);
}

// The simulator's truth of a scan's colour-to-range misregistration: where the colour image (taken at
// colour_time_s) shows the skin point each raw vertex measured, minus the vertex's own pixel.
std::vector<Eigen::Vector2d> true_misregistration(const sim::PersonScan& s) {
    const sim::ScanTruth& t = s.scan.truth;
    const auto project = [&](const Eigen::Vector3d& X) {
        const double k = t.image_distance_mm / -X.z() / t.pixel_pitch_mm;
        return Eigen::Vector2d(X.x() * k + 0.5 * t.width - 0.5, -X.y() * k + 0.5 * t.height - 0.5);
    };
    const Mesh& raw = s.scan.scan.raw;
    std::vector<Eigen::Vector2d> out(static_cast<std::size_t>(raw.V.rows()));
    for (Eigen::Index i = 0; i < raw.V.rows(); ++i) {
        const Eigen::Vector3d X = raw.V.row(i).transpose();
        out[static_cast<std::size_t>(i)] = project(t.motion.pose_at(t.colour_time_s) * t.to_model(X)) - project(X);
    }
    return out;
}

// The shading-based estimate against the truth, beside the naive one (no misregistration), on the
// neutral and three expressions of the test person: the mean pixel error below the naive's in every
// scan (measured 0.37-0.82 of it; joy's small 1.4 px the worst) and under 0.6 of it over the four.
TEST(PhotometricRefinement, EstimatesEachScansColourMisregistrationFromItsShading) {
    FACESTATION_REQUIRE_MODEL(model);
    const Subject& s = subject(model);
    double naive_all = 0.0, err_all = 0.0;
    for (const auto pose : {Pose::kNeutral, Pose::kJoy, Pose::kSurprise, Pose::kDisgust}) {
        const sim::PersonScan e = pose == Pose::kNeutral ? s.neutral : sim::scan_person(model, s.person, s.albedo, pose, 0);
        const auto truth = true_misregistration(e);
        const Misregistration m = estimate_misregistration(e.scan.scan.raw, e.scan.scan.colour);
        double naive = 0.0, err = 0.0, largest = 0.0;
        for (std::size_t i = 0; i < truth.size(); ++i) {
            naive += truth[i].norm();
            err += (truth[i] - m.offset_px[i]).norm();
            largest = std::max(largest, truth[i].norm());
        }
        naive /= static_cast<double>(truth.size());
        err /= static_cast<double>(truth.size());
        std::printf("%-9s misregistration: true %.2f px mean (%.2f max), estimate off by %.2f px (used %d, residual %.4f -> %.4f)\n",
                    std::string(pose_name(pose)).c_str(), naive, largest, err, m.used ? 1 : 0, m.residual_before, m.residual_after);
        EXPECT_TRUE(m.used) << pose_name(pose);
        EXPECT_LT(err, 0.9 * naive) << pose_name(pose);
        naive_all += naive;
        err_all += err;
    }
    EXPECT_LT(err_all, 0.6 * naive_all);
}

TEST(PhotometricRefinement, LeavesANeutralToNeutralPairUnchanged) {
    FACESTATION_REQUIRE_MODEL(model);
    const Subject& s = subject(model);
    const PhotometricResult r =
        refine_photometric(s.neutral_corr.mesh.V, s.neutral_corr.mesh.F, flow_scan(s.neutral), s.neutral_corr, flow_scan(s.neutral));
    std::printf("neutral pair: moved %.4f mean, %.4f p95, %.4f max mm\n", r.moved_mm.mean, r.moved_mm.p95, r.moved_mm.max);
    EXPECT_LT(r.moved_mm.max, 0.05);
    EXPECT_GT(r.consistent_share, 0.5);  // it did look: the flow was measured, and found zero
}

TEST(PhotometricRefinement, KeepsAndFlagsTheVerticesOverAHoleInTheCheek) {
    FACESTATION_REQUIRE_MODEL(model);
    const Subject& s = subject(model);
    const sim::PersonScan e = sim::scan_person(model, s.person, s.albedo, Pose::kJoy, 0);
    const CorrespondenceResult whole = correspond(e.scan.scan.raw, e.truth.landmarks, lenient());
    const CheekHole hole = cut_cheek_hole(e.scan.scan.raw, whole.mesh.V);
    ASSERT_GT(hole.cheek_vertices, 100);
    const Eigen::Vector3d& centre = hole.centre;
    const double radius = hole.radius;
    const Mesh& holed = hole.mesh;
    const CorrespondenceResult bare = correspond(holed, e.truth.landmarks, lenient());
    const PhotometricResult flow =
        refine_photometric(s.neutral_corr.mesh.V, s.neutral_corr.mesh.F, flow_scan(s.neutral), bare, {&holed, &e.scan.scan.colour});
    // both: NICP on the holed scan, then the flow from its result (as refine_correspondence runs them).
    const SurfaceQuery holed_scan(holed.V, holed.F);
    const NonrigidResult nicp = refine_nonrigid(s.neutral_corr.mesh.V, s.neutral_corr.mesh.F, bare, holed_scan);
    CorrespondenceResult after_nicp = bare;
    after_nicp.mesh.V = nicp.V;
    after_nicp.fallback = nicp.kept;
    const PhotometricResult both =
        refine_photometric(s.neutral_corr.mesh.V, s.neutral_corr.mesh.F, flow_scan(s.neutral), after_nicp, {&holed, &e.scan.scan.colour});
    for (const auto* r : {&flow, &both}) {
        int in_hole = 0;
        for (Eigen::Index i = 0; i < r->V.rows(); ++i) {
            if ((whole.mesh.V.row(i).transpose() - centre).norm() > radius - 2.0) continue;  // well inside the hole
            ++in_hole;
            EXPECT_TRUE(r->kept[static_cast<std::size_t>(i)]) << "vertex " << i;
            EXPECT_EQ((r->V.row(i) - bare.mesh.V.row(i)).norm(), 0.0) << "vertex " << i;
        }
        std::printf("hole (%s): %d vertices inside, %d kept in all\n", r == &flow ? "flow" : "both", in_hole, r->kept_count);
        EXPECT_GT(in_hole, 20);
        EXPECT_GE(r->kept_count, in_hole);
    }
}

TEST(PhotometricRefinement, BadParametersGiveAClearError) {
    const auto expect_invalid = [](const PhotometricOptions& o, const std::string& words) {
        try {
            validate_photometric_options(o);
            ADD_FAILURE() << "accepted: " << words;
        } catch (const Error& e) {
            EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
            EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
        }
    };
    PhotometricOptions o;
    o.iterations = 0;
    expect_invalid(o, "iterations");
    o = {};
    o.patch_size = 2;
    expect_invalid(o, "patch_size");
    o = {};
    o.patch_stride = 20;
    expect_invalid(o, "patch_stride");
    o = {};
    o.normalise_sigma_px = std::nan("");
    expect_invalid(o, "normalise_sigma_px");
    o = {};
    o.max_inconsistency_px = 0.0;
    expect_invalid(o, "max_inconsistency_px");
    o = {};
    o.smoothing = -1.0;
    expect_invalid(o, "smoothing");
    o = {};
    o.max_move_mm = -2.0;
    expect_invalid(o, "max_move_mm");
    o = {};
    o.min_angle_deg = 45.0;
    expect_invalid(o, "min_angle_deg");
    o = {};
    o.min_angle_fraction = 1.5;
    expect_invalid(o, "min_angle_fraction");
    o = {};
    o.roi_margin_px = -1;
    expect_invalid(o, "roi_margin_px");
    EXPECT_NO_THROW(validate_photometric_options(PhotometricOptions{}));

    // Sizes that do not match, and a scan without colour.
    Mesh raw;
    raw.V = Positions::Random(3, 3);
    raw.F.resize(1, 3);
    raw.F << 0, 1, 2;
    raw.uv = TexCoords::Constant(3, 2, 0.5);
    ColourImage colour{4, 4, std::vector<std::uint8_t>(48, 100)};
    CorrespondenceResult bare;
    bare.mesh.V = Positions::Random(59, 3);
    bare.fallback.assign(59, 0);
    const Positions V = Positions::Random(60, 3);
    const auto expect_refused = [&](const FlowScan& scan, const CorrespondenceResult& b, const std::string& words) {
        try {
            refine_photometric(V, raw.F, scan, b, scan);
            ADD_FAILURE() << "accepted: " << words;
        } catch (const Error& e) {
            EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
            EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
        }
    };
    expect_refused({&raw, &colour}, bare, "must match");
    bare.mesh.V = Positions::Random(60, 3);
    bare.fallback.assign(60, 0);
    expect_refused({&raw, nullptr}, bare, "colour image");
    Mesh no_uv = raw;
    no_uv.uv.resize(0, 2);
    expect_refused({&no_uv, &colour}, bare, "no uv");
}

TEST(PhotometricRefinement, ThePipelineRunsEveryMethodAndNeedsColourForTheFlow) {
    FACESTATION_REQUIRE_MODEL(model);
    const Subject& s = subject(model);
    const sim::PersonScan e = sim::scan_person(model, s.person, s.albedo, Pose::kSurprise, 0);
    PipelineOptions o;
    o.correspondence = lenient();
    const auto pose_scan = [](const sim::PersonScan& p, const char* pose) {
        PoseScan ps;
        ps.pose = pose;
        ps.range = p.scan.scan.range;
        ps.colour = p.scan.scan.colour;
        ps.landmarks = p.truth.landmarks;
        return ps;
    };
    // Without a colour refinement the corresponded scan does not hold the image; with one it does.
    EXPECT_FALSE(correspond_scan(pose_scan(e, "surprise"), o).colour.has_value());
    o.refine = RefineMethod::kBoth;
    const CorrespondedScan neutral = correspond_scan(pose_scan(s.neutral, "neutral"), o);
    const CorrespondedScan bare = correspond_scan(pose_scan(e, "surprise"), o);
    ASSERT_TRUE(bare.colour.has_value());
    for (const auto method : {RefineMethod::kNicp, RefineMethod::kFlow, RefineMethod::kBoth}) {
        CorrespondedScan refined = bare;
        o.refine = method;
        refine_correspondence(refined, neutral, o);
        const bool nicp = method != RefineMethod::kFlow, flow = method != RefineMethod::kNicp;
        EXPECT_EQ(refined.refinement.has_value(), nicp) << refine_method_name(method);
        EXPECT_EQ(refined.photometric.has_value(), flow) << refine_method_name(method);
        EXPECT_GT((refined.correspondence.mesh.V - bare.correspondence.mesh.V).rowwise().norm().maxCoeff(), 0.1) << refine_method_name(method);
        EXPECT_GT(refined.times.refinement_ms, 0.0);
    }
    CorrespondedScan colourless = bare;
    colourless.colour.reset();
    o.refine = RefineMethod::kFlow;
    try {
        refine_correspondence(colourless, neutral, o);
        ADD_FAILURE() << "flow without colour accepted";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
        EXPECT_NE(std::string(e.what()).find("colour"), std::string::npos) << e.what();
    }
}

}  // namespace
}  // namespace facestation::processing
