// `facestation landmarks show|set|import`: the 48 landmarks of a capture in the catalogue, as the
// operator reviews and corrects them. A new set never overwrites the old (the catalogue keeps every
// set, newest used); setting or importing queues the subject's reprocessing, which replaces its
// meshes and matrices in one transaction.
#include <iostream>

#include "facestation/capture/processing_jobs.h"
#include "facestation/core/error.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/landmark_file.h"
#include "facestation/storage/data_dir.h"
#include "facestation/ui/cli_support.h"

namespace facestation::ui {
namespace {

namespace st = storage;

struct LandmarksArgs {
    std::string data, file, name, position, author = "operator";
    std::int64_t capture = 0;
    bool json = false, no_reprocess = false;
};

std::filesystem::path data_dir(const LandmarksArgs& a) { return a.data.empty() ? st::default_data_dir() : std::filesystem::path(a.data); }

st::LandmarkSet latest(const st::Catalogue& c, st::CaptureId id) {
    const auto sets = c.landmarks(id);
    if (sets.empty()) throw_error(ErrorCode::kNotFound, "capture " + std::to_string(id.value) + " has no landmarks yet: import a file");
    return sets.back();
}

void store(st::Catalogue& c, const LandmarksArgs& a, const Positions& positions) {
    const auto capture = c.capture(st::CaptureId(a.capture));
    st::LandmarkSet set;
    set.capture = capture.id;
    set.source = st::LandmarkSource::kManual;
    set.author = a.author;
    for (const auto& l : processing::base_face().landmarks) set.names.push_back(l.name);
    set.positions = positions;
    c.write_batch([&] {
        c.add_landmarks(set);
        if (!a.no_reprocess) c.enqueue_job(capture::kProcessSubjectJob, capture.subject, std::nullopt);
    });
    if (a.json) std::cout << nlohmann::json{{"capture", a.capture}, {"stored", true}, {"reprocess_queued", !a.no_reprocess}}.dump() << std::endl;
    else
        std::printf("stored a new landmark set for capture %lld%s\n", static_cast<long long>(a.capture),
                    a.no_reprocess ? "" : "; the subject's reprocessing is queued (facestation process)");
}

void show(const LandmarksArgs& a) {
    st::CatalogueOptions o;
    o.read_only = true;
    const st::Catalogue c(data_dir(a), o);
    const auto set = latest(c, st::CaptureId(a.capture));
    if (a.json) {
        std::cout << processing::format_landmarks(set.positions);
        return;
    }
    std::printf("capture %lld: %s landmarks by %s (%zu sets stored)\n", static_cast<long long>(a.capture),
                std::string(st::to_string(set.source)).c_str(), set.author.c_str(), c.landmarks(set.capture).size());
    for (Eigen::Index i = 0; i < set.positions.rows(); ++i)
        std::printf("%2ld %-24s %9.2f %9.2f %9.2f\n", static_cast<long>(i), set.names[static_cast<std::size_t>(i)].c_str(),
                    set.positions(i, 0), set.positions(i, 1), set.positions(i, 2));
}

void set_one(const LandmarksArgs& a) {
    const auto id = processing::base_face().index_of(a.name);
    if (!id) throw_error(ErrorCode::kInvalidArgument, "unknown landmark \"" + a.name + "\" (see `facestation landmarks show`)");
    double x, y, z;
    char tail;
    if (std::sscanf(a.position.c_str(), "%lf,%lf,%lf%c", &x, &y, &z, &tail) != 3)
        throw_error(ErrorCode::kInvalidArgument, "--position must be x,y,z in millimetres, not \"" + a.position + "\"");
    st::Catalogue c(data_dir(a));
    Positions p = latest(c, st::CaptureId(a.capture)).positions;
    p.row(*id) << x, y, z;
    store(c, a, p);
}

void import_file(const LandmarksArgs& a) {
    const Positions p = processing::read_landmarks(a.file);
    st::Catalogue c(data_dir(a));
    store(c, a, p);
}

void add_landmarks_command(CLI::App& app, int& exit_status) {
    auto args = std::make_shared<LandmarksArgs>();
    auto* cmd = app.add_subcommand("landmarks", "Review and correct the 48 landmarks of a capture");
    cmd->require_subcommand(1);
    auto common = [&](CLI::App* sub) {
        sub->add_option("--data", args->data, "data directory (default: $FACESTATION_DATA, else the XDG data folder)");
        sub->add_option("--capture", args->capture, "capture id (facestation catalogue show SUBJECT)")->required();
        sub->add_flag("--json", args->json, "JSON output");
    };
    auto* show_cmd = cmd->add_subcommand("show", "Print the newest landmark set of a capture (--json: as a landmark file)");
    common(show_cmd);
    show_cmd->callback([args, &exit_status] { exit_status = run_reporting_errors(args->json, [&] { show(*args); }); });
    auto* set_cmd = cmd->add_subcommand("set", "Move one landmark (a new set; queues reprocessing)");
    common(set_cmd);
    set_cmd->add_option("--name", args->name, "landmark name, e.g. nose_tip")->required();
    set_cmd->add_option("--position", args->position, "x,y,z in mm, scanner frame")->required();
    set_cmd->add_option("--author", args->author, "who placed it")->capture_default_str();
    set_cmd->add_flag("--no-reprocess", args->no_reprocess, "do not queue reprocessing");
    set_cmd->callback([args, &exit_status] { exit_status = run_reporting_errors(args->json, [&] { set_one(*args); }); });
    auto* import_cmd = cmd->add_subcommand("import", "Store a whole landmark file for a capture (queues reprocessing)");
    common(import_cmd);
    import_cmd->add_option("--file", args->file, "landmark file (facestation landmarks show --json writes one)")->required();
    import_cmd->add_option("--author", args->author, "who placed them")->capture_default_str();
    import_cmd->add_flag("--no-reprocess", args->no_reprocess, "do not queue reprocessing");
    import_cmd->callback([args, &exit_status] { exit_status = run_reporting_errors(args->json, [&] { import_file(*args); }); });
}
const bool kRegistered = register_command(add_landmarks_command);

}  // namespace
}  // namespace facestation::ui
