// Automatic landmarks (processing/auto_landmarks.h) on simulated people: a model trained on 10 people
// (neutral + joy, scanned and corresponded from their true landmarks) placed on held-out people drawn
// with the simulator's default variation (beyond the model's span), against the truth and the
// simulated operator; low confidence for a turned head and a half-missing face; serialisation and bad
// input.
#include "facestation/processing/auto_landmarks.h"

#include <gtest/gtest.h>

#include <cmath>

#include "facestation/core/error.h"
#include "facestation/core/stats.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/pipeline.h"
#include "facestation/sim/correspondence_eval.h"
#include "facestation/sim/landmark_data.h"
#include "facestation/sim/simulated_operator.h"
#include "test_data.h"

namespace facestation {
namespace {

constexpr int kTrainingPeople = 10;
constexpr std::uint64_t kFirstTrainingSeed = 9200;
constexpr std::uint64_t kFirstHeldOutSeed = 9700;

const sim::ScannerOptions& scanner() {
    static const sim::ScannerOptions o = sim::photo_scanner_options(320);
    return o;
}

// Built once per test process (about 10 s).
const processing::LandmarkModel& trained(const processing::FaceModel& face_model) {
    static const processing::LandmarkModel m = processing::train_landmark_model(
        sim::simulated_landmark_training_set(face_model, kFirstTrainingSeed, kTrainingPeople, {Pose::kNeutral, Pose::kJoy}, scanner()));
    return m;
}

std::vector<double> errors(const Positions& a, const Positions& b) {
    std::vector<double> out;
    for (Eigen::Index l = 0; l < a.rows(); ++l) out.push_back((a.row(l) - b.row(l)).norm());
    return out;
}

Positions corresponded(const sim::LandmarkTestScan& s, const std::string& pose, const Positions& landmarks) {
    processing::PoseScan ps;
    ps.pose = pose;
    ps.range = s.scan.scan.scan.range;
    ps.colour = s.scan.scan.scan.colour;
    ps.landmarks = landmarks;
    return processing::correspond_scan(ps, s.raw).correspondence.mesh.V;
}

double correspondence_error(const processing::FaceModel& face_model, const sim::LandmarkTestScan& n, const sim::LandmarkTestScan& e,
                            const Positions& n_landmarks, const Positions& e_landmarks) {
    const auto ev = sim::evaluate_correspondence(face_model, {&n.scan.scan.truth, &n.scan.truth.face_vertices}, {&e.scan.scan.truth, &e.scan.truth.face_vertices},
                                                 corresponded(n, "neutral", n_landmarks), corresponded(e, "joy", e_landmarks));
    return ev.overall.mean;
}

// A raw mesh without the vertices `drop` rejects (triangles through them go too).
processing::ScanMesh without(const processing::ScanMesh& raw, const std::function<bool(const Eigen::Vector3d&)>& drop) {
    processing::ScanMesh out;
    std::vector<int> id(static_cast<std::size_t>(raw.mesh.V.rows()), -1);
    int n = 0;
    for (Eigen::Index v = 0; v < raw.mesh.V.rows(); ++v)
        if (!drop(raw.mesh.V.row(v).transpose())) id[static_cast<std::size_t>(v)] = n++;
    out.mesh.V.resize(n, 3);
    out.mesh.uv.resize(raw.mesh.uv.rows() ? n : 0, 2);
    for (Eigen::Index v = 0; v < raw.mesh.V.rows(); ++v)
        if (id[static_cast<std::size_t>(v)] >= 0) {
            out.mesh.V.row(id[static_cast<std::size_t>(v)]) = raw.mesh.V.row(v);
            if (raw.mesh.uv.rows()) out.mesh.uv.row(id[static_cast<std::size_t>(v)]) = raw.mesh.uv.row(v);
            out.pixel.push_back(raw.pixel[static_cast<std::size_t>(v)]);
        }
    std::vector<Eigen::Vector3i> tris;
    for (Eigen::Index f = 0; f < raw.mesh.F.rows(); ++f) {
        const Eigen::Vector3i t(id[static_cast<std::size_t>(raw.mesh.F(f, 0))], id[static_cast<std::size_t>(raw.mesh.F(f, 1))],
                                id[static_cast<std::size_t>(raw.mesh.F(f, 2))]);
        if (t.minCoeff() >= 0) tris.push_back(t);
    }
    out.mesh.F.resize(static_cast<Eigen::Index>(tris.size()), 3);
    for (std::size_t f = 0; f < tris.size(); ++f) out.mesh.F.row(static_cast<Eigen::Index>(f)) = tris[f].transpose();
    return out;
}

TEST(AutoLandmarks, HeldOutPeopleAgainstTruthAndTheOperator) {
    FACESTATION_REQUIRE_MODEL(face_model);
    const auto& model = trained(face_model);
    EXPECT_EQ(model.subjects(), kTrainingPeople);
    EXPECT_EQ(model.shape.modes(), kTrainingPeople - 1);
    EXPECT_GT(model.expression.modes(), 0);
    std::vector<double> automatic, naive, clicked, corner_with, corner_without;
    const int corners[2] = {*processing::base_face().index_of("lip_inner_corner_r"), *processing::base_face().index_of("lip_inner_corner_l")};
    double auto_corr = 0, operator_corr = 0;
    int confident = 0;
    constexpr int kHeldOut = 3;
    for (int h = 0; h < kHeldOut; ++h) {
        // The held-out people: drawn with the simulator's default variation, which is already
        // beyond any model the station learns (the sim's 100 identity modes and a per-person smooth
        // deformation field against the model's subjects - 1 modes).
        const sim::PersonOptions people{};
        const sim::Person person = sim::make_person(face_model, kFirstHeldOutSeed + static_cast<std::uint64_t>(h), people);
        sim::AlbedoOptions ao;
        ao.face_size = 512, ao.head_size = 256;
        const sim::AlbedoTexture albedo = sim::paint_albedo(face_model, person, ao);
        const auto n = sim::simulated_landmark_scan(face_model, person, albedo, Pose::kNeutral, 0, scanner(), people);
        const auto e = sim::simulated_landmark_scan(face_model, person, albedo, Pose::kJoy, 0, scanner(), people);
        Positions auto_lm[2], op_lm[2];
        int k = 0;
        for (const auto* s : {&n, &e}) {
            const auto r = processing::place_landmarks_automatically(model, s->raw, &s->scan.scan.scan.colour);
            ASSERT_EQ(r.positions.rows(), 48);
            ASSERT_EQ(r.confidence.size(), 48u);
            for (double c : r.confidence) EXPECT_TRUE(c >= 0 && c <= 1);
            confident += !r.needs_review;
            processing::AutoLandmarkOptions rigid;
            rigid.iterations = 0;
            const auto base = processing::place_landmarks_automatically(model, s->raw, &s->scan.scan.scan.colour, rigid);
            // The colour features move the lip corners only, and by at most their limit.
            processing::AutoLandmarkOptions no_features;
            no_features.colour_features = false;
            const auto plain = processing::place_landmarks_automatically(model, s->raw, &s->scan.scan.scan.colour, no_features);
            for (int l = 0; l < 48; ++l) {
                const double moved = (r.positions.row(l) - plain.positions.row(l)).norm();
                if (l == corners[0] || l == corners[1]) {
                    EXPECT_LE(moved, no_features.max_colour_move_mm + 1.0) << l;
                    corner_with.push_back((r.positions.row(l) - s->scan.truth.landmarks.row(l)).norm());
                    corner_without.push_back((plain.positions.row(l) - s->scan.truth.landmarks.row(l)).norm());
                } else {
                    EXPECT_LT(moved, 1e-9) << l;
                }
            }
            sim::OperatorOptions oo;
            oo.seed = 500 + static_cast<std::uint64_t>(2 * h + k);
            op_lm[k] = sim::place_landmarks(s->raw.mesh, s->scan.truth.landmarks, oo).landmarks;
            auto_lm[k] = r.positions;
            for (double d : errors(r.positions, s->scan.truth.landmarks)) automatic.push_back(d);
            for (double d : errors(base.positions, s->scan.truth.landmarks)) naive.push_back(d);
            for (double d : errors(op_lm[k], s->scan.truth.landmarks)) clicked.push_back(d);
            ++k;
        }
        auto_corr += correspondence_error(face_model, n, e, auto_lm[0], auto_lm[1]) / kHeldOut;
        operator_corr += correspondence_error(face_model, n, e, op_lm[0], op_lm[1]) / kHeldOut;
    }
    const auto a = summarise(automatic), b = summarise(naive), o = summarise(clicked);
    std::printf("landmark error mm (mean / p95 / max): automatic %.2f / %.2f / %.2f, mean shape at initial pose %.2f / %.2f / %.2f, "
                "operator %.2f / %.2f / %.2f; correspondence mean mm: automatic %.2f, operator %.2f; %d of %d confident\n",
                a.mean, a.p95, a.max, b.mean, b.p95, b.max, o.mean, o.p95, o.max, auto_corr, operator_corr, confident, 2 * kHeldOut);
    // The figures reached (README, "Automatic landmarks"; 2.39 mm here, 2.50 mm over 8 people in
    // landmarks_eval): the goal of < 1 mm is not reached with a 10-person model; the fit must
    // beat its own starting point clearly, and the pipeline's correspondence with these landmarks must
    // be within the 20 % of the operator's.
    EXPECT_LT(a.mean, 2.7);
    // The lip corners from the colour image's lip edge (README: 4.4 -> 3.4 mm over 8 people).
    const double with = summarise(corner_with).mean, without = summarise(corner_without).mean;
    std::printf("inner lip corners mm: with colour features %.2f, without %.2f\n", with, without);
    EXPECT_LT(with, without);
    EXPECT_LT(a.mean, 0.85 * b.mean);
    EXPECT_LE(auto_corr, 1.2 * operator_corr);
}

TEST(AutoLandmarks, TurnedHeadAndHalfAFaceGetLowConfidence) {
    FACESTATION_REQUIRE_MODEL(face_model);
    const auto& model = trained(face_model);
    const std::uint64_t seed = kFirstHeldOutSeed + 20;
    const auto frontal = sim::simulated_landmark_scan(face_model, seed, Pose::kNeutral, 0, scanner());
    const auto straight = processing::place_landmarks_automatically(model, frontal.raw, &frontal.scan.scan.scan.colour);

    const auto turned_scan = sim::simulated_landmark_scan(face_model, seed, Pose::kNeutral, 0, scanner(), sim::held_out_people(), 30.0);
    const auto turned = processing::place_landmarks_automatically(model, turned_scan.raw, &turned_scan.scan.scan.scan.colour);
    EXPECT_TRUE(turned.needs_review);
    EXPECT_LT(turned.overall_confidence, straight.overall_confidence);
    EXPECT_LT(turned.overall_confidence, 0.5);
    EXPECT_GT(turned.head_turn_deg, 20.0);

    // Half the face gone (the subject's right: the scanner's -x side of the nose).
    const double nose_x = frontal.scan.truth.landmarks(37, 0);
    const auto half = without(frontal.raw, [&](const Eigen::Vector3d& p) { return p.x() < nose_x - 5.0; });
    const auto halved = processing::place_landmarks_automatically(model, half, &frontal.scan.scan.scan.colour);
    EXPECT_TRUE(halved.needs_review);
    EXPECT_LT(halved.overall_confidence, 0.5);
    std::printf("overall confidence: frontal %.2f, turned 30 deg %.2f (fit turn %.1f deg), half a face %.2f\n", straight.overall_confidence,
                turned.overall_confidence, turned.head_turn_deg, halved.overall_confidence);
    for (const auto* r : {&turned, &halved})
        for (const auto& reason : r->review_reasons) std::printf("  review: %s\n", reason.c_str());
    // The landmarks on the missing side are the unconfident ones.
    double missing = 0, kept = 0;
    int nm = 0, nk = 0;
    for (int l = 0; l < 48; ++l)
        if (frontal.scan.truth.landmarks(l, 0) < nose_x - 15.0) missing += halved.confidence[static_cast<std::size_t>(l)], ++nm;
        else if (frontal.scan.truth.landmarks(l, 0) > nose_x + 15.0) kept += halved.confidence[static_cast<std::size_t>(l)], ++nk;
    ASSERT_GT(nm, 0);
    ASSERT_GT(nk, 0);
    EXPECT_LT(missing / nm, 0.5 * kept / nk);
}

TEST(AutoLandmarks, ModelSerialisesAndBadInputGivesClearErrors) {
    FACESTATION_REQUIRE_MODEL(face_model);
    const auto faces = sim::simulated_landmark_training_set(face_model, kFirstTrainingSeed + 50, 3, {Pose::kNeutral}, scanner());
    const auto model = processing::train_landmark_model(faces);
    EXPECT_EQ(model.subjects(), 3);
    EXPECT_EQ(model.expression.modes(), 0);
    const auto back = processing::deserialise_landmark_model(processing::serialise_landmark_model(model));
    EXPECT_EQ(back.training_subjects, model.training_subjects);
    EXPECT_EQ(back.vertices, model.vertices);
    EXPECT_TRUE(back.shape.basis.isApprox(model.shape.basis));
    EXPECT_TRUE(back.triangles == model.triangles);
    EXPECT_TRUE(back.landmark_spread.isApprox(model.landmark_spread));
    std::string blob = processing::serialise_landmark_model(model);
    blob.resize(blob.size() / 2);
    try {
        processing::deserialise_landmark_model(blob);
        ADD_FAILURE() << "a truncated blob was read";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::kCorrupt);
    }
    EXPECT_THROW(processing::deserialise_landmark_model("not a model"), Error);

