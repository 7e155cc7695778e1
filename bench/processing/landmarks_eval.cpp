// The automatic landmarks' evaluation table, run by hand outside CI (minutes):
// landmark models trained on 10, 30 and 100 simulated people (neutral + training expressions, scanned
// and corresponded from their true landmarks), tested on held-out people drawn with more shape
// variation than any training person (sim/landmark_data.h held_out_people). Per landmark: error (mm)
// against the true landmark, mean / p95 / max over the held-out scans, for the automatic fit, the naive
// baseline (the model's mean shape at the initial rigid pose) and the simulated operator (1 mm clicks);
// and the downstream correspondence error of the pipeline (neutral -> expression, sim/correspondence_eval.h)
// with automatic versus operator landmarks.
//
//   build/bench/processing/landmarks_eval [--sizes 10,30,100] [--held-out 8] [--colour-width 320]
//       [--mode fast|fine] [--train-poses neutral,joy] [--test-pose joy] [--per-landmark 1]
//       [--default-people 1] [--nonrigid 20,5,2,1 | 0] [--nonrigid-pairings 2] [--nonrigid-point 0.1]
//       [--colour-features 1 | 0] [--colour-window 12] [--colour-contrast 6]
//
// --default-people 1: held-out people drawn with the simulator's default variation (the test
// set; still beyond the model); otherwise the stress set. --nonrigid 0: without the non-rigid stage;
// --colour-features 0: without the lip corners from the colour image.
//
// Prints Markdown tables on stdout and progress and timings on stderr.
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "facestation/core/error.h"
#include "facestation/core/stats.h"
#include "facestation/processing/auto_landmarks.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/face_model.h"
#include "facestation/processing/pipeline.h"
#include "facestation/processing/rigid_alignment.h"
#include "facestation/sim/albedo.h"
#include "facestation/sim/correspondence_eval.h"
#include "facestation/sim/landmark_data.h"
#include "facestation/sim/simulated_operator.h"

using namespace facestation;

