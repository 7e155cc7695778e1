// `facestation model train | list`: models learned from the catalogue. `--kind reconstruction` (the
// default) trains the photo-to-3D model of processing/reconstruction.h from subjects' corresponded
// meshes and registered colour images; `--kind landmarks` the automatic landmarks' face model of
// processing/auto_landmarks.h from their corresponded meshes (capture/landmark_models.h says which).
#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>

#include "facestation/faces/catalogue_faces.h"
#include "facestation/capture/landmark_models.h"
#include "facestation/core/error.h"
#include "facestation/core/pose.h"
#include "facestation/ui/cli_support.h"
#include "facestation/faces/reconstruction_catalogue.h"

namespace facestation::ui {
namespace {

// The first n entries of a model's explained-variance curve, for the JSON summary.
std::vector<double> first_values(const Eigen::VectorXd& v, int n) {
    return {v.data(), v.data() + std::min<Eigen::Index>(n, v.size())};
}

using nlohmann::json;

struct ModelArgs {
    std::string kind = "reconstruction";
    std::string subjects;
    bool all = false;
    std::string name;
    std::string data;
    int modes = 0;
    bool json = false;
};

std::vector<storage::Subject> chosen_subjects(const storage::Catalogue& c, const ModelArgs& a) {
    if (a.all == !a.subjects.empty()) throw_error(ErrorCode::kInvalidArgument, "give either --subjects ID,... or --all");
    std::vector<storage::Subject> out;
    if (a.all) {
        for (auto& s : c.registry().subjects())
            if (s.kind == storage::SubjectKind::kScanned) {
                bool usable = false;
                for (const auto& cap : c.records().subject_captures(s.id)) {
                    const auto levels = c.records().mesh_levels(cap.id);
                    usable = usable || (cap.verdict == storage::CaptureVerdict::kAccepted && std::find(levels.begin(), levels.end(), 4) != levels.end());
                }
                if (usable) out.push_back(std::move(s));
            }
        return out;
    }
    std::stringstream ss(a.subjects);
    std::string key;
    while (std::getline(ss, key, ','))
        if (!key.empty()) out.push_back(c.registry().resolve_subject(key));
    return out;
}

// The landmarks model: neutral and accepted expressions of each subject whose landmarks a person placed
// or reviewed; the JSON lists what was left out and why.
void train_landmarks(storage::Catalogue& c, const ModelArgs& a, const std::vector<storage::Subject>& subjects) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto set = capture::landmark_training_set(c, subjects, [&](const std::string& what) { progress(what, a.json); });
    if (set.subjects.size() < 2)
        throw_error(ErrorCode::kInvalidArgument,
                    "a landmarks model needs at least two subjects with a corresponded neutral whose landmarks an operator placed or reviewed; " +
                        std::to_string(set.subjects.size()) + " of " + std::to_string(subjects.size()) + " have one" +
                        (set.skipped.empty() ? std::string() : " (" + set.skipped.front() + (set.skipped.size() > 1 ? ", ..." : "") + ")"));
    processing::LandmarkModelOptions o;
    o.shape_modes = a.modes;
    o.expression_modes = a.modes;
    int neutrals = 0;
    for (const auto& f : set.faces) neutrals += is_neutral(f.pose) ? 1 : 0;
    progress("training on " + std::to_string(set.faces.size()) + " faces (" + std::to_string(neutrals) + " neutral) of " +
                 std::to_string(set.subjects.size()) + " subjects",
             a.json);
    const auto model = processing::train_landmark_model(set.faces, o);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const auto id = capture::store_landmark_model(c, a.name, model, set.subjects);
    const json r{{"model", id.value},
                 {"name", a.name},
                 {"kind", a.kind},
                 {"subjects", set.subjects.size()},
                 {"faces", set.faces.size()},
                 {"neutral_faces", neutrals},
                 {"shape_modes", model.shape.modes()},
                 {"expression_modes", model.expression.modes()},
                 {"shape_variance_explained", first_values(model.shape.variance_explained, 10)},
                 {"expression_variance_explained", first_values(model.expression.variance_explained, 10)},
                 {"skipped", set.skipped},
                 {"format_version", processing::LandmarkModel::kFormatVersion},
                 {"seconds", seconds}};
    if (a.json) std::cout << r.dump() << std::endl;
    else {
        std::cout << "model " << id.value << " \"" << a.name << "\" (landmarks): " << set.faces.size() << " faces (" << neutrals << " neutral) of "
                  << set.subjects.size() << " subjects, " << model.shape.modes() << " shape and " << model.expression.modes()
                  << " expression modes, " << seconds << " s" << std::endl;
        for (const auto& why : set.skipped) std::cout << "  left out: " << why << "\n";
    }
}

void train(const ModelArgs& a) {
    if (a.kind != "reconstruction" && a.kind != "landmarks")
        throw_error(ErrorCode::kInvalidArgument, "unknown model kind \"" + a.kind + "\" (reconstruction or landmarks)");
    if (a.name.empty()) throw_error(ErrorCode::kInvalidArgument, "give the model a --name");
    if (a.modes < 0) throw_error(ErrorCode::kInvalidArgument, "--modes must be positive (0: as many as the faces support)");
    storage::Catalogue c(data_dir_or_default(a.data));
    if (a.kind == "landmarks") {
        train_landmarks(c, a, chosen_subjects(c, a));
        return;
    }
    const auto subjects = chosen_subjects(c, a);
    if (subjects.size() < 2)
        throw_error(ErrorCode::kInvalidArgument, "a reconstruction model needs at least two subjects with corresponded meshes; " +
                                                     std::to_string(subjects.size()) + " given");
    const auto t0 = std::chrono::steady_clock::now();
    const auto set = faces::training_set_from_catalogue(c, subjects, [&](const std::string& what) { progress(what, a.json); });
    processing::ReconstructionTrainingOptions o;
    o.geometry_modes = a.modes;
    o.texture_modes = a.modes;
    // Reading the catalogue (every subject's meshes and photos) and the training itself are timed apart:
    // the first grows with the catalogue's files, the second with the faces and modes.
    const auto t1 = std::chrono::steady_clock::now();
    const double read_seconds = std::chrono::duration<double>(t1 - t0).count();
    char took[64];
    std::snprintf(took, sizeof took, "%.1f s", read_seconds);
    progress("read " + std::to_string(set.faces.size()) + " faces of " + std::to_string(subjects.size()) + " subjects in " + took +
                 "; training (PCAs, regression, 5-fold validation of the prior weight)",
             a.json);
    const auto model = processing::train_reconstruction_model(set.faces, set.F, o);
    const auto t2 = std::chrono::steady_clock::now();
    const double train_seconds = std::chrono::duration<double>(t2 - t1).count();
    const double seconds = std::chrono::duration<double>(t2 - t0).count();
    const auto id = c.records().add_model(storage::NewModel(storage::ModelKind::kPca, a.name, processing::serialise_model(model), set.subjects,
                                                  faces::kReconstructionPurpose, processing::ReconstructionModel::kFormatVersion));
    const json r{{"model", id.value},
                 {"name", a.name},
                 {"kind", a.kind},
                 {"subjects", subjects.size()},
                 {"faces", set.faces.size()},
                 {"geometry_modes", model.geometry.modes()},
                 {"texture_modes", model.texture.modes()},
                 {"geometry_variance_explained", first_values(model.geometry.variance_explained, 10)},
                 {"texture_variance_explained", first_values(model.texture.variance_explained, 10)},
                 {"prior_weight", model.prior_weight},
                 {"regression_ridge", model.regression_ridge},
                 {"format_version", processing::ReconstructionModel::kFormatVersion},
                 {"seconds", seconds},
                 {"read_seconds", read_seconds},
                 {"train_seconds", train_seconds}};
    if (a.json) std::cout << r.dump() << std::endl;
    else
        std::cout << "model " << id.value << " \"" << a.name << "\": " << set.faces.size() << " faces of " << subjects.size() << " subjects, "
                  << model.geometry.modes() << " geometry modes (first explains " << (model.geometry.variance_explained.size() ? 100 * model.geometry.variance_explained(0) : 0)
                  << " %), prior weight " << model.prior_weight << " (validated), " << seconds << " s (reading the catalogue "
                  << read_seconds << " s, training " << train_seconds << " s)" << std::endl;
}

void list(const ModelArgs& a) {
    const auto c = faces::open_catalogue_read_only(data_dir_or_default(a.data));
    json arr = json::array();
    for (const auto& m : c.records().models()) {
        arr.push_back({{"model", m.id.value}, {"name", m.name}, {"purpose", m.purpose}, {"format_version", m.format_version},
                       {"subjects", m.training_set.size()}, {"stale", m.stale}});
        if (!a.json)
            std::cout << m.id.value << "  " << m.name << "  " << (m.purpose.empty() ? "-" : m.purpose) << "  " << m.training_set.size() << " subjects"
                      << (m.stale ? "  (stale)" : "") << "\n";
    }
    if (a.json) std::cout << json{{"models", arr}}.dump() << std::endl;
}

void add_model_command(CLI::App& app, int& exit_status) {
    auto a = std::make_shared<ModelArgs>();
    auto* cmd = app.add_subcommand("model", "Models learned from the catalogue (reconstruction from a photo, automatic landmarks)");
    cmd->require_subcommand(1);
    auto* tr = cmd->add_subcommand("train", "Train a model from catalogue subjects and store it in the catalogue");
    tr->add_option("--kind", a->kind, "what the model is for: reconstruction, or landmarks (the station's automatic landmarks)")
        ->capture_default_str();
    tr->add_option("--subjects", a->subjects, "comma-separated pseudonyms or ids");
    tr->add_flag("--all", a->all, "every scanned subject with a corresponded mesh");
    tr->add_option("--name", a->name, "model name (reconstruct --model NAME, landmarks auto --model NAME)")->required();
    tr->add_option("--modes", a->modes, "modes to keep: geometry and texture, or shape and expression (default: all the faces support)");
    add_data_option(*tr, a->data);
    on_run(*tr, a->json, "one JSON object describing the model", exit_status, [a] { train(*a); });
    auto* ls = cmd->add_subcommand("list", "List the catalogue's models");
    ls->add_option("--data", a->data, "data directory");
    on_run(*ls, a->json, "JSON output", exit_status, [a] { list(*a); });
}
const bool kRegistered = register_command(add_model_command);

}  // namespace
}  // namespace facestation::ui
