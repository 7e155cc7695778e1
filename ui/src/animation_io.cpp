// Catalogue -> PoseBasis loading, texture coordinates from the neutral scan, timelines and the output
// writers shared by the animation commands and the demo (animation_io.h).
#include "animation_io.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "facestation/capture/enrolment.h"
#include "facestation/capture/station.h"
#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"
#include "facestation/core/image_io.h"
#include "facestation/core/video_writer.h"
#include "facestation/processing/caricature.h"
#include "facestation/processing/scan_mesh.h"
#include "facestation/processing/surface_query.h"
#include "facestation/processing/transfer.h"
#include "facestation/storage/data_dir.h"

namespace facestation::ui {

namespace fs = std::filesystem;
using processing::PoseBasis;

const std::vector<std::string>& expression_poses() {
    static const std::vector<std::string> poses = [] {
        std::vector<std::string> p;
        for (const auto& pose : capture::EnrolmentPlan{}.poses)
            if (pose != "neutral" && pose != "eyes_closed") p.push_back(pose);
        return p;
    }();
    return poses;
}

// Order of poses in a basis: the enrolment plan's, then any others by name (the catalogue returns
// them by name), so that figures and morph targets come out in the order people are asked for them.
int pose_plan_rank(const std::string& pose) {
    const auto& plan = capture::EnrolmentPlan{}.poses;
    const auto it = std::find(plan.begin(), plan.end(), pose);
    return it == plan.end() ? static_cast<int>(plan.size()) : static_cast<int>(it - plan.begin());
}

fs::path data_dir_or_default(const std::string& data) { return data.empty() ? storage::default_data_dir() : fs::path(data); }

storage::Catalogue open_catalogue_read_only(const fs::path& dir) {
    std::error_code ec;
    if (!fs::exists(dir / "catalogue.db", ec))
        throw_error(ErrorCode::kNotFound, "no catalogue in " + dir.string() + " (give --data, or enrol someone first)");
    storage::CatalogueOptions o;
    o.read_only = true;
    return storage::Catalogue(dir, o);
}

namespace {

int plan_rank(const std::string& pose) { return pose_plan_rank(pose); }

storage::CaptureId neutral_capture_of(const storage::Subject& subject, const storage::StoredDisplacements& d) {
    const auto detail = nlohmann::json::parse(d.provenance_detail, nullptr, false);
    if (detail.is_discarded() || !detail.is_object() || !detail.contains("neutral_capture") || !detail["neutral_capture"].is_number_integer())
        throw_error(ErrorCode::kCorrupt, "subject " + subject.pseudonym + ": the " + d.pose +
                                             " matrix does not name its neutral capture (provenance_detail); reprocess the subject");
    return storage::CaptureId(detail["neutral_capture"].get<std::int64_t>());
}

// The newest accepted neutral capture that has a corresponded mesh: the neutral of a subject enrolled
// with the neutral only (no matrices), e.g. a transfer target.
std::optional<storage::CaptureId> newest_corresponded_neutral(const storage::Catalogue& catalogue, const storage::Subject& subject) {
    std::optional<storage::CaptureId> best;
    for (const auto& c : catalogue.subject_captures(subject.id)) {
        if (c.pose != "neutral" || c.verdict != storage::CaptureVerdict::kAccepted) continue;
        const auto levels = catalogue.mesh_levels(c.id);
        if (std::find(levels.begin(), levels.end(), 4) == levels.end()) continue;
        if (!best || *best < c.id) best = c.id;
    }
    return best;
}

Mesh corresponded_mesh(const storage::Catalogue& catalogue, const storage::Subject& subject, storage::CaptureId capture) {
    auto mesh = catalogue.mesh(capture, 4);
    if (!mesh)
        throw_error(ErrorCode::kNotFound, "subject " + subject.pseudonym + " has no corresponded neutral mesh (capture " +
                                              std::to_string(capture.value) + "): process it first");
    return std::move(*mesh);
}

}  // namespace

SubjectFace load_subject_face(const storage::Catalogue& catalogue, const storage::Subject& subject, bool with_texture) {
    auto matrices = catalogue.displacements(subject.id);
    if (matrices.empty())
        throw_error(ErrorCode::kNotFound, "subject " + subject.pseudonym + " has no displacement matrices: enrol and process it first");
    std::stable_sort(matrices.begin(), matrices.end(), [](const auto& a, const auto& b) {
        const int ra = plan_rank(a.pose), rb = plan_rank(b.pose);
        return ra != rb ? ra < rb : a.pose < b.pose;
    });
    SubjectFace face;
    face.subject = subject;
    face.neutral_capture = neutral_capture_of(subject, matrices.front());
    for (const auto& m : matrices)
        if (neutral_capture_of(subject, m) != face.neutral_capture)
            throw_error(ErrorCode::kCorrupt, "subject " + subject.pseudonym +
                                                 ": its matrices refer to different neutral captures; reprocess the subject");
    face.mesh = corresponded_mesh(catalogue, subject, face.neutral_capture);
    face.basis.neutral = face.mesh.V;
    for (const auto& m : matrices) {
        if (m.D.rows() != face.mesh.V.rows())
            throw_error(ErrorCode::kCorrupt, "subject " + subject.pseudonym + ": the " + m.pose + " matrix has " +
                                                 std::to_string(m.D.rows()) + " rows, its neutral mesh " +
                                                 std::to_string(face.mesh.V.rows()) + " vertices");
        face.basis.names.push_back(m.pose);
        face.basis.displacements.emplace_back(m.D.cast<double>());
    }
    processing::validate_pose_basis(face.basis);
    if (with_texture) add_texture(catalogue, face);
    return face;
}

SubjectFace load_subject_face(const storage::Catalogue& catalogue, const std::string& subject_key, bool with_texture) {
    return load_subject_face(catalogue, catalogue.resolve_subject(subject_key), with_texture);
}

SubjectFace load_subject_neutral(const storage::Catalogue& catalogue, const std::string& subject_key, bool with_texture) {
    const auto subject = catalogue.resolve_subject(subject_key);
    if (!catalogue.displacements(subject.id).empty()) {
        auto face = load_subject_face(catalogue, subject, with_texture);
        face.basis.names.clear();
        face.basis.displacements.clear();
        return face;
    }
    const auto capture = newest_corresponded_neutral(catalogue, subject);
    if (!capture)
        throw_error(ErrorCode::kNotFound, "subject " + subject.pseudonym + " has no corresponded neutral mesh: enrol and process it first");
    SubjectFace face;
    face.subject = subject;
    face.neutral_capture = *capture;
    face.mesh = corresponded_mesh(catalogue, subject, *capture);
    face.basis.neutral = face.mesh.V;
    if (with_texture) add_texture(catalogue, face);
    return face;
}

std::vector<storage::Subject> processed_subjects(const storage::Catalogue& catalogue) {
    std::vector<storage::Subject> out;
    // Artificial sets (the viseme head) are bases for speech, not people to average or animate.
    for (auto& s : catalogue.subjects())
        if (s.kind != storage::SubjectKind::kArtificial && !catalogue.displacements(s.id).empty()) out.push_back(std::move(s));
    return out;
}

// UVs: each corresponded vertex takes the uv of the closest point on the raw neutral scan, interpolated
// in that raw triangle. Chosen over projecting with the scanner's pinhole because the catalogue does not
// store the camera's intrinsics (they are a property of the device, or of the simulator) while the raw
// mesh carries the registered uv of every range pixel; and the corresponded vertices were projected onto
// that very surface, so the closest point is the vertex itself (sub-pixel, unlike the nearest raw vertex,
// which would quantise the uv to the range grid).
void add_texture(const storage::Catalogue& catalogue, SubjectFace& face) {
    const auto capture = catalogue.capture(face.neutral_capture);
    if (face.subject.kind == storage::SubjectKind::kReconstructed && face.mesh.uv.rows() == face.mesh.V.rows()) {
        // A face reconstructed from a photo has no scan: its mesh carries uv into its stored texture
        // (reconstruction_catalogue.h).
        face.texture = capture::capture_colour_image(catalogue, capture);
        return;
    }
    add_texture_from_scan(face, capture::capture_range_image(catalogue, capture), capture::capture_colour_image(catalogue, capture));
}

void add_texture_from_scan(SubjectFace& face, const RangeImage& range, ColourImage colour) {
    const processing::ScanMesh raw = processing::mesh_from_range_image(range, &colour);
    if (raw.mesh.uv.rows() != raw.mesh.V.rows())
        throw_error(ErrorCode::kInternal, "the raw neutral mesh of " + face.subject.pseudonym + " carries no uv");
    const processing::SurfaceQuery query(raw.mesh.V, raw.mesh.F);
    const auto& V = face.mesh.V;
    face.mesh.uv.resize(V.rows(), 2);
    for (Eigen::Index i = 0; i < V.rows(); ++i) {
        const auto hit = query.closest_point(V.row(i).transpose());
        if (!hit) throw_error(ErrorCode::kInternal, "no closest point on the raw neutral scan of " + face.subject.pseudonym);
        const auto t = raw.mesh.F.row(hit->triangle);
        const double b1 = hit->barycentric.x(), b2 = hit->barycentric.y(), b0 = 1.0 - b1 - b2;
        face.mesh.uv.row(i) = b0 * raw.mesh.uv.row(t(0)) + b1 * raw.mesh.uv.row(t(1)) + b2 * raw.mesh.uv.row(t(2));
    }
    face.texture = std::move(colour);
}

Colours texture_colours(const Mesh& mesh, const std::optional<ColourImage>& texture) {
    if (!texture || mesh.uv.rows() != mesh.V.rows() || texture->width < 1 || texture->height < 1) return {};
    const auto& img = *texture;
    Colours out(mesh.V.rows(), 3);
    auto texel = [&](int r, int c, int k) {
        r = std::clamp(r, 0, img.height - 1);
        c = std::clamp(c, 0, img.width - 1);
        return static_cast<double>(img.rgb[(static_cast<std::size_t>(r) * static_cast<std::size_t>(img.width) + static_cast<std::size_t>(c)) * 3 +
                                           static_cast<std::size_t>(k)]);
    };
    for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) {
        // uv has v up (row 0 of the image at v = 1); bilinear between the four nearest texels.
        const double x = mesh.uv(i, 0) * img.width - 0.5, y = (1.0 - mesh.uv(i, 1)) * img.height - 0.5;
        const int c0 = static_cast<int>(std::floor(x)), r0 = static_cast<int>(std::floor(y));
        const double fx = x - c0, fy = y - r0;
        for (int k = 0; k < 3; ++k) {
            const double v = (1 - fy) * ((1 - fx) * texel(r0, c0, k) + fx * texel(r0, c0 + 1, k)) +
                             fy * ((1 - fx) * texel(r0 + 1, c0, k) + fx * texel(r0 + 1, c0 + 1, k));
            out(i, k) = static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
        }
    }
    return out;
}

