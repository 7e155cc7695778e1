// `facestation eval-correspondence`: the bare correspondence and its refinements scored against the
// simulator's truth on held-out simulated people: correspondence error (mean, p95, share over 5 mm; per
// expression and region), the displacement matrix's RMS error and the transfer error it causes, the
// alignment's error against the true head motion and the folded triangles of the matrices, for every
// simulator setting (lens, distance, mode, depth and colour noise, drift, plain or personal expressions)
// and landmarks from the truth, the simulated operator or the automatic model. A scan the station would
// retake (its quality checks, or landmarks that do not lie on the scan) is counted as rejected with its
// reason, not scored. Simulation only; runs outside CI (minutes), writes JSON.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>

#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"
#include "facestation/processing/auto_landmarks.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/face_model.h"
#include "facestation/processing/face_regions.h"
#include "facestation/processing/mesh_quality.h"
#include "facestation/processing/pipeline.h"
#include "facestation/processing/transfer.h"
#include "facestation/sim/correspondence_eval.h"
#include "facestation/sim/enrolment_eval.h"
#include "facestation/sim/expression_recipes.h"
#include "facestation/sim/landmark_data.h"
#include "facestation/sim/person_scan.h"
#include "facestation/sim/reference_conditions.h"
#include "facestation/sim/scan_truth_record.h"
#include "facestation/sim/simulated_operator.h"
#include "facestation/ui/cli_support.h"

