// `facestation eval DIR`: scores a simulated station's results (a demo folder: DIR/data and DIR/truth)
// against the simulator's ground truth. Simulation only: real captures have no truth.
#include <iostream>

#include "facestation/core/error.h"
#include "facestation/processing/face_model.h"
#include "facestation/ui/cli_support.h"
#include "sim_enrolment.h"

namespace facestation::ui {
namespace {

struct EvalArgs {
    std::string dir;
    bool json = false;
};

void print_figure(const char* name, const nlohmann::json& j, const char* unit) {
    std::printf("%-34s %7.3f mean  %7.3f p95 %s\n", name, j.at("mean").get<double>(), j.at("p95").get<double>(), unit);
}

void run(const EvalArgs& a) {
    // A demo folder (DIR/data, DIR/truth) or a data directory `enrol --sim` wrote to (DIR/sim-truth).
    const std::filesystem::path dir(a.dir);
    std::error_code ec;
    const bool demo = std::filesystem::is_directory(dir / "truth", ec);
    const std::filesystem::path data = demo ? dir / "data" : dir, truth = demo ? dir / "truth" : dir / "sim-truth";
    if (!std::filesystem::is_directory(truth, ec))
        throw_error(ErrorCode::kNotFound, dir.string() + " has no truth records: eval scores simulated enrolments (facestation demo --out DIR, or enrol --sim --data DIR)");
    progress("loading the face model", a.json);
    const auto& model = processing::default_face_model();
    progress("reading results and truth", a.json);
    const auto inputs = load_eval_inputs(data, truth);
    if (inputs.empty()) throw_error(ErrorCode::kNotFound, "no processed simulated subject in " + data.string());
    progress("scoring " + std::to_string(inputs.size()) + " subjects", a.json);
    const auto j = sim::evaluate_enrolment(model, inputs).to_json();
    if (a.json) {
        std::cout << j.dump() << std::endl;
        return;
    }
    std::printf("%d subjects, %d expression scans\n", j.at("subjects").get<int>(), j.at("poses_evaluated").get<int>());
    print_figure("correspondence error", j.at("correspondence_mm"), "mm");
    for (const auto& [pose, f] : j.at("correspondence_mm").at("per_pose").items()) print_figure(("  " + pose).c_str(), f, "mm");
    for (const auto& [region, f] : j.at("correspondence_mm").at("per_region").items()) print_figure(("  region " + region).c_str(), f, "mm");
    print_figure("alignment rotation (stable mask)", j.at("alignment").at("rotation_deg"), "deg");
    print_figure("alignment translation (stable)", j.at("alignment").at("translation_mm"), "mm");
    print_figure("alignment rotation (whole face)", j.at("alignment").at("whole_face").at("rotation_deg"), "deg");
    print_figure("alignment translation (whole)", j.at("alignment").at("whole_face").at("translation_mm"), "mm");
    print_figure("displacement matrix RMS", j.at("matrix_rms_mm"), "mm");
    print_figure("  naive (no alignment)", j.at("matrix_rms_mm").at("naive"), "mm");
    print_figure("  raw (before the fill)", j.at("matrix_rms_mm").at("raw"), "mm");
    for (const auto& [region, f] : j.at("matrix_error_mm").at("per_region").items())
        std::printf("  region %-27s %7.3f mean  %7.3f p95 mm  (raw %.3f / %.3f)\n", region.c_str(), f.at("stored").at("mean").get<double>(),
                    f.at("stored").at("p95").get<double>(), f.at("raw").at("mean").get<double>(), f.at("raw").at("p95").get<double>());
    // Folds per own pose: the stored (filled) matrices, the raw ones and the truth's own count (the floor).
    const auto& q = j.at("mesh_quality");
    const auto counts = [](const nlohmann::json& c) {
        char buf[48];
        std::snprintf(buf, sizeof buf, "%6.1f (max %d)", c.at("mean").get<double>(), c.at("max").get<int>());
        return std::string(buf);
    };
    std::printf("%-34s %s  raw %s  truth %s\n", "folded triangles per pose", counts(q.at("folded")).c_str(), counts(q.at("raw_folded")).c_str(),
                counts(q.at("truth_folded")).c_str());
    for (const auto& [pose, f] : q.at("per_pose").items())
        std::printf("  %-32s %s  raw %s  truth %s\n", pose.c_str(), counts(f.at("folded")).c_str(), counts(f.at("raw_folded")).c_str(),
                    counts(f.at("truth_folded")).c_str());
    std::printf("  %-32s %d\n", "most over the truth's count", q.at("worst_over_truth").get<int>());
    std::printf("%-34s %s  raw %s  truth %s\n", "collapsed triangles per pose", counts(q.at("collapsed")).c_str(),
                counts(q.at("raw_collapsed")).c_str(), counts(q.at("truth_collapsed")).c_str());
    print_figure("landmark clicks", j.at("landmark_mm"), "mm");
}

void add_eval_command(CLI::App& app, int& exit_status) {
    auto args = std::make_shared<EvalArgs>();
    auto* cmd = app.add_subcommand("eval", "Score a simulated station's results against the simulator's truth (simulation only)");
    cmd->add_option("dir", args->dir, "a demo folder (with data/ and truth/)")->required();
    on_run(*cmd, args->json, "one JSON object: correspondence_mm, alignment, matrix_rms_mm, matrix_error_mm, mesh_quality, landmark_mm", exit_status, [args] { run(*args); });
}
const bool kRegistered = register_command(add_eval_command);

}  // namespace
}  // namespace facestation::ui
