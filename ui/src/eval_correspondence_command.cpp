// `facestation eval-correspondence`: the bare correspondence and its refinements scored against the
// simulator's truth on held-out simulated people (issue 14, item 3): correspondence error (mean, p95,
// share over 5 mm; per expression and region), the displacement matrix's RMS error and the transfer error
// it causes, with exact and clicked landmarks and per lens. Simulation only; runs outside CI (minutes),
// writes JSON.
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"
#include "facestation/processing/face_model.h"
#include "facestation/processing/pipeline.h"
#include "facestation/processing/transfer.h"
#include "facestation/sim/correspondence_eval.h"
#include "facestation/sim/enrolment_eval.h"
#include "facestation/sim/expression_recipes.h"
#include "facestation/sim/person_scan.h"
#include "facestation/sim/scan_truth_record.h"
#include "facestation/sim/simulated_operator.h"
#include "facestation/ui/cli_support.h"

namespace facestation::ui {
namespace {

struct EvalCorrArgs {
    int subjects = 10;
    std::uint64_t seed = 101;  // held out: the tests and the tuning used people 1-3
    std::string lenses = "middle,wide";
    std::string poses = "joy,sadness,surprise,fear,anger,disgust";
    std::string landmarks = "exact,clicks";
    std::string methods = "none,nicp,flow,both";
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
    return {{"correspondence_mm", figure(all)},
            {"per_pose", per_pose},
            {"per_region", regions},
            {"matrix_rms_mm", {{"mean", ms.mean}, {"p95", ms.p95}, {"per_pose", matrix_per_pose}}},
            {"transfer_rms_mm", {{"mean", summarise(all_transfer).mean}, {"count", all_transfer.size()}, {"per_pose", transfer_per_pose}}},
            {"refine_ms", {{"mean", t.mean}, {"max", t.max}, {"factorise_mean", summarise(c.factorise_ms).mean}, {"flow_mean", summarise(c.flow_ms).mean}}}};
}

void run(const EvalCorrArgs& a) {
    if (a.subjects < 1 || a.subjects > 100) throw_error(ErrorCode::kInvalidArgument, "--subjects must be 1..100");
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
        if (m != "exact" && m != "clicks") throw_error(ErrorCode::kInvalidArgument, "--landmarks takes exact and/or clicks, not \"" + m + "\"");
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

    progress("loading the face model", a.json);
    const auto& model = processing::default_face_model();
    std::map<std::string, Cell> cells;  // "method/landmarks/lens"
    nlohmann::json skipped = nlohmann::json::array();
    const auto t0 = std::chrono::steady_clock::now();
    for (const auto lens : lenses) {
        sim::ScannerOptions so;
        so.lens = lens;
        so.threads = 1;
        for (int k = 0; k < a.subjects; ++k) {
            const std::uint64_t seed = a.seed + static_cast<std::uint64_t>(k);
            progress("person " + std::to_string(seed) + " (" + std::string(sim::lens_name(lens)) + ", " + std::to_string(k + 1) + " of " +
                         std::to_string(a.subjects) + ")",
                     a.json);
            const sim::Person person = sim::make_person(model, seed);
            const sim::AlbedoTexture albedo = sim::paint_albedo(model, person);
            std::vector<sim::PersonScan> scans;
            scans.push_back(sim::scan_person(model, person, albedo, Pose::kNeutral, 0, so));
            for (const auto pose : poses) scans.push_back(sim::scan_person(model, person, albedo, pose, 0, so));
            std::vector<sim::ScanTruthRecord> records;
            for (const auto& s : scans) records.push_back(sim::make_truth_record(s, seed, 1, "still"));
            for (const auto& mode : landmark_modes) {
                std::vector<processing::CorrespondedScan> bare;
                std::vector<std::size_t> used;  // index into scans of each bare result
                for (std::size_t i = 0; i < scans.size(); ++i) {
                    processing::PoseScan ps;
                    ps.pose = std::string(pose_name(i == 0 ? Pose::kNeutral : poses[i - 1]));
                    ps.range = scans[i].scan.scan.range;
                    ps.colour = scans[i].scan.scan.colour;
                    if (mode == "exact") {
                        ps.landmarks = scans[i].truth.landmarks;
                    } else {
                        sim::OperatorOptions oo;
                        oo.seed = seed * 1000 + i;
                        ps.landmarks = sim::place_landmarks(scans[i].scan.scan.raw, scans[i].truth.landmarks, oo).landmarks;
                    }
                    try {
                        bare.push_back(processing::correspond_scan(ps, bare_options));
                        used.push_back(i);
                    } catch (const Error& e) {
                        // The station would ask for a retake; the figures say how many were left out.
                        if (e.code() != ErrorCode::kInvalidArgument) throw;
                        skipped.push_back({{"seed", seed}, {"lens", sim::lens_name(lens)}, {"landmarks", mode}, {"pose", ps.pose}, {"reason", e.what()}});
                        if (i == 0) break;
                    }
                }
                if (used.empty() || used[0] != 0) continue;
                for (const auto method : methods) {
                    processing::PipelineOptions mo = po;
                    mo.refine = method;
                    Cell& cell = cells[std::string(processing::refine_method_name(method)) + "/" + mode + "/" + std::string(sim::lens_name(lens))];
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
    j["subjects"] = a.subjects;
    j["first_seed"] = a.seed;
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
        std::printf("skipped: person %llu %s %s %s: %s\n", static_cast<unsigned long long>(sk["seed"].get<std::uint64_t>()),
                    sk["lens"].get<std::string>().c_str(), sk["landmarks"].get<std::string>().c_str(), sk["pose"].get<std::string>().c_str(),
                    sk["reason"].get<std::string>().c_str());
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
    cmd->add_option("--lenses", a->lenses, "comma-separated: tele, middle, wide (default middle,wide)");
    cmd->add_option("--poses", a->poses, "comma-separated expressions (default the six)");
    cmd->add_option("--landmarks", a->landmarks, "exact and/or clicks (the simulated operator, 1 mm sigma) (default both)");
    cmd->add_option("--methods", a->methods, "comma-separated: none, nicp, flow, both (default all four)");
    cmd->add_option("--out", a->out, "write the figures as JSON to this file");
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
    cmd->callback([a, &exit_status] { exit_status = run_reporting_errors(a->json, [&] { run(*a); }); });
}
const bool kRegistered = register_command(add_eval_correspondence_command);

}  // namespace
}  // namespace facestation::ui