namespace facestation::ui {
namespace {

struct EvalCorrArgs {
    int subjects = 10;
    std::uint64_t seed = 101;  // held out: the tests and the tuning used people 1-3
    std::string seeds;         // explicit people ("7301-7308,7351"): replaces --seed and --subjects
    std::string lenses = "middle,wide";
    std::string poses = "joy,sadness,surprise,fear,anger,disgust";
    std::string landmarks = "exact,clicks";
    std::string methods = "none,nicp,flow,both";
    // The simulator's settings (sim/scanner.h, sim/person.h); the defaults are the simulator's.
    std::string mode = "fine";
    double distance_mm = 1200.0;
    double depth_noise = 1.0;       // x the scanner's depth noise model (0: none)
    double colour_noise = 1.0;      // sigma, 8-bit levels
    double drift_mm_s = 1.5;        // head drift during the sweep
    double drift_deg_s = 0.3;
    std::string expressions = "personal";  // personal: each person's own style; plain: the recipes, face size only
    double click_sigma_mm = 1.0;    // the simulated operator, per axis of the view plane
    int auto_training = 10;         // people the automatic landmarks' model is trained on
    std::uint64_t auto_seed = 5001;
    std::string checks = "on";      // on: scans the station would retake are rejected, not scored
    bool reference = false;
    // The correspondence's own rules (correspondence.h), to reproduce the measurements behind their defaults.
    double landmark_snap_mm = -1.0, fallback_radius = -1.0, ray_bound = -1.0;
    std::string contour;
    std::string out;
    std::string stiffness;
    double landmark_weight = -1.0, gamma = -1.0, robust_scale = -1.0, prior_weight = -1.0;
    int iterations = 0;
    std::string solver;
    int flow_iterations = 0;
    double flow_smoothing = -1.0, flow_sigma = -1.0, flow_inconsistency = -1.0;
    int flow_landmarks = -1;  // -1: the default; 0: hold the 48 landmark vertices; 1: move them
    int flow_misregistration = -1;  // -1: the default; 0: no per-scan misregistration estimate; 1: estimate it
    bool json = false;
};

std::vector<std::string> split(const std::string& s) {
    std::vector<std::string> out;
    std::stringstream ss(s);
    for (std::string item; std::getline(ss, item, ',');)
        if (!item.empty()) out.push_back(item);
    return out;
}

// Every error of one (method, landmarks, lens) cell, kept per pose for the breakdowns.
struct Cell {
    std::map<std::string, std::vector<double>> error;   // pose -> every vertex's error
    std::map<std::string, std::vector<int>> region;
    std::map<std::string, std::vector<double>> matrix;  // pose -> per-scan matrix RMS
    std::map<std::string, std::vector<double>> transfer;  // pose -> per-scan transfer RMS
    std::map<std::string, std::vector<double>> rotation_deg, translation_mm;  // pose -> per-scan alignment error
    std::map<std::string, std::vector<double>> folded, raw_folded, truth_folded;  // pose -> per-scan folded triangles
    std::vector<double> refine_ms, factorise_ms, flow_ms;
    // The previous person's neutral and, per pose, its measured and true displacement matrices: each
    // person's are transferred onto the next one's neutral (transfer.h), and the measured transfer is
    // scored against the transfer of the true displacements (the error the correspondence causes).
    processing::PoseBasis previous_measured, previous_true;
};

// RMS over the vertices of the difference of the two transfers of `measured` and `truth` onto `target`.
std::map<std::string, double> transfer_error(const processing::PoseBasis& measured, const processing::PoseBasis& truth,
                                             const Positions& target) {
    std::map<std::string, double> out;
    if (measured.names.empty()) return out;
    const auto a = processing::transfer_poses(measured, target), b = processing::transfer_poses(truth, target);
    for (std::size_t k = 0; k < measured.names.size(); ++k)
        out[measured.names[k]] = std::sqrt((a.target.displacements[k] - b.target.displacements[k]).rowwise().squaredNorm().mean());
    return out;
}

nlohmann::json figure(const std::vector<double>& e) {
    const DistanceStats s = summarise(e);
    std::size_t over = 0;
    for (double v : e) over += v > 5.0 ? 1 : 0;
    return {{"mean", s.mean}, {"p95", s.p95}, {"max", s.max}, {"over_5mm", e.empty() ? 0.0 : double(over) / double(e.size())}, {"count", s.count}};
}

nlohmann::json cell_json(const Cell& c) {
    std::vector<double> all, all_matrix, all_transfer;
    nlohmann::json transfer_per_pose = nlohmann::json::object();
    std::vector<std::vector<double>> per_region(sim::face_regions().size());
    nlohmann::json per_pose, matrix_per_pose;
    for (const auto& [pose, e] : c.error) {
        all.insert(all.end(), e.begin(), e.end());
        const auto& r = c.region.at(pose);
        for (std::size_t i = 0; i < e.size(); ++i) per_region[static_cast<std::size_t>(r[i])].push_back(e[i]);
        per_pose[pose] = figure(e);
        const auto& m = c.matrix.at(pose);
        all_matrix.insert(all_matrix.end(), m.begin(), m.end());
        const DistanceStats ms = summarise(m);
        matrix_per_pose[pose] = {{"mean", ms.mean}, {"p95", ms.p95}};
        if (const auto t = c.transfer.find(pose); t != c.transfer.end()) {
            all_transfer.insert(all_transfer.end(), t->second.begin(), t->second.end());
            transfer_per_pose[pose] = summarise(t->second).mean;
        }
    }
    nlohmann::json regions;
    for (std::size_t r = 0; r < per_region.size(); ++r) regions[sim::face_regions()[r]] = figure(per_region[r]);
    const DistanceStats ms = summarise(all_matrix);
    const DistanceStats t = summarise(c.refine_ms);
    // Per pose and pooled: mean and p95 (and max) of one per-scan figure.
    const auto per_scan = [](const std::map<std::string, std::vector<double>>& m) {
        nlohmann::json j = nlohmann::json::object();
        std::vector<double> all_scans;
        for (const auto& [pose, v] : m) {
            const DistanceStats s = summarise(v);
            j[pose] = {{"mean", s.mean}, {"p95", s.p95}, {"max", s.max}};
            all_scans.insert(all_scans.end(), v.begin(), v.end());
        }
        const DistanceStats s = summarise(all_scans);
        return nlohmann::json{{"mean", s.mean}, {"p95", s.p95}, {"max", s.max}, {"per_pose", j}};
    };
    return {{"correspondence_mm", figure(all)},
            {"per_pose", per_pose},
            {"per_region", regions},
            {"alignment", {{"rotation_deg", per_scan(c.rotation_deg)}, {"translation_mm", per_scan(c.translation_mm)}}},
            {"folded_triangles", {{"stored", per_scan(c.folded)}, {"raw", per_scan(c.raw_folded)}, {"truth", per_scan(c.truth_folded)}}},
            {"matrix_rms_mm", {{"mean", ms.mean}, {"p95", ms.p95}, {"per_pose", matrix_per_pose}}},
            {"transfer_rms_mm", {{"mean", summarise(all_transfer).mean}, {"count", all_transfer.size()}, {"per_pose", transfer_per_pose}}},
            {"refine_ms", {{"mean", t.mean}, {"max", t.max}, {"factorise_mean", summarise(c.factorise_ms).mean}, {"flow_mean", summarise(c.flow_ms).mean}}}};
}

void run(const EvalCorrArgs& a) {
    if (a.subjects < 1 || a.subjects > 100) throw_error(ErrorCode::kInvalidArgument, "--subjects must be 1..100");
    std::vector<std::uint64_t> seeds;
    if (a.seeds.empty()) {
        for (int k = 0; k < a.subjects; ++k) seeds.push_back(a.seed + static_cast<std::uint64_t>(k));
    } else {
        for (const auto& item : split(a.seeds)) {
            const auto dash = item.find('-');
            std::uint64_t lo = 0, hi = 0;
            try {
                std::size_t used = 0;
                lo = std::stoull(item.substr(0, dash), &used);
                if (used != (dash == std::string::npos ? item.size() : dash)) throw std::invalid_argument(item);
                hi = dash == std::string::npos ? lo : std::stoull(item.substr(dash + 1), &used);
                if (dash != std::string::npos && used != item.size() - dash - 1) throw std::invalid_argument(item);
            } catch (const std::logic_error&) {
                throw_error(ErrorCode::kInvalidArgument, "--seeds takes seeds and ranges like 7301-7308,7351, not \"" + item + "\"");
            }
            if (hi < lo || hi - lo >= 100) throw_error(ErrorCode::kInvalidArgument, "--seeds: bad range \"" + item + "\"");
            for (std::uint64_t v = lo; v <= hi; ++v) seeds.push_back(v);
        }
        if (seeds.empty() || seeds.size() > 100) throw_error(ErrorCode::kInvalidArgument, "--seeds must name 1..100 people");
    }
    std::vector<sim::Lens> lenses;
    for (const auto& l : split(a.lenses)) {
        const auto lens = sim::parse_lens(l);
        if (!lens) throw_error(ErrorCode::kInvalidArgument, "unknown lens \"" + l + "\" (tele, middle, wide)");
        lenses.push_back(*lens);
    }
    std::vector<Pose> poses;
    for (const auto& p : split(a.poses)) {
        const auto pose = parse_pose(p);
        if (!pose || *pose == Pose::kNeutral) throw_error(ErrorCode::kInvalidArgument, "unknown expression \"" + p + "\"");
        poses.push_back(*pose);
    }
    const auto landmark_modes = split(a.landmarks);
    for (const auto& m : landmark_modes)
        if (m != "exact" && m != "clicks" && m != "auto")
            throw_error(ErrorCode::kInvalidArgument, "--landmarks takes exact, clicks and/or auto, not \"" + m + "\"");
    const bool uses_auto = std::find(landmark_modes.begin(), landmark_modes.end(), "auto") != landmark_modes.end();
    if (uses_auto) {
        if (a.auto_training < 2 || a.auto_training > 100) throw_error(ErrorCode::kInvalidArgument, "--auto-training must be 2..100");
        const bool overlap = std::any_of(seeds.begin(), seeds.end(), [&](std::uint64_t v) {
            return v >= a.auto_seed && v < a.auto_seed + static_cast<std::uint64_t>(a.auto_training);
        });
        if (overlap)
            throw_error(ErrorCode::kInvalidArgument, "--auto-seed: the automatic model's training people overlap the evaluated ones");
    }
    const auto mode = sim::parse_mode(a.mode);
    if (!mode) throw_error(ErrorCode::kInvalidArgument, "unknown scan mode \"" + a.mode + "\" (fine, fast)");
    if (a.expressions != "personal" && a.expressions != "plain")
        throw_error(ErrorCode::kInvalidArgument, "--expressions takes personal or plain, not \"" + a.expressions + "\"");
    if (a.checks != "on" && a.checks != "off") throw_error(ErrorCode::kInvalidArgument, "--checks takes on or off, not \"" + a.checks + "\"");
    if (!(a.depth_noise >= 0.0) || !(a.colour_noise >= 0.0) || !(a.click_sigma_mm >= 0.0))
        throw_error(ErrorCode::kInvalidArgument, "--depth-noise, --colour-noise and --click-sigma must be >= 0");
    // People: personal expression styles (the simulator's default), or the recipes that differ between
    // people by face size alone (the model's plain expressions, no per-scan micro-variation).
    const sim::PersonOptions people = a.expressions == "plain" ? sim::plain_expression_options() : sim::PersonOptions{};
    std::vector<processing::RefineMethod> methods;
    for (const auto& m : split(a.methods)) {
        const auto method = processing::parse_refine_method(m);
        if (!method) throw_error(ErrorCode::kInvalidArgument, "unknown method \"" + m + "\" (none, nicp, flow, both)");
        methods.push_back(*method);
    }
    if (lenses.empty() || poses.empty() || landmark_modes.empty() || methods.empty())
        throw_error(ErrorCode::kInvalidArgument, "--lenses, --poses, --landmarks and --methods must each name at least one");
    processing::PipelineOptions po;
    // The true jaw and temple landmarks can lie just off the scan (the sides of the face the scanner
    // does not see); they snap from up to 15 mm rather than leaving the scan out.
    po.correspondence.max_landmark_distance_mm = 15.0;
    if (a.reference) po.correspondence = processing::with_reference_rules(po.correspondence);
    if (a.landmark_snap_mm >= 0.0) po.correspondence.landmark_snap_mm = a.landmark_snap_mm;
    if (a.fallback_radius >= 0.0) po.correspondence.fallback_radius_factor = a.fallback_radius;
    if (a.ray_bound > 0.0) po.correspondence.ray_bound_factor = a.ray_bound;
    if (a.contour == "closest") po.correspondence.contour_along_normal = false;
    else if (a.contour == "normal") po.correspondence.contour_along_normal = true;
    else if (!a.contour.empty())
        throw_error(ErrorCode::kInvalidArgument, "--contour takes normal or closest, not \"" + a.contour + "\"");
    if (!a.stiffness.empty()) {
        po.nonrigid.stiffness.clear();
        for (const auto& s : split(a.stiffness)) po.nonrigid.stiffness.push_back(std::stod(s));
    }
    if (a.landmark_weight >= 0.0) po.nonrigid.landmark_weight = a.landmark_weight;
    if (a.gamma > 0.0) po.nonrigid.gamma = a.gamma;
    if (a.prior_weight >= 0.0) po.nonrigid.prior_weight = a.prior_weight;
    if (a.robust_scale > 0.0) po.nonrigid.robust_scale_mm = a.robust_scale;
    if (a.iterations > 0) po.nonrigid.iterations_per_level = a.iterations;
    if (a.solver == "cholmod") po.nonrigid.solver = processing::SparseSolver::kCholmodSupernodal;
    else if (a.solver == "cg") po.nonrigid.solver = processing::SparseSolver::kConjugateGradient;
    else if (a.solver == "ldlt") po.nonrigid.solver = processing::SparseSolver::kSimplicialLdlt;
    else if (!a.solver.empty()) throw_error(ErrorCode::kInvalidArgument, "--solver takes ldlt or cholmod, not \"" + a.solver + "\"");
    processing::validate_nonrigid_options(po.nonrigid);
    if (a.flow_iterations > 0) po.photometric.iterations = a.flow_iterations;
    if (a.flow_smoothing >= 0.0) po.photometric.smoothing = a.flow_smoothing;
    if (a.flow_sigma > 0.0) po.photometric.normalise_sigma_px = a.flow_sigma;
    if (a.flow_inconsistency > 0.0) po.photometric.max_inconsistency_px = a.flow_inconsistency;
    if (a.flow_landmarks >= 0) po.photometric.move_landmarks = a.flow_landmarks == 1;
    if (a.flow_misregistration >= 0) po.photometric.estimate_misregistration = a.flow_misregistration == 1;
    processing::validate_photometric_options(po.photometric);
    // The bare pass is refined by each method afterwards: it keeps the colour images when any method reads them.
    processing::PipelineOptions bare_options = po;
    for (const auto method : methods)
        if (processing::refine_method_uses_colour(method)) bare_options.refine = method;

    sim::ScannerOptions scanner;
    scanner.mode = *mode;
    scanner.distance_mm = a.distance_mm;
    scanner.precision_mm *= a.depth_noise;
    scanner.colour_noise = a.colour_noise;
    scanner.drift_speed_mm_s = a.drift_mm_s;
    scanner.drift_rotation_deg_s = a.drift_deg_s;
    scanner.threads = 1;
    sim::validate_scanner_options(scanner);

    progress("loading the face model", a.json);
    const auto& model = processing::default_face_model();
    std::map<std::string, Cell> cells;  // "method/landmarks/lens"
    nlohmann::json skipped = nlohmann::json::array();
    const auto t0 = std::chrono::steady_clock::now();
    std::map<std::string, int> scored, flagged;  // "landmarks/lens" -> scans scored; automatic fits flagged for review
    for (const auto lens : lenses) {
        sim::ScannerOptions so = scanner;
        so.lens = lens;
        // The automatic landmarks' model: people apart from the evaluated ones, scanned with the same
        // settings and corresponded from their true landmarks (sim/landmark_data.h).
        std::optional<processing::LandmarkModel> landmark_model;
        if (uses_auto) {
            progress("training the automatic landmarks on " + std::to_string(a.auto_training) + " people (" + std::string(sim::lens_name(lens)) + ")",
                     a.json);
            std::vector<Pose> training_poses{Pose::kNeutral};
            training_poses.insert(training_poses.end(), poses.begin(), poses.end());
            landmark_model = processing::train_landmark_model(sim::simulated_landmark_training_set(model, a.auto_seed, a.auto_training, training_poses, so));
        }
        for (std::size_t k = 0; k < seeds.size(); ++k) {
            const std::uint64_t seed = seeds[k];
            progress("person " + std::to_string(seed) + " (" + std::string(sim::lens_name(lens)) + ", " + std::to_string(k + 1) + " of " +
                         std::to_string(seeds.size()) + ")",
                     a.json);
            const sim::Person person = sim::make_person(model, seed, people);
            const sim::AlbedoTexture albedo = sim::paint_albedo(model, person);
            std::vector<sim::PersonScan> scans;
            scans.push_back(sim::scan_person(model, person, albedo, Pose::kNeutral, 0, so, people));
            for (const auto pose : poses) scans.push_back(sim::scan_person(model, person, albedo, pose, 0, so, people));
            std::vector<sim::ScanTruthRecord> records;
            for (const auto& s : scans) records.push_back(sim::make_truth_record(s, seed, 1, "still"));
            for (const auto& lm_mode : landmark_modes) {
                const std::string cell_key = lm_mode + "/" + std::string(sim::lens_name(lens));
                std::vector<processing::CorrespondedScan> bare;
                std::vector<std::size_t> used;  // index into scans of each bare result
                const auto reject = [&](const std::string& pose, const std::string& reason) {
                    skipped.push_back({{"seed", seed}, {"lens", sim::lens_name(lens)}, {"landmarks", lm_mode}, {"pose", pose}, {"reason", reason}});
                };
                for (std::size_t i = 0; i < scans.size(); ++i) {
                    processing::PoseScan ps;
                    ps.pose = std::string(pose_name(i == 0 ? Pose::kNeutral : poses[i - 1]));
                    ps.range = scans[i].scan.scan.range;
                    ps.colour = scans[i].scan.scan.colour;
                    processing::ScanMesh raw;
                    try {
                        raw = processing::mesh_from_range_image(ps.range, &*ps.colour, bare_options.mesh);
                    } catch (const Error& e) {
                        if (e.code() != ErrorCode::kCorrupt) throw;  // no face in the range image: a retake
                        reject(ps.pose, e.what());
                        if (i == 0) break;
                        continue;
                    }
                    if (lm_mode == "exact") {
                        ps.landmarks = scans[i].truth.landmarks;
                    } else if (lm_mode == "clicks") {
                        sim::OperatorOptions oo;
                        oo.seed = seed * 1000 + i;
                        oo.click_sigma_mm = a.click_sigma_mm;
                        ps.landmarks = sim::place_landmarks(scans[i].scan.scan.raw, scans[i].truth.landmarks, oo).landmarks;
                    } else {
                        processing::AutoLandmarkOptions ao;
                        ao.min_training_subjects = std::min(ao.min_training_subjects, a.auto_training);
                        try {
                            const auto fit = processing::place_landmarks_automatically(*landmark_model, raw, &*ps.colour, ao);
                            ps.landmarks = fit.positions;
                            flagged[cell_key] += fit.needs_review ? 1 : 0;
                        } catch (const Error& e) {
                            if (e.code() != ErrorCode::kInvalidArgument && e.code() != ErrorCode::kNotFound) throw;
                            reject(ps.pose, std::string("automatic landmarks: ") + e.what());
                            if (i == 0) break;
                            continue;
                        }
                    }
                    try {
                        processing::CorrespondedScan c = processing::correspond_scan(ps, std::move(raw), bare_options);
                        if (a.checks == "on") {
                            // The station's own verdict (capture/station.cpp): the scan's checks, and for an
                            // expression those against the accepted neutral.
                            processing::QualityReport quality = c.quality;
                            if (i > 0) quality.merge(processing::relate_to_neutral(c, bare[0], bare_options).quality);
                            if (!quality.passed()) {
                                reject(ps.pose, "retake: " + quality.reasons());
                                if (i == 0) break;
                                continue;
                            }
                        }
                        bare.push_back(std::move(c));
                        used.push_back(i);
                    } catch (const Error& e) {
                        // Landmarks that do not lie on the scan: the station would ask for a retake.
                        if (e.code() != ErrorCode::kInvalidArgument) throw;
                        reject(ps.pose, e.what());
                        if (i == 0) break;
                    }
                }
                if (used.empty() || used[0] != 0) continue;
                scored[cell_key] += static_cast<int>(used.size()) - 1;
                for (const auto method : methods) {
                    processing::PipelineOptions mo = po;
                    mo.refine = method;
                    Cell& cell = cells[std::string(processing::refine_method_name(method)) + "/" + cell_key];
                    std::vector<processing::CorrespondedScan> refined(bare.begin() + 1, bare.end());
                    std::vector<processing::PoseResult> related;
                    std::vector<sim::PoseTruthInput> inputs;
                    for (std::size_t i = 0; i < refined.size(); ++i) {
                        processing::refine_correspondence(refined[i], bare[0], mo);
                        cell.refine_ms.push_back(refined[i].times.refinement_ms);
                        if (refined[i].photometric) cell.flow_ms.push_back(refined[i].photometric->total_ms);
                        if (refined[i].refinement) cell.factorise_ms.push_back(refined[i].refinement->factorise_ms);
                        related.push_back(processing::relate_to_neutral(refined[i], bare[0], mo));
                    }
                    for (std::size_t i = 0; i < refined.size(); ++i)
                        inputs.push_back({&records[used[i + 1]], &scans[used[i + 1]].truth.face_vertices, &refined[i].correspondence.mesh.V});
                    const auto truths = sim::evaluate_subject_poses(model, records[0], scans[0].truth.face_vertices,
                                                                    bare[0].correspondence.mesh.V, inputs);
                    for (std::size_t i = 0; i < refined.size(); ++i) {
                        const std::string pose(pose_name(poses[used[i + 1] - 1]));
                        const auto& c = truths[i].correspondence;
                        auto& e = cell.error[pose];
                        e.insert(e.end(), c.error_mm.begin(), c.error_mm.end());
                        auto& r = cell.region[pose];
                        r.insert(r.end(), c.region.begin(), c.region.end());
                        cell.matrix[pose].push_back(
                            std::sqrt((related[i].displacement - truths[i].true_displacement).rowwise().squaredNorm().mean()));
                        const Eigen::Vector3d tip = bare[0].correspondence.mesh.V.row(*processing::base_face().index_of("nose_tip")).transpose();
                        const auto align = sim::alignment_error(records[0], records[used[i + 1]], related[i].alignment.expression_to_neutral, tip);
                        cell.rotation_deg[pose].push_back(align.rotation_deg);
                        cell.translation_mm[pose].push_back(align.translation_mm);
                        cell.folded[pose].push_back(related[i].mesh_quality.folded);
                        cell.raw_folded[pose].push_back(related[i].raw_mesh_quality.folded);
                        const Positions& N = bare[0].correspondence.mesh.V;
                        cell.truth_folded[pose].push_back(
                            processing::measure_mesh_quality(N, N + truths[i].true_displacement, processing::corresponded_triangles()).folded);
                    }
                    for (const auto& [pose, rms] : transfer_error(cell.previous_measured, cell.previous_true, bare[0].correspondence.mesh.V))
                        cell.transfer[pose].push_back(rms);
                    cell.previous_measured = {bare[0].correspondence.mesh.V, {}, {}};
                    cell.previous_true = cell.previous_measured;
                    for (std::size_t i = 0; i < refined.size(); ++i) {
                        const std::string pose(pose_name(poses[used[i + 1] - 1]));
                        cell.previous_measured.names.push_back(pose);
                        cell.previous_measured.displacements.push_back(related[i].displacement);
                        cell.previous_true.names.push_back(pose);
                        cell.previous_true.displacements.push_back(truths[i].true_displacement);
                    }
                }
            }
        }
    }
    nlohmann::json j;
    j["subjects"] = seeds.size();
    j["seeds"] = seeds;
    j["simulator"] = {{"mode", a.mode},         {"distance_mm", a.distance_mm},   {"depth_noise", a.depth_noise},
                      {"colour_noise", a.colour_noise}, {"drift_mm_s", a.drift_mm_s}, {"drift_deg_s", a.drift_deg_s},
                      {"expressions", a.expressions}, {"click_sigma_mm", a.click_sigma_mm}};
    j["checks"] = a.checks;
    if (uses_auto) j["automatic_landmarks"] = {{"training_people", a.auto_training}, {"first_seed", a.auto_seed}, {"flagged_for_review", flagged}};
    j["scored_scans"] = scored;
    j["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    j["nonrigid"] = {{"stiffness", po.nonrigid.stiffness},
                     {"iterations_per_level", po.nonrigid.iterations_per_level},
                     {"landmark_weight", po.nonrigid.landmark_weight},
                     {"gamma", po.nonrigid.gamma},
                     {"robust_scale_mm", po.nonrigid.robust_scale_mm},
                     {"prior_weight", po.nonrigid.prior_weight}};
    j["photometric"] = {{"iterations", po.photometric.iterations},
                        {"smoothing", po.photometric.smoothing},
                        {"normalise_sigma_px", po.photometric.normalise_sigma_px},
                        {"max_inconsistency_px", po.photometric.max_inconsistency_px},
                        {"move_landmarks", po.photometric.move_landmarks},
                        {"estimate_misregistration", po.photometric.estimate_misregistration},
                        {"min_angle_deg", po.photometric.min_angle_deg},
                        {"min_angle_fraction", po.photometric.min_angle_fraction}};
    for (const auto& [key, cell] : cells) j["results"][key] = cell_json(cell);
    j["skipped"] = skipped;
    if (!a.out.empty()) write_file_atomically(a.out, j.dump(2) + "\n");
    if (a.json) {
        std::cout << j.dump() << std::endl;
        return;
    }
    for (const auto& sk : skipped)
        std::printf("rejected: person %llu %s %s %s: %s\n", static_cast<unsigned long long>(sk["seed"].get<std::uint64_t>()),
                    sk["lens"].get<std::string>().c_str(), sk["landmarks"].get<std::string>().c_str(), sk["pose"].get<std::string>().c_str(),
                    sk["reason"].get<std::string>().c_str());
    for (const auto& [key, n] : scored)
        std::printf("%s: %d expression scans scored, %d captures rejected (a rejected neutral drops its person)\n", key.c_str(), n,
                    static_cast<int>(std::count_if(skipped.begin(), skipped.end(), [&](const nlohmann::json& sk) {
                        return sk["landmarks"].get<std::string>() + "/" + sk["lens"].get<std::string>() == key;
                    })));
    std::printf("%-26s %-10s %7s %7s %8s %9s %9s\n", "method/landmarks/lens", "pose", "mean", "p95", ">5mm %", "matrix", "transfer");
    for (const auto& [key, r] : j["results"].items()) {
        const auto transfer_of = [&](const std::string& pose) {
            const auto& t = r["transfer_rms_mm"]["per_pose"];
            return t.contains(pose) ? t[pose].get<double>() : std::nan("");
        };
        for (const auto& [pose, f] : r["per_pose"].items())
            std::printf("%-26s %-10s %7.3f %7.3f %8.2f %9.3f %9.3f\n", key.c_str(), pose.c_str(), f["mean"].get<double>(), f["p95"].get<double>(),
                        100.0 * f["over_5mm"].get<double>(), r["matrix_rms_mm"]["per_pose"][pose]["mean"].get<double>(), transfer_of(pose));
        const auto& f = r["correspondence_mm"];
        std::printf("%-26s %-10s %7.3f %7.3f %8.2f %9.3f %9.3f   refine %.0f ms (factorise %.0f, flow %.0f)\n", key.c_str(), "ALL",
                    f["mean"].get<double>(), f["p95"].get<double>(), 100.0 * f["over_5mm"].get<double>(), r["matrix_rms_mm"]["mean"].get<double>(),
                    r["transfer_rms_mm"]["count"].get<std::size_t>() ? r["transfer_rms_mm"]["mean"].get<double>() : std::nan(""),
                    r["refine_ms"]["mean"].get<double>(), r["refine_ms"]["factorise_mean"].get<double>(), r["refine_ms"]["flow_mean"].get<double>());
        std::printf("%-26s   alignment %.2f deg / %.2f mm (p95 %.2f / %.2f, max %.2f / %.2f); folded stored %.1f, raw %.1f, truth %.1f\n", "",
                    r["alignment"]["rotation_deg"]["mean"].get<double>(), r["alignment"]["translation_mm"]["mean"].get<double>(),
                    r["alignment"]["rotation_deg"]["p95"].get<double>(), r["alignment"]["translation_mm"]["p95"].get<double>(),
                    r["alignment"]["rotation_deg"]["max"].get<double>(), r["alignment"]["translation_mm"]["max"].get<double>(),
                    r["folded_triangles"]["stored"]["mean"].get<double>(), r["folded_triangles"]["raw"]["mean"].get<double>(),
                    r["folded_triangles"]["truth"]["mean"].get<double>());
        for (const auto& [region, g] : r["per_region"].items())
            std::printf("%-26s   %-8s %7.3f %7.3f %8.2f\n", "", region.c_str(), g["mean"].get<double>(), g["p95"].get<double>(),
                        100.0 * g["over_5mm"].get<double>());
    }
}

void add_eval_correspondence_command(CLI::App& app, int& exit_status) {
    auto a = std::make_shared<EvalCorrArgs>();
    auto* cmd = app.add_subcommand("eval-correspondence",
                                   "Score the bare correspondence and its refinements against the simulator's truth (simulation only; minutes)");
    cmd->add_option("--subjects", a->subjects, "simulated people (default 10)");
    cmd->add_option("--seed", a->seed, "first person's seed (default 101: held out from the tests and the tuning)");
    cmd->add_option("--seeds", a->seeds, "the people by seed, comma-separated seeds and ranges (7301-7308,7351-7352); replaces --seed and --subjects");
    cmd->add_option("--lenses", a->lenses, "comma-separated: tele, middle, wide (default middle,wide)");
    cmd->add_option("--poses", a->poses, "comma-separated expressions (default the six)");
    cmd->add_option("--landmarks", a->landmarks,
                    "comma-separated: exact (the truth), clicks (the simulated operator, --click-sigma), auto (the automatic model, "
                    "--auto-training) (default exact,clicks)");
    cmd->add_option("--click-sigma", a->click_sigma_mm, "the simulated operator's clicking error, mm per axis of the view plane (default 1)");
    cmd->add_option("--auto-training", a->auto_training,
                    "people the automatic landmarks' model is trained on, scanned with the same settings and corresponded from their "
                    "true landmarks (default 10)");
    cmd->add_option("--auto-seed", a->auto_seed, "first training person of the automatic model (default 5001; must not overlap the evaluated people)");
    cmd->add_option("--mode", a->mode, "scan mode: fine (640 x 480 in 2.5 s) or fast (320 x 240 in 0.3 s) (default fine)");
    cmd->add_option("--distance", a->distance_mm, "scanner to nose tip, mm, 600-2500 (default 1200)");
    cmd->add_option("--depth-noise", a->depth_noise, "scale of the scanner's depth noise model (default 1; 0: none)");
    cmd->add_option("--colour-noise", a->colour_noise, "colour sensor noise sigma, 8-bit levels (default 1; 0: none)");
    cmd->add_option("--drift", a->drift_mm_s, "head drift during the sweep, mm/s (default 1.5; 0: held still)");
    cmd->add_option("--drift-rotation", a->drift_deg_s, "head rotation during the sweep, deg/s (default 0.3)");
    cmd->add_option("--expressions", a->expressions,
                    "personal (each person's own expression style, the default) or plain (the recipes; people differ by face size only)");
    cmd->add_option("--checks", a->checks,
                    "on: a scan the station would retake (its quality checks; landmarks off the scan) is rejected, not scored (default); off: score all");
    cmd->add_flag("--reference", a->reference,
                  "the method's reference conditions: --depth-noise 0 --colour-noise 0 --drift 0 --drift-rotation 0 --expressions plain "
                  "--landmarks exact --methods none, and the projection rules measured at the reference (--landmark-snap 0.5 --fallback-radius 0 "
                  "--contour normal; options given explicitly win)");
    cmd->add_option("--methods", a->methods, "comma-separated: none, nicp, flow, both (default all four)");
    cmd->add_option("--out", a->out, "write the figures as JSON to this file");
    cmd->add_option("--landmark-snap", a->landmark_snap_mm,
                    "correspondence: landmarks within this many mm of the scan go to the closest point, others along the normal or stay "
                    "(default 1000: all snap; --reference 0.5)");
    cmd->add_option("--fallback-radius", a->fallback_radius,
                    "correspondence: where a projection line misses, the closest point within this many edge lengths (default 1; --reference "
                    "0: keep the subdivided position)");
    cmd->add_option("--ray-bound", a->ray_bound, "correspondence: projection line length, in edge lengths (default 1.5)");
    cmd->add_option("--contour", a->contour,
                    "correspondence: the outer contour's vertices project to the closest point (closest, the default) or along the normal "
                    "(normal, as --reference)");
    cmd->add_option("--stiffness", a->stiffness, "NICP stiffness schedule, comma-separated, stiff to loose");
    cmd->add_option("--landmark-weight", a->landmark_weight, "NICP landmark weight at the first level");
    cmd->add_option("--gamma", a->gamma, "NICP weight of the translational part");
    cmd->add_option("--prior-weight", a->prior_weight, "NICP weight of the bare result as a prior (0: the scan alone)");
    cmd->add_option("--robust-scale", a->robust_scale, "NICP robust scale (mm)");
    cmd->add_option("--iterations", a->iterations, "NICP iterations per stiffness level");
    cmd->add_option("--solver", a->solver, "NICP sparse factorisation: ldlt (Eigen SimplicialLDLT) or cholmod (CHOLMOD supernodal)");
    cmd->add_option("--flow-iterations", a->flow_iterations, "flow: outer passes (resample, flow, move)");
    cmd->add_option("--flow-smoothing", a->flow_smoothing, "flow: weight of the smoothing over the mesh's edges");
    cmd->add_option("--flow-sigma", a->flow_sigma, "flow: sigma (pixels) of the local contrast normalisation");
    cmd->add_option("--flow-inconsistency", a->flow_inconsistency, "flow: largest forward-backward residual (pixels)");
    cmd->add_option("--flow-landmarks", a->flow_landmarks, "flow: 1 moves the 48 landmark vertices too, 0 holds them");
    cmd->add_option("--flow-misregistration", a->flow_misregistration,
                    "flow: 1 estimates each scan's colour-to-range misregistration from its shading first, 0 does not");
    cmd->add_flag("--json", a->json, "print the figures as one JSON object");
    cmd->callback([a, cmd, &exit_status] {
        if (a->reference) {
            if (!cmd->count("--depth-noise")) a->depth_noise = 0.0;
            if (!cmd->count("--colour-noise")) a->colour_noise = 0.0;
            if (!cmd->count("--drift")) a->drift_mm_s = 0.0;
            if (!cmd->count("--drift-rotation")) a->drift_deg_s = 0.0;
            if (!cmd->count("--expressions")) a->expressions = "plain";
            if (!cmd->count("--landmarks")) a->landmarks = "exact";
            if (!cmd->count("--methods")) a->methods = "none";
        }
        exit_status = run_reporting_errors(a->json, [&] { run(*a); });
    });
}
const bool kRegistered = register_command(add_eval_correspondence_command);

}  // namespace
}  // namespace facestation::ui