processing::Timeline demo_timeline(const std::vector<std::string>& poses, double seconds_per_pose) {
    processing::Timeline t;
    t.curve = processing::Curve::kEaseInOut;
    auto rest = [&](double at) {
        processing::Keyframe k{at, {}};
        for (const auto& p : poses) k.weights.push_back({p, 0.0});
        return k;
    };
    t.keys.push_back(rest(0.0));
    for (std::size_t i = 0; i < poses.size(); ++i) {
        const double start = static_cast<double>(i) * seconds_per_pose;
        auto peak = rest(start + 0.5 * seconds_per_pose);
        peak.weights[i].weight = 1.0;
        t.keys.push_back(peak);
        t.keys.push_back(rest(start + seconds_per_pose));
    }
    processing::validate_timeline(t);
    return t;
}

processing::Timeline read_timeline_file(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw_error(ErrorCode::kNotFound, "cannot read the timeline " + path.string());
    std::stringstream ss;
    ss << in.rdbuf();
    try {
        return processing::parse_timeline(ss.str());
    } catch (const Error& e) {
        throw_error(e.code(), path.filename().string() + ": " + e.what());
    }
}

FrameWeights timeline_frames(const PoseBasis& basis, const processing::Timeline& timeline, double fps) {
    const auto samples = processing::sample_frames(timeline, fps);
    const auto index = processing::pose_indices(basis, samples.poses);
    FrameWeights out;
    out.times_s = samples.times_s;
    out.weights = Eigen::MatrixXd::Zero(samples.weights.rows(), static_cast<Eigen::Index>(basis.names.size()));
    for (std::size_t j = 0; j < index.size(); ++j) out.weights.col(index[j]) = samples.weights.col(static_cast<Eigen::Index>(j));
    return out;
}

