// `facestation demo`: the station's whole job on the simulator, as in the paper's experiment: ten
// people enrolled through the workflow (a scripted person who sometimes moves or blinks forces
// retakes), processed on both cores, scored against the simulator's truth, and written out: the
// catalogue, report.json, summary.txt, and per person the corresponded meshes and the matrices.
#include <algorithm>
#include <array>
#include <chrono>
#include <map>
#include <fstream>
#include <iostream>

#include "console_events.h"
#include "facestation/capture/processing_jobs.h"
#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"
#include "facestation/core/mesh_io.h"
#include "facestation/processing/face_model.h"
#include "facestation/processing/transfer.h"
#include "facestation/ui/cli_support.h"
#include "facestation/faces/catalogue_faces.h"
#include "facestation/faces/figures.h"
#include "facestation/storage/provenance.h"
#include "sim_enrolment.h"

namespace facestation::ui {
namespace {

struct DemoArgs {
    std::string out = "facestation-demo";
    int subjects = 10;
    std::uint64_t seed = 1;
    double time_scale = 0.01;
    bool json = false, verbose = false;
};

// Leave one person out: each person's expressions predicted from their neutral alone,
// by transfer from the average of the other people and from one other person (the previous one), against
// the person's own measured expressions (the corresponded meshes in the neutral's frame). Per pose,
// every vertex's distance pooled over people: mean and p95, mm.
nlohmann::json transfer_leave_one_out(const std::filesystem::path& data) {
    const storage::Catalogue catalogue = faces::open_catalogue_read_only(data);
    std::vector<processing::PoseBasis> people;
    for (const auto& s : faces::processed_subjects(catalogue)) people.push_back(faces::load_face(catalogue, s, false).basis);
    nlohmann::json table = nlohmann::json::object();
    if (people.size() < 3) return table;
    std::map<std::string, std::array<std::vector<double>, 2>> errors;  // pose -> {average base, single base}
    for (std::size_t i = 0; i < people.size(); ++i) {
        std::vector<processing::PoseBasis> others;
        for (std::size_t k = 0; k < people.size(); ++k)
            if (k != i) others.push_back(people[k]);
        const processing::PoseBasis bases[2] = {processing::average_pose_basis(others), people[(i + people.size() - 1) % people.size()]};
        for (int b = 0; b < 2; ++b) {
            const auto t = processing::transfer_poses(bases[b], people[i].neutral).target;
            for (std::size_t p = 0; p < people[i].names.size(); ++p) {
                const auto it = std::find(t.names.begin(), t.names.end(), people[i].names[p]);
                if (it == t.names.end()) continue;
                const Positions& predicted = t.displacements[static_cast<std::size_t>(it - t.names.begin())];
                const Eigen::VectorXd d = (predicted - people[i].displacements[p]).rowwise().norm();
                auto& e = errors[people[i].names[p]][static_cast<std::size_t>(b)];
                e.insert(e.end(), d.data(), d.data() + d.size());
            }
        }
    }
    for (const auto& [pose, e] : errors) {
        const auto avg = summarise(e[0]), one = summarise(e[1]);
        table[pose] = {{"average_base", {{"mean", avg.mean}, {"p95", avg.p95}}}, {"single_base", {{"mean", one.mean}, {"p95", one.p95}}}};
    }
    return table;
}

double seconds_since(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// Per person: <pose>.ply (the corresponded mesh in the neutral's frame: neutral + M_k) and
// <pose>-displacements.csv (9,648 rows dx,dy,dz in mm).
void write_person_files(const storage::Catalogue& catalogue, const storage::Subject& subject, const std::filesystem::path& dir) {
    std::filesystem::create_directories(dir);
    const auto matrices = catalogue.records().displacements(subject.id);
    std::optional<Mesh> neutral;
    for (const auto& m : matrices) {
        if (!neutral) {
            const auto neutral_capture = storage::decode_provenance(m.provenance_detail).neutral_capture;
            if (neutral_capture) neutral = catalogue.records().mesh(*neutral_capture, 4);
            if (!neutral) throw_error(ErrorCode::kNotFound, subject.pseudonym + ": no corresponded neutral mesh");
            write_ply(dir / "neutral.ply", *neutral);
        }
        Mesh posed = *neutral;
        posed.V += m.D.cast<double>();
        write_ply(dir / (m.pose + ".ply"), posed);
        std::string csv = "dx_mm,dy_mm,dz_mm\n";
        char line[96];
        for (Eigen::Index i = 0; i < m.D.rows(); ++i) {
            std::snprintf(line, sizeof line, "%.4f,%.4f,%.4f\n", m.D(i, 0), m.D(i, 1), m.D(i, 2));
            csv += line;
        }
        write_file_atomically(dir / (m.pose + "-displacements.csv"), csv);
    }
}

std::string figure(const nlohmann::json& j) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.2f mean, %.2f p95", j.at("mean").get<double>(), j.at("p95").get<double>());
    return buf;
}

void run(const DemoArgs& a) {
    if (a.subjects < 1 || a.subjects > 200) throw_error(ErrorCode::kInvalidArgument, "--subjects must be between 1 and 200");
    const std::filesystem::path out(a.out), data = out / "data", truth = out / "truth";
    std::error_code ec;
    if (std::filesystem::exists(data / "catalogue.db", ec))
        throw_error(ErrorCode::kInvalidArgument, out.string() + " already holds a demo: remove it or choose another --out");
    const auto start = std::chrono::steady_clock::now();
    progress("loading the face model", a.json);
    const auto& model = processing::default_face_model();
    storage::CatalogueOptions co;
    co.create = true;
    co.actor = "demo";
    storage::Catalogue catalogue(data, co);

    capture::EventBus events;
    if (a.verbose) events.subscribe(console_event_sink(ConsoleStyle::kHuman));
    nlohmann::json people = nlohmann::json::array();
    int accepted = 0, retakes = 0;
    std::vector<std::string> reasons;
    const auto enrol_start = std::chrono::steady_clock::now();
    for (int i = 0; i < a.subjects; ++i) {
        SimEnrolmentOptions o;
        o.subject_seed = a.seed + static_cast<std::uint64_t>(i);
        o.time_scale = a.time_scale;
        o.countdown_s = 3;
        o.truth_dir = truth;
        const auto t = std::chrono::steady_clock::now();
        const auto r = run_sim_enrolment(catalogue, o, events);
        nlohmann::json behaviours = nlohmann::json::array();
        for (const auto& s : r.scans)
            behaviours.push_back({{"pose", s.pose}, {"attempt", s.attempt}, {"behaviour", sim::behaviour_name(s.behaviour)}});
        const int person_accepted = r.summary.accepted;
        accepted += person_accepted;
        retakes += r.summary.retakes;
        for (const auto& reason : r.summary.rejection_reasons) reasons.push_back(r.pseudonym + " " + reason);
        people.push_back({{"subject", r.pseudonym},
                          {"seed", o.subject_seed},
                          {"captures_accepted", person_accepted},
                          {"retakes", r.summary.retakes},
                          {"rejections", r.summary.rejection_reasons},
                          {"scans", behaviours},
                          {"enrolment_s", seconds_since(t)}});
        progress("enrolled " + r.pseudonym + " (" + std::to_string(i + 1) + "/" + std::to_string(a.subjects) + "): " +
                     std::to_string(person_accepted) + " accepted, " + std::to_string(r.summary.retakes) + " retakes",
                 a.json);
    }
    const double enrol_s = seconds_since(enrol_start);

    progress("processing " + std::to_string(a.subjects) + " people on 2 workers", a.json);
    const auto process_start = std::chrono::steady_clock::now();
    capture::JobRunOptions jo;
    jo.workers = 2;
    const auto jobs = capture::run_processing_jobs(data, jo);
    const double process_s = seconds_since(process_start);
    processing::StageTimes stages;
    double load_ms = 0, store_ms = 0;
    for (const auto& j : jobs) {
        if (!j.succeeded) throw_error(ErrorCode::kInternal, "processing subject " + std::to_string(j.subject.value) + " failed: " + j.error);
        stages += j.result.times;
        load_ms += j.result.load_ms;
        store_ms += j.result.store_ms;
    }
    const double n = static_cast<double>(std::max<std::size_t>(1, jobs.size()));

    progress("writing meshes and matrices", a.json);
    for (const auto& s : catalogue.registry().subjects()) write_person_files(catalogue, s, out / "people" / s.pseudonym);
    progress("writing animations and the paper's figures", a.json);
    const auto animation_start = std::chrono::steady_clock::now();
    faces::write_animation_outputs(data, out / "animation");
    progress("transfer, leave one person out", a.json);
    const nlohmann::json loo = transfer_leave_one_out(data);
    const double animation_s = seconds_since(animation_start);

    progress("scoring against the simulator's truth", a.json);
    const auto eval_start = std::chrono::steady_clock::now();
    const auto evaluation = sim::evaluate_enrolment(model, load_eval_inputs(data, truth));
    const nlohmann::json accuracy = evaluation.to_json();
    const double eval_s = seconds_since(eval_start);

    nlohmann::json report{
        {"people", a.subjects},
        {"captures_accepted", accepted},
        {"retakes", retakes},
        {"rejections", reasons},
        {"subjects", people},
        {"seconds", {{"enrolment", enrol_s}, {"processing", process_s}, {"animation", animation_s}, {"evaluation", eval_s}, {"total", seconds_since(start)}}},
        {"processing_ms_per_person",
         {{"load", load_ms / n},
          {"mesh", stages.mesh_ms / n},
          {"correspondence", stages.correspondence_ms / n},
          {"alignment", stages.alignment_ms / n},
          {"displacement", stages.displacement_ms / n},
          {"store", store_ms / n},
          {"total", (stages.total_ms() + load_ms + store_ms) / n}}},
        {"accuracy", accuracy},
        {"transfer_leave_one_out_mm", loo}};
    write_file_atomically(out / "report.json", report.dump(2) + "\n");

    std::string summary;
    auto line = [&](const std::string& s) { summary += s + "\n"; };
    line("FaceStation demo: " + std::to_string(a.subjects) + " simulated people");
    line("captures accepted: " + std::to_string(accepted) + ", retakes: " + std::to_string(retakes));
    for (const auto& r : reasons) line("  retake " + r);
    char buf[256];
    std::snprintf(buf, sizeof buf, "time: enrolment %.1f s, processing %.1f s (2 workers), animation %.1f s, evaluation %.1f s, total %.1f s",
                  enrol_s, process_s, animation_s, eval_s, seconds_since(start));
    line(buf);
    std::snprintf(buf, sizeof buf, "processing per person (ms): load %.0f, mesh %.0f, correspondence %.0f, alignment %.0f, "
                  "displacement %.0f, store %.0f", load_ms / n, stages.mesh_ms / n, stages.correspondence_ms / n,
                  stages.alignment_ms / n, stages.displacement_ms / n, store_ms / n);
    line(buf);
    line("accuracy against the simulator's truth:");
    line("  correspondence error (mm):      " + figure(accuracy.at("correspondence_mm")));
    line("  alignment, stable mask:         " + figure(accuracy.at("alignment").at("rotation_deg")) + " deg; " +
         figure(accuracy.at("alignment").at("translation_mm")) + " mm");
    line("  alignment, whole-face ICP:      " + figure(accuracy.at("alignment").at("whole_face").at("rotation_deg")) + " deg; " +
         figure(accuracy.at("alignment").at("whole_face").at("translation_mm")) + " mm");
    line("  displacement matrix RMS (mm):   " + figure(accuracy.at("matrix_rms_mm")) + " (no alignment: " +
         figure(accuracy.at("matrix_rms_mm").at("naive")) + ")");
    line("  landmark clicks (mm):           " + figure(accuracy.at("landmark_mm")));
    if (accuracy.contains("mesh_quality")) {
        // Folded triangles per own pose (of 18,944) beside the count the true skin motion gives: the floor.
        const auto& q = accuracy.at("mesh_quality");
        const auto count = [](const nlohmann::json& f) {
            char buf[64];
            std::snprintf(buf, sizeof buf, "%.1f mean, %.0f max", f.at("mean").get<double>(), f.at("max").get<double>());
            return std::string(buf);
        };
        line("  folded triangles per pose:      " + count(q.at("folded")) + " (raw matrices " + count(q.at("raw_folded")) +
             "; truth " + count(q.at("truth_folded")) + ")");
    }
    if (!loo.empty()) {
        line("transfer from the neutral alone, leave one person out (mm, mean / p95; average base vs one other person):");
        for (const auto& [pose, f] : loo.items()) {
            std::snprintf(buf, sizeof buf, "  %-12s %5.2f / %5.2f   vs   %5.2f / %5.2f", pose.c_str(), f["average_base"]["mean"].get<double>(),
                          f["average_base"]["p95"].get<double>(), f["single_base"]["mean"].get<double>(), f["single_base"]["p95"].get<double>());
            line(buf);
        }
    }
    line("files: " + (out / "report.json").string() + ", " + (out / "people").string() + "/<subject>/<pose>.ply, " +
         (out / "animation").string() + " (face.glb per person, the paper's figures, an MP4), " + data.string() + " (catalogue)");
    write_file_atomically(out / "summary.txt", summary);
    if (a.json) std::cout << report.dump() << std::endl;
    else std::cout << summary;
}

void add_demo_command(CLI::App& app, int& exit_status) {
    auto args = std::make_shared<DemoArgs>();
    auto* cmd = app.add_subcommand("demo", "The whole station on the simulator: enrol N people (10 as in the paper), process them, "
                                           "score the results against the truth and write them to a folder");
    cmd->add_option("--out", args->out, "output folder (must not hold a demo already)")->capture_default_str();
    cmd->add_option("--subjects", args->subjects, "how many simulated people")->capture_default_str();
    cmd->add_option("--seed", args->seed, "seed of the first person (the others follow)")->capture_default_str();
    cmd->add_option("--time-scale", args->time_scale, "real seconds per device second")->capture_default_str();
    cmd->add_flag("--verbose", args->verbose, "show every station event (prompts, countdowns, scans, verdicts)");
    on_run(*cmd, args->json, "print report.json on stdout", exit_status, [args] { run(*args); });
}
const bool kRegistered = register_command(add_demo_command);

}  // namespace
}  // namespace facestation::ui
