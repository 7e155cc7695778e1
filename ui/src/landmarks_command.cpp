// `facestation landmarks show|set|import|auto`: the 48 landmarks of a capture in the catalogue, as the
// operator reviews and corrects them. A new set never overwrites the old (the catalogue keeps every
// set, newest used); setting or importing queues the subject's reprocessing, which replaces its
// meshes and matrices in one transaction (and stores an operator's set, reviewed). `auto` places the
// landmarks on a raw scan file with the catalogue's landmarks model.
#include <chrono>
#include <iostream>

#include "facestation/faces/catalogue_faces.h"
#include "facestation/capture/landmark_models.h"
#include "facestation/core/atomic_file.h"
#include "facestation/core/image_io.h"
#include "facestation/core/mesh_io.h"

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
    // auto
    std::string scan, colour, model, out;
    int min_subjects = 10;
    double review_below = -1.0;
};

std::filesystem::path data_dir(const LandmarksArgs& a) { return a.data.empty() ? st::default_data_dir() : std::filesystem::path(a.data); }

st::LandmarkSet latest(const st::Catalogue& c, st::CaptureId id) {
    const auto sets = c.records().landmarks(id);
    if (sets.empty()) throw_error(ErrorCode::kNotFound, "capture " + std::to_string(id.value) + " has no landmarks yet: import a file");
    return sets.back();
}

