// `facestation sim`: the simulator's front end. `sim dataset` writes simulated people scanned by the
// simulated VIVID 910 (with the operator's landmark files and, apart, the ground truth); `sim
// contact-sheet` draws one person's scans into a PNG for a person to look at.
#include <filesystem>
#include <iostream>

#include "facestation/core/error.h"
#include "facestation/processing/face_model.h"
#include "facestation/sim/dataset.h"
#include "facestation/ui/cli_support.h"

namespace facestation::ui {

namespace {

struct SimArgs {
    int subjects = 1;
    std::uint64_t seed = 1;
    std::string out, mode = "fine", lens = "middle", sheet_dir, sheet_out;
    double distance = 1200.0;
    double click_sigma = 1.0, mistake_rate = 0.0;
    bool json = false;
};

void run_dataset(const SimArgs& a) {
    sim::DatasetOptions o;
    o.subjects = a.subjects;
    o.seed = a.seed;
    o.out = a.out;
    const auto mode = sim::parse_mode(a.mode);
    if (!mode) throw_error(ErrorCode::kInvalidArgument, "unknown --mode '" + a.mode + "' (fine or fast)");
    const auto lens = sim::parse_lens(a.lens);
    if (!lens) throw_error(ErrorCode::kInvalidArgument, "unknown --lens '" + a.lens + "' (tele, middle or wide)");
    o.scanner.mode = *mode;
    o.scanner.lens = *lens;
    o.scanner.distance_mm = a.distance;
    o.operator_clicks.click_sigma_mm = a.click_sigma;
    o.operator_clicks.mistake_rate = a.mistake_rate;
    if (a.subjects < 1) throw_error(ErrorCode::kInvalidArgument, "--subjects must be at least 1");
    sim::validate_scanner_options(o.scanner);  // before the model loads: bad parameters fail fast
    progress("loading the face model", a.json);
    const auto& model = processing::default_face_model();
    const auto subjects = sim::write_dataset(model, o, [&](const std::string& line) { progress(line, a.json); });
    if (a.json) {
        nlohmann::json js = nlohmann::json::array();
        for (const auto& s : subjects) {
            nlohmann::json scans = nlohmann::json::array();
            for (const auto& sc : s.scans) scans.push_back({{"pose", sc.pose}, {"valid_vertices", sc.valid_vertices}, {"files", sc.files}});
            js.push_back({{"id", s.id}, {"scans", scans}});
        }
        std::cout << nlohmann::json{{"subjects", js}}.dump() << std::endl;
    } else {
        for (const auto& s : subjects) {
            std::printf("%s:", s.id.c_str());
            for (const auto& sc : s.scans) std::printf(" %s %zu", sc.pose.c_str(), sc.valid_vertices);
            std::printf(" (raw vertices)\n");
        }
        std::printf("wrote %s\n", a.out.c_str());
    }
}

void add_sim_command(CLI::App& app, int& exit_status) {
    auto args = std::make_shared<SimArgs>();
    auto* sim = app.add_subcommand("sim", "Simulated people and a simulated VIVID 910 range scanner, with ground truth");
    sim->require_subcommand(1);
    auto* ds = sim->add_subcommand("dataset", "Write simulated scans of N people (neutral, six expressions, eyes closed)");
    ds->add_option("--subjects", args->subjects, "number of people")->capture_default_str();
    ds->add_option("--seed", args->seed, "population seed (same seed, same bytes)")->capture_default_str();
    ds->add_option("--out", args->out, "output folder (must not exist or be empty)")->required();
    ds->add_option("--mode", args->mode, "fine (640 x 480) or fast (320 x 240)")->capture_default_str();
    ds->add_option("--lens", args->lens, "tele, middle or wide")->capture_default_str();
    ds->add_option("--distance", args->distance, "scanner to nose tip, mm (600-2500)")->capture_default_str();
    ds->add_option("--click-sigma", args->click_sigma, "simulated operator's click error, mm")->capture_default_str();
    ds->add_option("--mistake-rate", args->mistake_rate, "probability of a landmark mistake per file")->capture_default_str();
    on_run(*ds, args->json, "print one JSON object with the subjects, scans and files", exit_status, [args] { run_dataset(*args); });
    auto* cs = sim->add_subcommand("contact-sheet", "Draw one person's scans (shaded range and colour) into a PNG");
    cs->add_option("dir", args->sheet_dir, "dataset or subject folder")->required();
    cs->add_option("--out", args->sheet_out, "output PNG")->required();
    cs->add_flag("--json", args->json, "print one JSON object");
    cs->callback([args, &exit_status] {
        exit_status = run_reporting_errors(args->json, [&] {
            sim::write_contact_sheet(args->sheet_dir, args->sheet_out);
            if (args->json) std::cout << nlohmann::json{{"contact_sheet", args->sheet_out}}.dump() << std::endl;
            else std::printf("wrote %s\n", args->sheet_out.c_str());
        });
    });
}
const bool kRegistered = register_command(add_sim_command);

}  // namespace

}  // namespace facestation::ui