    // Too few subjects for training, and for fitting.
    EXPECT_THROW(processing::train_landmark_model({faces[0]}), Error);
    auto bad = faces;
    bad[1].V.conservativeResize(100, 3);
    EXPECT_THROW(processing::train_landmark_model(bad), Error);
    const auto scan = sim::simulated_landmark_scan(face_model, kFirstHeldOutSeed + 30, Pose::kNeutral, 0, scanner());
    try {
        processing::place_landmarks_automatically(model, scan.raw, nullptr);
        ADD_FAILURE() << "a 3-subject model was used";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
        EXPECT_NE(std::string(e.what()).find("model has 3 subjects, needs >= 10"), std::string::npos) << e.what();
    }

    // Bad colour-feature options.
    for (int bad_option = 0; bad_option < 3; ++bad_option) {
        processing::AutoLandmarkOptions o;
        o.min_training_subjects = 2;
        if (bad_option == 0) o.colour_window_px = 1;
        if (bad_option == 1) o.colour_min_contrast = -1;
        if (bad_option == 2) o.max_colour_move_mm = 0;
        try {
            processing::place_landmarks_automatically(model, scan.raw, &scan.scan.scan.scan.colour, o);
            ADD_FAILURE() << "bad colour option " << bad_option << " was accepted";
        } catch (const Error& e) {
            EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
        }
    }