void store(st::Catalogue& c, const LandmarksArgs& a, const Positions& positions) {
    const auto capture = c.records().capture(st::CaptureId(a.capture));
    st::LandmarkSet set;
    set.capture = capture.id;
    set.source = st::LandmarkSource::kManual;
    set.author = a.author;
    for (const auto& l : processing::base_face().landmarks) set.names.push_back(l.name);
    set.positions = positions;
    // An operator's set: looked at by a person, so it may train the landmarks model.
    if (c.schema_version() >= 4) set.review = st::LandmarkReview::kReviewed;
    c.write_batch([&] {
        c.records().add_landmarks(set);
        if (!a.no_reprocess) c.job_queue().enqueue_job(capture::kProcessSubjectJob, capture.subject, std::nullopt);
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
    std::printf("capture %lld: %s landmarks by %s (%zu sets stored)%s\n", static_cast<long long>(a.capture),
                std::string(st::to_string(set.source)).c_str(), set.author.c_str(), c.records().landmarks(set.capture).size(),
                set.review == st::LandmarkReview::kNeeded ? ", NEEDS REVIEW" : set.review == st::LandmarkReview::kReviewed ? ", reviewed" : "");
    if (set.overall_confidence)
        std::printf("confidence %.2f%s%s\n", *set.overall_confidence, set.review_reasons.empty() ? "" : ": ", set.review_reasons.c_str());
    for (Eigen::Index i = 0; i < set.positions.rows(); ++i) {
        std::printf("%2ld %-24s %9.2f %9.2f %9.2f", static_cast<long>(i), set.names[static_cast<std::size_t>(i)].c_str(), set.positions(i, 0),
                    set.positions(i, 1), set.positions(i, 2));
        if (!set.confidence.empty()) std::printf("  %4.2f", set.confidence[static_cast<std::size_t>(i)]);
        std::printf("\n");
    }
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

// The landmark file with the fit's figures added where the reader (landmark_file.h) ignores them: a
// "confidence" per landmark and, at the top, the source, the model and the review verdict.
std::string fit_file_text(const processing::AutoLandmarks& fit, const st::ModelInfo& model) {
    nlohmann::json j = nlohmann::json::parse(processing::format_landmarks(fit.positions));
    auto& entries = j.at("landmarks");
    for (std::size_t i = 0; i < entries.size() && i < fit.confidence.size(); ++i) entries[i]["confidence"] = fit.confidence[i];
    j["source"] = "auto";
    j["model"] = {{"id", model.id.value}, {"name", model.name}};
    j["overall_confidence"] = fit.overall_confidence;
    j["needs_review"] = fit.needs_review;
    j["review_reasons"] = fit.review_reasons;
    j["residual_mm"] = fit.residual_mm;
    return j.dump(1) + "\n";
}

void place_auto(const LandmarksArgs& a) {
    if (a.scan.empty() || a.out.empty()) throw_error(ErrorCode::kInvalidArgument, "landmarks auto needs --scan RAW.ply and --out LM.json");
    if (a.min_subjects < 2) throw_error(ErrorCode::kInvalidArgument, "--min-subjects must be at least 2");
    if (a.review_below > 1.0) throw_error(ErrorCode::kInvalidArgument, "--review-below must be in [0, 1]");
    // Inputs first, so a bad file is reported before the model is read.
    processing::ScanMesh raw;
    raw.mesh = read_mesh(a.scan);  // kNotFound, kCorrupt naming the file
    std::optional<ColourImage> colour;
    if (!a.colour.empty()) colour = read_png(a.colour);
    const auto c = faces::open_catalogue_read_only(data_dir_or_default(a.data));
    const auto stored = capture::load_landmark_model(c, a.model);
    const int subjects = static_cast<int>(stored.model.training_subjects.size());
    if (subjects < a.min_subjects)
        throw_error(ErrorCode::kInvalidArgument, "landmarks model \"" + stored.info.name + "\" has " + std::to_string(subjects) +
                                                     " subjects, needs >= " + std::to_string(a.min_subjects) +
                                                     ": enrol more people and retrain it (or lower --min-subjects)");
    processing::AutoLandmarkOptions o;
    o.min_training_subjects = a.min_subjects;
    if (a.review_below >= 0.0) o.review_below = a.review_below;
    progress("placing the landmarks on " + a.scan + " (" + std::to_string(raw.mesh.V.rows()) + " vertices) with model \"" + stored.info.name +
                 "\" (" + std::to_string(subjects) + " subjects)",
             a.json);
    const auto t0 = std::chrono::steady_clock::now();
    processing::AutoLandmarks fit;
    try {
        fit = processing::place_landmarks_automatically(stored.model, raw, colour ? &*colour : nullptr, o);
    } catch (const Error& e) {
        throw_error(e.code(), a.scan + ": " + e.what());
    }
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    write_file_atomically(a.out, fit_file_text(fit, stored.info));
    const auto& face = processing::base_face();
    if (a.json) {
        nlohmann::json lms = nlohmann::json::array();
        for (std::size_t i = 0; i < fit.confidence.size() && i < face.landmarks.size(); ++i)
            lms.push_back({{"name", face.landmarks[i].name}, {"confidence", fit.confidence[i]}});
        std::cout << nlohmann::json{{"out", a.out},
                                    {"model", stored.info.id.value},
                                    {"model_name", stored.info.name},
                                    {"subjects", subjects},
                                    {"overall_confidence", fit.overall_confidence},
                                    {"needs_review", fit.needs_review},
                                    {"review_reasons", fit.review_reasons},
                                    {"residual_mm", fit.residual_mm},
                                    {"milliseconds", ms},
                                    {"landmarks", lms}}
                         .dump()
                  << std::endl;
        return;
    }
    for (std::size_t i = 0; i < fit.confidence.size() && i < face.landmarks.size(); ++i)
        std::printf("%2zu %-24s %4.2f%s\n", i, face.landmarks[i].name.c_str(), fit.confidence[i], fit.confidence[i] < o.review_below ? "  low" : "");
    std::printf("overall confidence %.2f, fit residual %.2f mm, %.0f ms: %s\n", fit.overall_confidence, fit.residual_mm, ms,
                fit.needs_review ? ("NEEDS REVIEW (" + capture::join_reasons(fit.review_reasons) + ")").c_str() : "no review needed");
    std::printf("wrote %s\n", a.out.c_str());
}

void add_landmarks_command(CLI::App& app, int& exit_status) {
    auto args = std::make_shared<LandmarksArgs>();
    auto* cmd = app.add_subcommand("landmarks", "Review and correct the 48 landmarks of a capture");
    cmd->require_subcommand(1);
    auto common = [&](CLI::App* sub) {
        add_data_option(*sub, args->data);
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
    auto* auto_cmd = cmd->add_subcommand("auto", "Place the 48 landmarks on a raw scan with the catalogue's landmarks model (a landmark file with confidences)");
    auto_cmd->add_option("--scan", args->scan, "raw scan mesh (.ply or .obj, mm, scanner frame), e.g. from `sim dataset` or `devices scan`")->required();
    auto_cmd->add_option("--color,--colour", args->colour, "the scan's registered colour image (PNG): sharpens the eye and mouth corners");
    auto_cmd->add_option("--model", args->model, "the landmarks model's name (default: the newest; `facestation model list`)");
    auto_cmd->add_option("--out", args->out, "the landmark file to write (the `correspond --landmarks` format, with confidences)")->required();
    auto_cmd->add_option("--min-subjects", args->min_subjects, "refuse a model trained on fewer subjects")->capture_default_str();
    auto_cmd->add_option("--review-below", args->review_below, "a fit whose confidence is below this needs review (default: the fit's 0.5)");
    add_data_option(*auto_cmd, args->data);
    on_run(*auto_cmd, args->json, "one JSON object: per-landmark confidence, overall confidence, review verdict", exit_status, [args] { place_auto(*args); });
}
const bool kRegistered = register_command(add_landmarks_command);

}  // namespace
}  // namespace facestation::ui