processing::WeightTimeline to_gltf_animation(const FrameWeights& frames, const std::string& name) {
    processing::WeightTimeline t;
    t.name = name;
    t.times_s = Eigen::Map<const Eigen::VectorXd>(frames.times_s.data(), static_cast<Eigen::Index>(frames.times_s.size()));
    t.weights = frames.weights;
    return t;
}

processing::GltfFace gltf_face(const Mesh& topology, const PoseBasis& basis, const std::optional<ColourImage>& texture) {
    processing::GltfFace f;
    f.neutral.V = basis.neutral;
    f.neutral.F = topology.F;
    if (texture && topology.uv.rows() == topology.V.rows()) {
        f.neutral.uv = topology.uv;
        f.texture = texture;
    }
    for (std::size_t k = 0; k < basis.names.size(); ++k) f.poses.emplace_back(basis.names[k], basis.displacements[k]);
    return f;
}

Eigen::AlignedBox3d framing_box(const PoseBasis& basis) {
    Eigen::AlignedBox3d box;
    for (Eigen::Index i = 0; i < basis.neutral.rows(); ++i) box.extend(basis.neutral.row(i).transpose());
    for (const auto& M : basis.displacements)
        for (Eigen::Index i = 0; i < M.rows(); ++i) box.extend((basis.neutral.row(i) + M.row(i)).transpose());
    return box;
}

