// `facestation visemes build|list`: the artificial viseme head (the paper's speech extension) made from
// the face model,
// corresponded, and stored in the catalogue as a base of kind artificial; and the sets stored.
#include <iostream>
#include <nlohmann/json.hpp>

#include "facestation/core/error.h"
#include "facestation/core/image_io.h"
#include "facestation/faces/catalogue_faces.h"
#include "facestation/faces/face_export.h"
#include "facestation/faces/figure_labels.h"
#include "facestation/faces/viseme_set.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/face_model.h"
#include "facestation/processing/speech.h"
#include "facestation/sim/ict_landmarks.h"
#include "facestation/storage/data_dir.h"
#include "facestation/ui/cli_support.h"

namespace facestation::ui {

namespace fs = std::filesystem;
using faces::kVisemeSetName;
using nlohmann::json;

namespace {

double lip_gap(const Positions& V) {
    const auto& bf = processing::base_face();
    return (V.row(*bf.index_of("lip_inner_upper_mid")) - V.row(*bf.index_of("lip_inner_lower_mid"))).norm();
}
double lip_width(const Positions& V) {
    const auto& bf = processing::base_face();
    return (V.row(*bf.index_of("lip_inner_corner_l")) - V.row(*bf.index_of("lip_inner_corner_r"))).norm();
}

struct BuildArgs {
    std::string data, name = kVisemeSetName, sheet;
    int vertices = faces::kVisemeHeadVertices;
    bool json = false;
};

void run_build(const BuildArgs& a) {
    if (a.vertices < 500 || a.vertices > 9000) throw_error(ErrorCode::kInvalidArgument, "--vertices must be in 500..9000");
    if (a.name.empty()) throw_error(ErrorCode::kInvalidArgument, "--name is empty");
    if (!a.sheet.empty()) faces::output_format(a.sheet, {faces::OutputFormat::kPng});
    storage::CatalogueOptions o;
    o.create = true;
    storage::Catalogue catalogue(data_dir_or_default(a.data), o);
    progress("loading the face model", a.json);
    const auto& ids = sim::ict_landmark_vertices();
    const auto stored = faces::build_and_store_viseme_set(catalogue, a.name, processing::default_face_model(), std::vector<int>(ids.begin(), ids.end()),
                                                          a.vertices, [&](const std::string& m) { progress(m, a.json); });
    const auto& b = stored.set.basis;
    json poses = json::array();
    for (std::size_t k = 0; k < b.names.size(); ++k) {
        const Positions V = b.neutral + b.displacements[k];
        poses.push_back({{"pose", b.names[k]}, {"max_displacement_mm", b.displacements[k].rowwise().norm().maxCoeff()},
                         {"inner_lip_gap_mm", lip_gap(V)}, {"inner_lip_width_mm", lip_width(V)}});
    }
    if (!a.sheet.empty()) {
        // The neutral and every pose of the corresponded head, for tuning the recipes by eye.
        faces::Face head;
        head.mesh = stored.set.neutral;
        const auto box = faces::framing_box(b);
        std::vector<ColourImage> tiles{faces::render_face(head, b.neutral, {}, box, {240, 300})};
        for (std::size_t k = 0; k < b.names.size(); ++k) tiles.push_back(faces::render_face(head, b.neutral + b.displacements[k], {}, box, {240, 300}));
        if (fs::path(a.sheet).has_parent_path()) fs::create_directories(fs::path(a.sheet).parent_path());
        faces::GridLabels labels;
        labels.title = "Viseme set " + stored.subject.pseudonym + ": the neutral and every viseme";
        labels.captions.push_back("neutral");
        labels.captions.insert(labels.captions.end(), b.names.begin(), b.names.end());
        write_png(a.sheet, faces::labelled_grid(tiles, 8, labels).image);
    }
    const json r = {{"name", stored.subject.pseudonym}, {"subject_id", stored.subject.id.value}, {"head_vertices", stored.set.head_vertices},
                    {"head_triangles", stored.set.head_triangles}, {"corresponded_vertices", b.neutral.rows()},
                    {"neutral_inner_lip_gap_mm", lip_gap(b.neutral)}, {"poses", poses}};
    if (a.json) std::cout << r.dump() << std::endl;
    else
        std::cout << "stored viseme set " << stored.subject.pseudonym << ": head of " << stored.set.head_vertices << " vertices -> "
                  << b.neutral.rows() << " corresponded, " << b.names.size() << " poses" << std::endl;
}

struct ListArgs {
    std::string data;
    bool json = false;
};

void run_list(const ListArgs& a) {
    const auto catalogue = faces::open_catalogue_read_only(data_dir_or_default(a.data));
    json sets = json::array();
    for (const auto& s : catalogue.registry().subjects()) {
        if (s.kind != storage::SubjectKind::kArtificial) continue;
        std::vector<std::string> poses;
        for (const auto& d : catalogue.records().displacements(s.id)) poses.push_back(d.pose);
        sets.push_back({{"name", s.pseudonym}, {"subject_id", s.id.value}, {"poses", poses},
                        {"provenance", json::parse(s.provenance_json, nullptr, false)}});
    }
    if (a.json) {
        std::cout << json{{"sets", sets}}.dump() << std::endl;
        return;
    }
    if (sets.empty()) std::cout << "no viseme sets (run `facestation visemes build`)" << std::endl;
    for (const auto& s : sets) std::cout << s["name"].get<std::string>() << "  " << s["poses"].size() << " poses" << std::endl;
}

void add_visemes_command(CLI::App& app, int& exit_status) {
    auto* cmd = app.add_subcommand("visemes", "The artificial viseme head: build it from the face model into the catalogue, list the sets");
    cmd->require_subcommand(1);
    auto b = std::make_shared<BuildArgs>();
    auto* build = cmd->add_subcommand("build",
                                      "Decimate the face model's face region (OpenMesh), make the 14 visemes and eyes closed from its "
                                      "expression shapes, correspond every pose and store the displacement matrices");
    add_data_option(*build, b->data);
    build->add_option("--name", b->name, "pseudonym of the set")->capture_default_str();
    build->add_option("--vertices", b->vertices, "vertices of the decimated head")->capture_default_str();
    build->add_option("--sheet", b->sheet, "also render the neutral and every pose into this PNG");
    on_run(*build, b->json, "one JSON object describing the set", exit_status, [b] { run_build(*b); });
    auto l = std::make_shared<ListArgs>();
    auto* list = cmd->add_subcommand("list", "The viseme sets in the catalogue");
    add_data_option(*list, l->data);
    on_run(*list, l->json, "JSON output", exit_status, [l] { run_list(*l); });
}
const bool kVisemesRegistered = register_command(add_visemes_command);

}  // namespace
}  // namespace facestation::ui
