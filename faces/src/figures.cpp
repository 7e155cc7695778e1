// The demo's animation outputs and the paper's figures (figures.h).
#include "facestation/faces/figures.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"
#include "facestation/core/image_io.h"
#include "facestation/core/pose.h"
#include "facestation/faces/catalogue_faces.h"
#include "facestation/faces/face_edits.h"
#include "facestation/faces/face_export.h"
#include "facestation/faces/figure_labels.h"
#include "facestation/processing/caricature.h"

namespace facestation::faces {

namespace fs = std::filesystem;
using processing::PoseBasis;

// ------------------------------------------------------------------ the demo's outputs

namespace {

double seconds_since(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// Grid tiles are portrait, as faces are: a 4:3 tile would leave half of each one empty.
constexpr RenderSize kTile{256, 320};

Positions posed(const PoseBasis& b, std::size_t k, double amount) { return b.neutral + amount * b.displacements[k]; }

std::string percent(double a) { return std::to_string(static_cast<int>(std::lround(100.0 * a))) + " %"; }

std::string number(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    return buf;
}

// What figures.json says of a labelled picture: where its labels are, for a reader or a test.
nlohmann::json layout_json(const GridLayout& L, const std::string& title) {
    return {{"title", title}, {"labels", L.labels},       {"title_px", L.title_height}, {"header_px", L.header_height}, {"row_names_px", L.row_label_width},
            {"tile", {L.tile_width, L.tile_height}}, {"grid", {L.columns, L.rows}}, {"gap_px", L.gap}};
}

// Fig. 4: rows = the six expressions, columns = 0, 25, 50, 75, 100 %.
nlohmann::json write_fig4(const Face& face, const fs::path& out) {
    const std::vector<double> amounts{0.0, 0.25, 0.5, 0.75, 1.0};
    const auto box = framing_box(face.basis);
    const Colours colours = texture_colours(face);
    std::vector<ColourImage> tiles;
    std::vector<std::string> rows;
    GridLabels labels;
    labels.title = "Fig. 4  " + face.subject.pseudonym + ": each expression at 0 to 100 %";
    for (const double a : amounts) labels.columns.push_back(percent(a));
    for (const Pose expression : kExpressions) {
        const std::string pose(pose_name(expression));
        const auto it = std::find(face.basis.names.begin(), face.basis.names.end(), pose);
        if (it == face.basis.names.end()) continue;
        rows.push_back(pose);
        for (const double a : amounts)
            tiles.push_back(render_face(face, processing::interpolate(face.basis, pose, a), colours, box, kTile));
    }
    if (tiles.empty()) return {{"skipped", "the subject has none of the six expressions"}};
    labels.rows = rows;
    const LabelledGrid g = labelled_grid(tiles, static_cast<int>(amounts.size()), labels);
    write_png(out, g.image);
    return {{"file", out.filename().string()}, {"subject", face.subject.pseudonym}, {"rows", rows}, {"columns_amount", amounts},
            {"curve", "linear"}, {"layout", layout_json(g.layout, labels.title)}};
}

// Fig. 3: the heat map of displacement magnitude per pose (one colour scale for all), and the
// displacement vectors of one pose drawn on the neutral.
nlohmann::json write_fig3(const Face& face, const fs::path& heat_out, const fs::path& vectors_out) {
    const auto& b = face.basis;
    double max_mm = 0;
    for (const auto& M : b.displacements) max_mm = std::max(max_mm, M.rowwise().norm().maxCoeff());
    const auto box = framing_box(b);
    std::vector<ColourImage> tiles;
    for (std::size_t k = 0; k < b.names.size(); ++k)
        tiles.push_back(render_face(face, posed(b, k, 1.0), processing::displacement_colours(b.displacements[k], max_mm), box, kTile));
    GridLabels labels;
    labels.title = "Fig. 3  " + face.subject.pseudonym + ": displacement per pose";
    labels.captions = b.names;
    const LabelledGrid heat = labelled_grid(tiles, 4, labels);
    ColourBar bar;
    bar.lo = 0.0;
    bar.hi = max_mm > 0.0 ? max_mm : 1.0;
    bar.top = heat.layout.title_height;
    BarLayout bar_at;
    write_png(heat_out, with_colour_bar(heat.image, bar, &bar_at));

    std::size_t k = 0;
    const auto joy = std::find(b.names.begin(), b.names.end(), pose_name(Pose::kJoy));
    if (joy != b.names.end()) k = static_cast<std::size_t>(joy - b.names.begin());
    // Vertices that move more than 1 mm, thinned to every 16th so the vectors stay readable.
    processing::LineSegments lines;
    std::vector<Eigen::Index> chosen;
    for (Eigen::Index i = 0; i < b.neutral.rows(); i += 16)
        if (b.displacements[k].row(i).norm() > 1.0) chosen.push_back(i);
    lines.from.resize(static_cast<Eigen::Index>(chosen.size()), 3);
    lines.to.resize(static_cast<Eigen::Index>(chosen.size()), 3);
    for (std::size_t j = 0; j < chosen.size(); ++j) {
        lines.from.row(static_cast<Eigen::Index>(j)) = b.neutral.row(chosen[j]);
        lines.to.row(static_cast<Eigen::Index>(j)) = b.neutral.row(chosen[j]) + b.displacements[k].row(chosen[j]);
    }
    lines.colour = {200, 30, 30};
    lines.width_px = 1.5;
    lines.head_px = 5.0;
    GridLabels vlabels;
    vlabels.title = "Fig. 3  " + face.subject.pseudonym + ": " + b.names[k] + ", moves over 1 mm (every 16th vertex)";
    const LabelledGrid vectors = labelled_grid({render_face(face, b.neutral, {}, box, {768, 960}, lines)}, 1, vlabels, 0);
    write_png(vectors_out, vectors.image);
    return {{"heatmaps", {{"file", heat_out.filename().string()}, {"subject", face.subject.pseudonym}, {"poses", b.names},
                          {"columns", 4}, {"scale_mm", {0.0, max_mm}}, {"colour_map", "turbo (blue 0 mm, red max)"},
                          {"layout", layout_json(heat.layout, labels.title)},
                          {"colour_bar", {{"x", bar_at.x}, {"width", bar_at.width}, {"y_top", bar_at.y_top}, {"y_bottom", bar_at.y_bottom},
                                          {"ticks", bar.ticks}, {"unit", bar.unit}}}}},
            {"vectors", {{"file", vectors_out.filename().string()}, {"pose", b.names[k]}, {"vectors", chosen.size()},
                         {"arrowheads", chosen.size()}, {"drawn_on", kNeutralPoseName}, {"min_length_mm", 1.0}, {"every_nth_vertex", 16},
                         {"layout", layout_json(vectors.layout, vlabels.title)}}}};
}

// Fig. 5: the first subject's expressions (top row) transferred to two others from their neutrals.
nlohmann::json write_fig5(const Face& source, const std::vector<const Face*>& targets, const fs::path& out) {
    std::vector<std::string> poses;
    for (const Pose expression : kExpressions)
        if (const std::string p(pose_name(expression)); std::find(source.basis.names.begin(), source.basis.names.end(), p) != source.basis.names.end())
            poses.push_back(p);
    if (targets.empty() || poses.empty()) return {{"skipped", "needs at least two processed subjects"}};
    std::vector<ColourImage> tiles;
    nlohmann::json rows = nlohmann::json::array();
    GridLabels labels;
    auto add_row = [&](const Face& face, const PoseBasis& basis) {
        const auto box = framing_box(basis);
        const Colours colours = texture_colours(face);
        tiles.push_back(render_face(face, basis.neutral, colours, box, kTile));
        for (const auto& p : poses) tiles.push_back(render_face(face, processing::interpolate(basis, p, 1.0), colours, box, kTile));
    };
    add_row(source, source.basis);
    rows.push_back({{"subject", source.subject.pseudonym}, {"role", "source (own expressions)"}});
    labels.rows.push_back(source.subject.pseudonym + "\nown poses");
    for (const auto* t : targets) {
        processing::TransferResult r;
        const Face moved = transferred(source.basis, *t, &r);
        add_row(*t, moved.basis);
        rows.push_back({{"subject", t->subject.pseudonym}, {"role", "target (transferred from its neutral)"},
                        {"box_scale", {r.scale.x(), r.scale.y(), r.scale.z()}}});
        labels.rows.push_back(t->subject.pseudonym + "\ntransferred");
    }
    std::vector<std::string> columns{std::string(kNeutralPoseName)};
    columns.insert(columns.end(), poses.begin(), poses.end());
    labels.columns = columns;
    labels.title = "Fig. 5  " + source.subject.pseudonym + "'s expressions transferred to other people from their neutral";
    const LabelledGrid g = labelled_grid(tiles, static_cast<int>(poses.size()) + 1, labels);
    write_png(out, g.image);
    return {{"file", out.filename().string()}, {"rows", rows}, {"columns", columns}, {"layout", layout_json(g.layout, labels.title)}};
}

// Fig. 8: the subject at alpha = -0.5 .. 2 against the average neutral of every subject.
nlohmann::json write_fig8(const Face& face, const std::vector<Face>& all, const fs::path& out) {
    const std::vector<double> alphas{-0.5, 0.0, 0.5, 1.0, 1.5, 2.0};
    std::vector<Positions> neutrals;
    for (const auto& f : all) neutrals.push_back(f.mesh.V);
    const Positions average = processing::average_face(neutrals);
    std::vector<Positions> shapes;
    Eigen::AlignedBox3d box;
    for (const double a : alphas) {
        shapes.push_back(processing::caricature(face.mesh.V, average, a));
        for (Eigen::Index i = 0; i < shapes.back().rows(); ++i) box.extend(shapes.back().row(i).transpose());
    }
    std::vector<ColourImage> tiles;
    for (const auto& s : shapes) tiles.push_back(render_face(face, s, {}, box, kTile));
    GridLabels labels;
    labels.title = "Fig. 8  " + face.subject.pseudonym + ": caricature against the average of " + std::to_string(all.size()) + " faces";
    for (const double a : alphas) labels.columns.push_back("alpha " + number(a));
    const LabelledGrid g = labelled_grid(tiles, static_cast<int>(alphas.size()), labels);
    write_png(out, g.image);
    return {{"file", out.filename().string()}, {"subject", face.subject.pseudonym}, {"alphas", alphas},
            {"average_of", all.size()}, {"shading", "untextured, so that the shape shows"}, {"layout", layout_json(g.layout, labels.title)}};
}

}  // namespace

void write_animation_outputs(const fs::path& data_dir, const fs::path& out_dir) {
    const auto start = std::chrono::steady_clock::now();
    const auto catalogue = open_catalogue_read_only(data_dir);
    const auto subjects = processed_subjects(catalogue);
    if (subjects.empty()) throw_error(ErrorCode::kNotFound, "no subject in " + data_dir.string() + " has displacement matrices");
    fs::create_directories(out_dir);
    std::vector<Face> faces;
    for (const auto& s : subjects) faces.push_back(load_face(catalogue, s, true));

    nlohmann::json report{{"subjects", nlohmann::json::array()}};
    for (const auto& f : faces) {
        const fs::path glb = out_dir / f.subject.pseudonym / "face.glb";
        write_face(glb, OutputFormat::kGlb, f, default_animation(f));
        report["subjects"].push_back({{"subject", f.subject.pseudonym}, {"glb", (fs::path(f.subject.pseudonym) / "face.glb").string()},
                                      {"morph_targets", f.basis.names}});
    }
    const auto& first = faces.front();
    report["fig4"] = write_fig4(first, out_dir / "fig4-poses.png");
    report["fig3"] = write_fig3(first, out_dir / "fig3-heatmaps.png", out_dir / "fig3-vectors.png");
    std::vector<const Face*> targets;
    for (std::size_t i = 1; i < faces.size() && targets.size() < 2; ++i) targets.push_back(&faces[i]);
    report["fig5"] = write_fig5(first, targets, out_dir / "fig5-transfer.png");
    report["fig8"] = write_fig8(first, faces, out_dir / "fig8-caricature.png");

    // 3 s: rest -> joy -> surprise -> rest, eased, at 30 fps.
    const auto has = [&](const std::string& p) { return std::find(first.basis.names.begin(), first.basis.names.end(), p) != first.basis.names.end(); };
    const std::string joy(pose_name(Pose::kJoy)), surprise(pose_name(Pose::kSurprise));
    if (has(joy) && has(surprise)) {
        processing::Timeline t;
        t.curve = processing::Curve::kEaseInOut;
        t.keys = {{0.0, {{joy, 0.0}, {surprise, 0.0}}},
                  {1.0, {{joy, 1.0}, {surprise, 0.0}}},
                  {2.0, {{joy, 0.0}, {surprise, 1.0}}},
                  {3.0, {{joy, 0.0}, {surprise, 0.0}}}};
        const fs::path mp4 = out_dir / "animation-joy-surprise.mp4";
        Animation video;
        video.basis = first.basis;
        video.frames = timeline_frames(first.basis, t, 30.0);
        const auto& frames = video.frames;
        write_face(mp4, OutputFormat::kMp4, first, video);
        write_file_atomically(out_dir / "animation-joy-surprise.json", processing::timeline_to_json(t) + "\n");
        report["video"] = {{"file", mp4.filename().string()}, {"timeline", "animation-joy-surprise.json"}, {"subject", first.subject.pseudonym},
                           {"frames", frames.weights.rows()}, {"fps", 30}, {"size", {640, 480}}};
    } else {
        report["video"] = {{"skipped", "the first subject lacks joy or surprise"}};
    }
    report["seconds"] = seconds_since(start);
    write_file_atomically(out_dir / "figures.json", report.dump(2) + "\n");
}

}  // namespace facestation::faces