ColourImage render_face(const Mesh& topology, const Positions& V, const Colours& colours, const Eigen::AlignedBox3d& framing,
                        RenderSize size, const processing::LineSegments& lines) {
    Mesh m;
    m.V = V;
    m.F = topology.F;
    if (colours.rows() == V.rows()) m.colours = colours;
    processing::RenderOptions o;
    o.width = size.width;
    o.height = size.height;
    o.framing = framing;
    return processing::render_mesh(m, o, lines);
}

void write_video(const fs::path& path, const Mesh& topology, const PoseBasis& basis, const Colours& colours, const FrameWeights& frames,
                 double fps, RenderSize size, const fs::path& audio) {
    if (frames.weights.rows() < 1) throw_error(ErrorCode::kInvalidArgument, "an animation needs at least one frame");
    const auto packed = processing::pack_poses(basis);
    const auto box = framing_box(basis);
    VideoOptions vo;
    vo.fps = fps;
    vo.preset = "veryfast";  // the renders dominate; a slower preset would only shrink a small file
    vo.audio = audio;
    VideoWriter writer(path, size.width, size.height, vo);
    Positions V;
    for (Eigen::Index f = 0; f < frames.weights.rows(); ++f) {
        processing::blend_into(packed, frames.weights.row(f).transpose(), V);
        writer.write(render_face(topology, V, colours, box, size));
    }
    writer.finish();
}

ColourImage tile_grid(const std::vector<ColourImage>& tiles, int columns, int gap_px) {
    if (tiles.empty() || columns < 1) throw_error(ErrorCode::kInvalidArgument, "a grid needs tiles and columns");
    const int tw = tiles.front().width, th = tiles.front().height;
    const int rows = (static_cast<int>(tiles.size()) + columns - 1) / columns;
    const int cols = std::min<int>(columns, static_cast<int>(tiles.size()));
    ColourImage out;
    out.width = cols * tw + (cols + 1) * gap_px;
    out.height = rows * th + (rows + 1) * gap_px;
    out.rgb.assign(static_cast<std::size_t>(out.width) * static_cast<std::size_t>(out.height) * 3, 255);
    for (std::size_t i = 0; i < tiles.size(); ++i) {
        const auto& t = tiles[i];
        if (t.width != tw || t.height != th) throw_error(ErrorCode::kInvalidArgument, "grid tiles differ in size");
        const int x0 = gap_px + static_cast<int>(i % static_cast<std::size_t>(columns)) * (tw + gap_px);
        const int y0 = gap_px + static_cast<int>(i / static_cast<std::size_t>(columns)) * (th + gap_px);
        for (int r = 0; r < th; ++r)
            std::copy_n(t.rgb.begin() + static_cast<std::ptrdiff_t>(r) * tw * 3, tw * 3,
                        out.rgb.begin() + (static_cast<std::ptrdiff_t>(y0 + r) * out.width + x0) * 3);
    }
    return out;
}

std::string output_kind(const fs::path& out) {
    std::string ext = out.extension().string();
    if (!ext.empty() && ext[0] == '.') ext.erase(0, 1);
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return ext;
}

// ------------------------------------------------------------------ the demo's outputs