namespace {

std::vector<std::string> split(const std::string& s) {
    std::vector<std::string> out;
    std::stringstream ss(s);
    std::string item;
    while (std::getline(ss, item, ',')) out.push_back(item);
    return out;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct Method {
    std::string name;
    std::vector<std::vector<double>> per_landmark = std::vector<std::vector<double>>(48);
    std::vector<double> all, correspondence;
    std::vector<double> confidence;
    std::vector<double> error_confident, error_unsure;  // per landmark, split at confidence 0.5
    int review = 0, failed = 0;
    double ms = 0;
    int runs = 0;
};

void add_errors(Method& m, const Positions& estimate, const Positions& truth) {
    for (int l = 0; l < 48; ++l) {
        const double e = (estimate.row(l) - truth.row(l)).norm();
        m.per_landmark[static_cast<std::size_t>(l)].push_back(e);
        m.all.push_back(e);
    }
}

Positions correspond_with(const sim::LandmarkTestScan& s, const std::string& pose, const Positions& landmarks) {
    processing::PoseScan ps;
    ps.pose = pose;
    ps.range = s.scan.scan.scan.range;
    ps.colour = s.scan.scan.scan.colour;
    ps.landmarks = landmarks;
    return processing::correspond_scan(ps, s.raw).correspondence.mesh.V;
}

}  // namespace

int main(int argc, char** argv) {
    std::vector<std::string> sizes{"10", "30", "100"}, train_poses{"neutral", "joy"};
    std::string test_pose = "joy", mode = "fast";
    int held_out = 8, colour_width = 320;
    bool per_landmark = true;
    processing::AutoLandmarkOptions fit_options;
    std::uint64_t first_held_out = 5000;
    bool default_people = false;
    for (int i = 1; i + 1 < argc; i += 2) {
        const std::string a = argv[i], v = argv[i + 1];
        if (a == "--sizes") sizes = split(v);
        else if (a == "--held-out") held_out = std::stoi(v);
        else if (a == "--colour-width") colour_width = std::stoi(v);
        else if (a == "--mode") mode = v;
        else if (a == "--train-poses") train_poses = split(v);
        else if (a == "--test-pose") test_pose = v;
        else if (a == "--per-landmark") per_landmark = v != "0";
        // Fit settings, for choosing them by measurement.
        else if (a == "--iterations") fit_options.iterations = std::stoi(v);
        else if (a == "--regularisation") fit_options.regularisation = std::stod(v);
        else if (a == "--landmark-sigma") fit_options.landmark_2d_sigma_mm = std::stod(v);
        else if (a == "--colour") fit_options.use_colour = v != "0";
        else if (a == "--colour-features") fit_options.colour_features = v != "0";
        else if (a == "--colour-window") fit_options.colour_window_px = std::stoi(v);
        else if (a == "--colour-contrast") fit_options.colour_min_contrast = std::stod(v);
        else if (a == "--min-cutoff") fit_options.min_cutoff_mm = std::stod(v);
        else if (a == "--refine-radius") fit_options.refine_radius_mm = std::stod(v);
        else if (a == "--refine-prior") fit_options.refine_prior = std::stod(v);
        else if (a == "--nonrigid") {
            fit_options.nonrigid_stiffness.clear();
            if (v != "0")
                for (const auto& x : split(v)) fit_options.nonrigid_stiffness.push_back(std::stod(x));
        } else if (a == "--nonrigid-pairings") fit_options.nonrigid_pairings = std::stoi(v);
        else if (a == "--nonrigid-point") fit_options.nonrigid_point_weight = std::stod(v);
        // Held-out people from this seed, drawn like the training people (an in-distribution check).
        else if (a == "--first-held-out") first_held_out = std::stoull(v);
        else if (a == "--default-people") default_people = v != "0";
        else {
            std::cerr << "unknown option " << a << "\n";
            return 2;
        }
    }
    const auto& face_model = processing::default_face_model();
    sim::ScannerOptions train_scanner = sim::photo_scanner_options(colour_width);
    sim::ScannerOptions test_scanner = train_scanner;
    if (mode == "fine") test_scanner.mode = sim::ScanMode::kFine;
    std::vector<Pose> poses;
    for (const auto& p : train_poses) poses.push_back(*parse_pose(p));
    const Pose expression = *parse_pose(test_pose);

    // Held-out people: seeds far from the training seeds (1..100), drawn with more variation.
    auto t0 = std::chrono::steady_clock::now();
    const sim::PersonOptions people = default_people ? sim::PersonOptions{} : sim::held_out_people();
    struct Held {
        sim::LandmarkTestScan neutral, expression;
        Positions operator_neutral, operator_expression, operator_corresponded_neutral, operator_corresponded_expression;
        double operator_correspondence_mean = 0;
    };
    std::vector<Held> held;
    Method op;
    op.name = "operator (1 mm clicks)";
    for (int h = 0; h < held_out; ++h) {
        const sim::Person person = sim::make_person(face_model, first_held_out + static_cast<std::uint64_t>(h), people);
        sim::AlbedoOptions ao;
        if (colour_width < 640) ao.face_size = 512, ao.head_size = 256;
        const sim::AlbedoTexture albedo = sim::paint_albedo(face_model, person, ao);
        Held x;
        x.neutral = sim::simulated_landmark_scan(face_model, person, albedo, Pose::kNeutral, 0, test_scanner, people);
        x.expression = sim::simulated_landmark_scan(face_model, person, albedo, expression, 0, test_scanner, people);
        sim::OperatorOptions oo;
        oo.seed = 77 + static_cast<std::uint64_t>(h);
        x.operator_neutral = sim::place_landmarks(x.neutral.raw.mesh, x.neutral.scan.truth.landmarks, oo).landmarks;
        oo.seed += 1000;
        x.operator_expression = sim::place_landmarks(x.expression.raw.mesh, x.expression.scan.truth.landmarks, oo).landmarks;
        add_errors(op, x.operator_neutral, x.neutral.scan.truth.landmarks);
        add_errors(op, x.operator_expression, x.expression.scan.truth.landmarks);
        const Positions n = correspond_with(x.neutral, "neutral", x.operator_neutral);
        const Positions e = correspond_with(x.expression, test_pose, x.operator_expression);
        const auto ev = sim::evaluate_correspondence(face_model, {&x.neutral.scan.scan.truth, &x.neutral.scan.truth.face_vertices},
                                                     {&x.expression.scan.scan.truth, &x.expression.scan.truth.face_vertices}, n, e);
        op.correspondence.insert(op.correspondence.end(), ev.error_mm.begin(), ev.error_mm.end());
        held.push_back(std::move(x));
    }
    std::cerr << "held-out scans: " << held_out << " people x 2 poses in " << seconds_since(t0) << " s\n";

    std::vector<processing::LandmarkTrainingFace> training;
    std::printf("| training people | method | landmark mean mm | p95 | max | correspondence mean mm | p95 | mean confidence | needs review | ms |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
    std::map<std::string, Method> last;
    for (const auto& size_text : sizes) {
        const int size = std::stoi(size_text);
        t0 = std::chrono::steady_clock::now();
        const int have = static_cast<int>(training.size() / poses.size());
        auto more = sim::simulated_landmark_training_set(face_model, 1 + static_cast<std::uint64_t>(have), size - have, poses, train_scanner);
        training.insert(training.end(), std::make_move_iterator(more.begin()), std::make_move_iterator(more.end()));
        const auto model = processing::train_landmark_model(training);
        std::cerr << "trained on " << size << " people (" << training.size() << " faces, " << model.shape.modes() << " + "
                  << model.expression.modes() << " modes) in " << seconds_since(t0) << " s\n";
        Method automatic, naive, dlib_lifted;
        automatic.name = "automatic";
        naive.name = "mean shape at initial pose";
        for (const Held& x : held) {
            for (Method* m : {&automatic, &naive}) {
                processing::AutoLandmarkOptions o = fit_options;
                o.min_training_subjects = std::min(o.min_training_subjects, size);
                if (m == &naive) o.iterations = 0;
                std::vector<Positions> lm;
                for (const sim::LandmarkTestScan* s : {&x.neutral, &x.expression}) {
                    try {
                        const auto r = processing::place_landmarks_automatically(model, s->raw, &s->scan.scan.scan.colour, o);
                        add_errors(*m, r.positions, s->scan.truth.landmarks);
                        if (std::getenv("FS_LM_DEBUG")) {
                            const Eigen::Isometry3d T = processing::rigid_fit(r.positions, s->scan.truth.landmarks);
                            const Eigen::VectorXd before = (r.positions - s->scan.truth.landmarks).rowwise().norm();
                            const Eigen::VectorXd after = (processing::transformed(T, r.positions) - s->scan.truth.landmarks).rowwise().norm();
                            std::fprintf(stderr, "%s %s: mean %.2f mm, after the best rigid motion %.2f mm (%.2f deg, %.2f mm)\n", m->name.c_str(),
                                         s == &x.neutral ? "neutral" : "expression", before.mean(), after.mean(), processing::rotation_angle_deg(T),
                                         T.translation().norm());
                        }
                        if (m == &automatic && r.used_colour)
                            for (int l = 0; l < 48; ++l)
                                if (!std::isnan(r.colour_landmarks(l, 0)))
                                    dlib_lifted.per_landmark[static_cast<std::size_t>(l)].push_back(
                                        (r.colour_landmarks.row(l) - s->scan.truth.landmarks.row(l)).norm());
                        m->confidence.push_back(r.overall_confidence);
                        for (int l = 0; l < 48; ++l)
                            (r.confidence[static_cast<std::size_t>(l)] >= 0.5 ? m->error_confident : m->error_unsure)
                                .push_back((r.positions.row(l) - s->scan.truth.landmarks.row(l)).norm());
                        m->review += r.needs_review;
                        m->ms += r.milliseconds;
                        ++m->runs;
                        lm.push_back(r.positions);
                    } catch (const Error& e) {
                        ++m->failed;
                        std::cerr << m->name << ": " << e.what() << "\n";
                    }
                }
                if (lm.size() == 2) {
                    try {
                        const Positions n = correspond_with(x.neutral, "neutral", lm[0]);
                        const Positions e = correspond_with(x.expression, test_pose, lm[1]);
                        const auto ev = sim::evaluate_correspondence(face_model, {&x.neutral.scan.scan.truth, &x.neutral.scan.truth.face_vertices},
                                                                     {&x.expression.scan.scan.truth, &x.expression.scan.truth.face_vertices}, n, e);
                        m->correspondence.insert(m->correspondence.end(), ev.error_mm.begin(), ev.error_mm.end());
                    } catch (const Error& e) {
                        std::cerr << m->name << " correspondence: " << e.what() << "\n";
                    }
                }
            }
        }
        for (const Method* m : {&naive, &automatic, &op}) {
            const auto l = summarise(m->all), c = summarise(m->correspondence);
            double conf = 0;
            for (double v : m->confidence) conf += v;
            const bool is_op = m == &op;
            std::printf("| %d | %s | %.2f | %.2f | %.2f | %.2f | %.2f | %s | %s | %s |\n", size, m->name.c_str(), l.mean, l.p95, l.max, c.mean, c.p95,
                        is_op ? "-" : std::to_string(m->confidence.empty() ? 0.0 : conf / static_cast<double>(m->confidence.size())).substr(0, 4).c_str(),
                        is_op ? "-" : (std::to_string(m->review) + "/" + std::to_string(m->runs) + (m->failed ? " (" + std::to_string(m->failed) + " failed)" : "")).c_str(),
                        is_op || m->runs == 0 ? "-" : std::to_string(static_cast<int>(m->ms / m->runs)).c_str());
        }
        std::fflush(stdout);
        std::cerr << "confidence check, " << size << " people: landmarks with confidence >= 0.5: " << automatic.error_confident.size()
                  << ", mean error " << summarise(automatic.error_confident).mean << " mm; below: " << automatic.error_unsure.size()
                  << ", mean error " << summarise(automatic.error_unsure).mean << " mm\n";
        last["automatic"] = automatic;
        last["naive"] = naive;
        last["dlib"] = dlib_lifted;
    }
    if (per_landmark && !last.empty()) {
        std::printf("\nPer landmark, largest training set (mm: mean / p95 / max)\n\n| landmark | automatic | mean shape at initial pose | operator | dlib lifted |\n|---|---|---|---|---|\n");
        for (int l = 0; l < 48; ++l) {
            std::printf("| %s |", processing::base_face().landmarks[static_cast<std::size_t>(l)].name.c_str());
            for (const Method* m : {&last["automatic"], &last["naive"], &op, &last["dlib"]}) {
                const auto s = summarise(m->per_landmark[static_cast<std::size_t>(l)]);
                std::printf(" %.2f / %.2f / %.2f |", s.mean, s.p95, s.max);
            }
            std::printf("\n");
        }
    }
    return 0;
}