    // No face: a flat board and a ball in front of the scanner.
    processing::AutoLandmarkOptions lenient;
    lenient.min_training_subjects = 2;
    EXPECT_NO_THROW(processing::place_landmarks_automatically(model, scan.raw, nullptr, lenient));
    for (int shape = 0; shape < 2; ++shape) {
        processing::ScanMesh thing;
        const int n = 120;
        thing.mesh.V.resize(n * n, 3);
        for (int r = 0; r < n; ++r)
            for (int c = 0; c < n; ++c) {
                const double x = (c - n / 2) * 1.5, y = (r - n / 2) * 1.5;
                const double z = shape == 0 ? -1200.0 : -1200.0 - (x * x + y * y) / (2 * 100.0);
                thing.mesh.V.row(r * n + c) << x, y, z;
            }
        thing.mesh.F.resize(2 * (n - 1) * (n - 1), 3);
        int f = 0;
        for (int r = 0; r + 1 < n; ++r)
            for (int c = 0; c + 1 < n; ++c) {
                const int a = r * n + c;
                thing.mesh.F.row(f++) << a, a + n, a + 1;
                thing.mesh.F.row(f++) << a + 1, a + n, a + n + 1;
            }
        try {
            processing::place_landmarks_automatically(model, thing, nullptr, lenient);
            ADD_FAILURE() << (shape == 0 ? "a board" : "a ball") << " was taken for a face";
        } catch (const Error& e) {
            EXPECT_EQ(e.code(), ErrorCode::kNotFound) << e.what();
            EXPECT_NE(std::string(e.what()).find("no face"), std::string::npos) << e.what();
        }
    }
}

}  // namespace
}  // namespace facestation