namespace {

double seconds_since(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// Grid tiles are portrait, as faces are: a 4:3 tile would leave half of each one empty.
constexpr RenderSize kTile{256, 320};

Positions posed(const PoseBasis& b, std::size_t k, double amount) { return b.neutral + amount * b.displacements[k]; }

// Fig. 4: rows = the six expressions, columns = 0, 25, 50, 75, 100 %.
nlohmann::json write_fig4(const SubjectFace& face, const fs::path& out) {
    const std::vector<double> amounts{0.0, 0.25, 0.5, 0.75, 1.0};
    const auto box = framing_box(face.basis);
    const Colours colours = texture_colours(face.mesh, face.texture);
    std::vector<ColourImage> tiles;
    std::vector<std::string> rows;
    for (const auto& pose : expression_poses()) {
        const auto it = std::find(face.basis.names.begin(), face.basis.names.end(), pose);
        if (it == face.basis.names.end()) continue;
        rows.push_back(pose);
        for (const double a : amounts)
            tiles.push_back(render_face(face.mesh, processing::interpolate(face.basis, pose, a), colours, box, kTile));
    }
    if (tiles.empty()) return {{"skipped", "the subject has none of the six expressions"}};
    write_png(out, tile_grid(tiles, static_cast<int>(amounts.size())));
    return {{"file", out.filename().string()}, {"subject", face.subject.pseudonym}, {"rows", rows}, {"columns_amount", amounts},
            {"curve", "linear"}};
}

// Fig. 3: the heat map of displacement magnitude per pose (one colour scale for all), and the
// displacement vectors of one pose drawn on the neutral.
nlohmann::json write_fig3(const SubjectFace& face, const fs::path& heat_out, const fs::path& vectors_out) {
    const auto& b = face.basis;
    double max_mm = 0;
    for (const auto& M : b.displacements) max_mm = std::max(max_mm, M.rowwise().norm().maxCoeff());
    const auto box = framing_box(b);
    std::vector<ColourImage> tiles;
    for (std::size_t k = 0; k < b.names.size(); ++k)
        tiles.push_back(render_face(face.mesh, posed(b, k, 1.0), processing::displacement_colours(b.displacements[k], max_mm), box, kTile));
    write_png(heat_out, tile_grid(tiles, 4));

    std::size_t k = 0;
    const auto joy = std::find(b.names.begin(), b.names.end(), "joy");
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
    write_png(vectors_out, render_face(face.mesh, b.neutral, {}, box, {768, 960}, lines));
    return {{"heatmaps", {{"file", heat_out.filename().string()}, {"subject", face.subject.pseudonym}, {"poses", b.names},
                          {"columns", 4}, {"scale_mm", {0.0, max_mm}}, {"colour_map", "turbo (blue 0 mm, red max)"}}},
            {"vectors", {{"file", vectors_out.filename().string()}, {"pose", b.names[k]}, {"vectors", chosen.size()},
                         {"drawn_on", "neutral"}, {"min_length_mm", 1.0}, {"every_nth_vertex", 16}}}};
}

// Fig. 5: the first subject's expressions (top row) transferred to two others from their neutrals.
nlohmann::json write_fig5(const SubjectFace& source, const std::vector<const SubjectFace*>& targets, const fs::path& out) {
    std::vector<std::string> poses;
    for (const auto& p : expression_poses())
        if (std::find(source.basis.names.begin(), source.basis.names.end(), p) != source.basis.names.end()) poses.push_back(p);
    if (targets.empty() || poses.empty()) return {{"skipped", "needs at least two processed subjects"}};
    std::vector<ColourImage> tiles;
    nlohmann::json rows = nlohmann::json::array();
    auto add_row = [&](const SubjectFace& face, const PoseBasis& basis) {
        const auto box = framing_box(basis);
        const Colours colours = texture_colours(face.mesh, face.texture);
        tiles.push_back(render_face(face.mesh, basis.neutral, colours, box, kTile));
        for (const auto& p : poses) tiles.push_back(render_face(face.mesh, processing::interpolate(basis, p, 1.0), colours, box, kTile));
    };
    add_row(source, source.basis);
    rows.push_back({{"subject", source.subject.pseudonym}, {"role", "source (own expressions)"}});
    for (const auto* t : targets) {
        const auto r = processing::transfer_poses(source.basis, t->mesh.V);
        add_row(*t, r.target);
        rows.push_back({{"subject", t->subject.pseudonym}, {"role", "target (transferred from its neutral)"},
                        {"box_scale", {r.scale.x(), r.scale.y(), r.scale.z()}}});
    }
    write_png(out, tile_grid(tiles, static_cast<int>(poses.size()) + 1));
    std::vector<std::string> columns{"neutral"};
    columns.insert(columns.end(), poses.begin(), poses.end());
    return {{"file", out.filename().string()}, {"rows", rows}, {"columns", columns}};
}

// Fig. 8: the subject at alpha = -0.5 .. 2 against the average neutral of every subject.
nlohmann::json write_fig8(const SubjectFace& face, const std::vector<SubjectFace>& all, const fs::path& out) {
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
    for (const auto& s : shapes) tiles.push_back(render_face(face.mesh, s, {}, box, kTile));
    write_png(out, tile_grid(tiles, static_cast<int>(alphas.size())));
    return {{"file", out.filename().string()}, {"subject", face.subject.pseudonym}, {"alphas", alphas},
            {"average_of", all.size()}, {"shading", "untextured, so that the shape shows"}};
}

}  // namespace

void write_animation_outputs(const fs::path& data_dir, const fs::path& out_dir) {
    const auto start = std::chrono::steady_clock::now();
    const auto catalogue = open_catalogue_read_only(data_dir);
    const auto subjects = processed_subjects(catalogue);
    if (subjects.empty()) throw_error(ErrorCode::kNotFound, "no subject in " + data_dir.string() + " has displacement matrices");
    fs::create_directories(out_dir);
    std::vector<SubjectFace> faces;
    for (const auto& s : subjects) faces.push_back(load_subject_face(catalogue, s, true));

    nlohmann::json report{{"subjects", nlohmann::json::array()}};
    for (const auto& f : faces) {
        auto g = gltf_face(f.mesh, f.basis, f.texture);
        g.animations.push_back(to_gltf_animation(timeline_frames(f.basis, demo_timeline(f.basis.names), 30.0), "every pose in turn"));
        const fs::path glb = out_dir / f.subject.pseudonym / "face.glb";
        fs::create_directories(glb.parent_path());
        processing::write_glb(glb, g);
        report["subjects"].push_back({{"subject", f.subject.pseudonym}, {"glb", (fs::path(f.subject.pseudonym) / "face.glb").string()},
                                      {"morph_targets", f.basis.names}});
    }
    const auto& first = faces.front();
    report["fig4"] = write_fig4(first, out_dir / "fig4-poses.png");
    report["fig3"] = write_fig3(first, out_dir / "fig3-heatmaps.png", out_dir / "fig3-vectors.png");
    std::vector<const SubjectFace*> targets;
    for (std::size_t i = 1; i < faces.size() && targets.size() < 2; ++i) targets.push_back(&faces[i]);
    report["fig5"] = write_fig5(first, targets, out_dir / "fig5-transfer.png");
    report["fig8"] = write_fig8(first, faces, out_dir / "fig8-caricature.png");

    // 3 s: rest -> joy -> surprise -> rest, eased, at 30 fps.
    const auto has = [&](const std::string& p) { return std::find(first.basis.names.begin(), first.basis.names.end(), p) != first.basis.names.end(); };
    if (has("joy") && has("surprise")) {
        processing::Timeline t;
        t.curve = processing::Curve::kEaseInOut;
        t.keys = {{0.0, {{"joy", 0.0}, {"surprise", 0.0}}},
                  {1.0, {{"joy", 1.0}, {"surprise", 0.0}}},
                  {2.0, {{"joy", 0.0}, {"surprise", 1.0}}},
                  {3.0, {{"joy", 0.0}, {"surprise", 0.0}}}};
        const fs::path mp4 = out_dir / "animation-joy-surprise.mp4";
        const auto frames = timeline_frames(first.basis, t, 30.0);
        write_video(mp4, first.mesh, first.basis, texture_colours(first.mesh, first.texture), frames, 30.0);
        write_file_atomically(out_dir / "animation-joy-surprise.json", processing::timeline_to_json(t) + "\n");
        report["video"] = {{"file", mp4.filename().string()}, {"timeline", "animation-joy-surprise.json"}, {"subject", first.subject.pseudonym},
                           {"frames", frames.weights.rows()}, {"fps", 30}, {"size", {640, 480}}};
    } else {
        report["video"] = {{"skipped", "the first subject lacks joy or surprise"}};
    }
    report["seconds"] = seconds_since(start);
    write_file_atomically(out_dir / "figures.json", report.dump(2) + "\n");
}

}  // namespace facestation::ui
