// `facestation animate | blend | transfer | caricature | export`: the animation functions of processing/
// on catalogue subjects, written as .glb (morph targets, texture, animation), .ply, .png renders or
// .mp4 video (issue 7 item 6). Thin: parse, load through animation_io.h (or from the fleet's centre
// through central_subject.h), call processing, write, print.
#include <array>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include "animation_io.h"
#include "central_subject.h"
#include "facestation/core/error.h"
#include "facestation/core/image_io.h"
#include "facestation/core/mesh_io.h"
#include "facestation/processing/caricature.h"
#include "facestation/processing/face_regions.h"
#include "facestation/processing/transfer.h"
#include "facestation/ui/cli_support.h"

namespace facestation::ui {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using processing::PoseBasis;

// Options every animation command takes.
struct CommonArgs {
    std::string data;
    std::string out;
    std::string timeline;
    bool json = false;
    CentralArgs central;  // where a fleet subject comes from (the commands that take one)
};

// A subject from the centre (a "STATION/ID" key, or any with --central) or from the local catalogue.
// `origin` is set to the fleet_origin provenance for a centre's subject, textured from the object store
// when the station has joined the fleet.
SubjectFace load_face(const CommonArgs& c, const std::string& key, bool with_texture, bool require_matrices, nlohmann::json& origin) {
    const auto dir = data_dir_or_default(c.data);
    if (const auto source = central_source(c.central, dir, key)) {
        progress("fetching " + key + " from the centre", c.json);
        return load_central_face(*source, key, require_matrices, with_texture, origin, c.json);
    }
    const auto catalogue = open_catalogue_read_only(dir);
    return require_matrices ? load_subject_face(catalogue, key, with_texture) : load_subject_neutral(catalogue, key, with_texture);
}

// The result's provenance: where a centre's subject came from.
void add_origin(nlohmann::json& result, const char* key, const nlohmann::json& origin) {
    if (!origin.is_null()) result[key] = origin;
}
std::string origin_text(const nlohmann::json& origin) {
    if (origin.is_null()) return "";
    return "; from the centre: " + origin["station"].get<std::string>() + "/" + std::to_string(origin["id"].get<std::int64_t>());
}

void add_common(CLI::App* cmd, CommonArgs& a, const std::string& out_help, bool timeline) {
    cmd->add_option("--data", a.data, "data directory (default: $FACESTATION_DATA, else the XDG data folder)");
    cmd->add_option("--out", a.out, out_help)->required();
    if (timeline) cmd->add_option("--timeline", a.timeline, "keyframed weights (JSON, see `facestation animate --help`) instead of the default animation");
    cmd->add_flag("--json", a.json, "one JSON object describing what was written");
}

// Throws Error(kInvalidArgument) unless `out` ends in one of `kinds`.
std::string require_kind(const fs::path& out, const std::vector<std::string>& kinds) {
    const std::string kind = output_kind(out);
    if (std::find(kinds.begin(), kinds.end(), kind) != kinds.end()) return kind;
    std::string list;
    for (const auto& k : kinds) list += (list.empty() ? "." : ", .") + k;
    throw_error(ErrorCode::kInvalidArgument, "--out " + out.string() + ": the file must end in " + list);
}

void make_parent(const fs::path& out) {
    if (out.has_parent_path()) fs::create_directories(out.parent_path());
}

// Parses a number option given as text so that a bad value gets our one-line error, not CLI11's.
double parse_number(const std::string& option, const std::string& text) {
    std::size_t used = 0;
    double v = 0;
    try {
        v = std::stod(text, &used);
    } catch (const std::exception&) {
        used = 0;
    }
    if (used == 0 || used != text.size() || !std::isfinite(v))
        throw_error(ErrorCode::kInvalidArgument, option + " must be a finite number, got '" + text + "'");
    return v;
}

void check_fps(double fps) {
    if (!(fps > 0 && fps <= 240)) throw_error(ErrorCode::kInvalidArgument, "--fps must be above 0 and at most 240");
}

Mesh with_positions(const Mesh& topology, const Positions& V) {
    Mesh m;
    m.V = V;
    m.F = topology.F;
    return m;
}

std::string slurp_file(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

void print_result(bool as_json, const json& result, const std::string& human) {
    if (as_json) std::cout << result.dump() << std::endl;
    else std::cout << human << std::endl;
}

// ------------------------------------------------------------------ animate

struct AnimateArgs {
    CommonArgs c;
    std::string subject, pose;
    std::string to = "1.0";
    bool ease = false;
    int frames = 0;
    double fps = 30.0;
    bool fps_given = false;  // else a timeline's own fps
};

void run_animate(const AnimateArgs& a) {
    const fs::path out(a.c.out);
    const std::string kind = require_kind(out, {"glb", "mp4", "png", "ply"});
    check_fps(a.fps);
    const bool timeline = !a.c.timeline.empty();
    if (timeline && !a.pose.empty()) throw_error(ErrorCode::kInvalidArgument, "give --pose or --timeline, not both");
    if (!timeline && a.pose.empty()) throw_error(ErrorCode::kInvalidArgument, "animate needs --pose NAME (or --timeline FILE.json)");
    if (timeline && kind == "png") throw_error(ErrorCode::kInvalidArgument, "a timeline is written as .glb, .mp4 or .ply (one per frame), not .png");
    const double to = parse_number("--to", a.to);
    if (to < 0 || to > 1) throw_error(ErrorCode::kInvalidArgument, "--to must be between 0 and 1, got " + a.to);
    if (a.frames < 0 || a.frames > 100000) throw_error(ErrorCode::kInvalidArgument, "--frames must be between 1 and 100000");
    const auto curve = a.ease ? processing::Curve::kEaseInOut : processing::Curve::kLinear;
    const processing::Timeline tl = timeline ? read_timeline_file(a.c.timeline) : processing::Timeline{};

    progress("loading " + a.subject, a.c.json);
    const bool textured = kind != "ply";
    json origin;
    const SubjectFace face = load_face(a.c, a.subject, textured, true, origin);
    const auto& b = face.basis;

    // The frames: a timeline's samples, or `frames` steps from rest to `to` of the pose (default 1 s).
    FrameWeights frames;
    const double fps = timeline && !a.fps_given ? tl.fps : a.fps;
    if (timeline) {
        frames = timeline_frames(b, tl, fps);
    } else {
        const int k = processing::pose_index(b, a.pose);
        const int n = kind == "png" || kind == "ply" ? 1 : (a.frames > 0 ? a.frames : static_cast<int>(std::lround(a.fps)) + 1);
        frames.weights = Eigen::MatrixXd::Zero(n, static_cast<Eigen::Index>(b.names.size()));
        for (int i = 0; i < n; ++i) {
            const double amount = n == 1 ? to : to * i / (n - 1);
            frames.times_s.push_back(i / fps);
            frames.weights(i, k) = processing::apply_curve(amount, curve);
        }
    }
    const Eigen::Index n = frames.weights.rows();
    make_parent(out);
    progress("writing " + out.string() + " (" + std::to_string(n) + (n == 1 ? " frame)" : " frames)"), a.c.json);
    if (kind == "glb") {
        auto g = gltf_face(face.mesh, b, face.texture);
        g.animations.push_back(to_gltf_animation(frames, timeline ? fs::path(a.c.timeline).stem().string() : a.pose));
        processing::write_glb(out, g);
    } else if (kind == "mp4") {
        write_video(out, face.mesh, b, texture_colours(face.mesh, face.texture), frames, fps);
    } else {
        Positions V;
        const auto packed = processing::pack_poses(b);
        for (Eigen::Index f = 0; f < n; ++f) {
            // Exact arithmetic for one pose (0 gives the neutral bit for bit); the packed float path
            // for timelines, where speed matters and 1e-6 mm does not.
            if (timeline) processing::blend_into(packed, frames.weights.row(f).transpose(), V);
            else V = processing::interpolate(b, a.pose, to, curve);
            if (kind == "png") {
                write_png(out, render_face(face.mesh, V, texture_colours(face.mesh, face.texture), framing_box(b)));
            } else {
                char suffix[32];
                std::snprintf(suffix, sizeof suffix, "-%04lld", static_cast<long long>(f));
                const fs::path file = n == 1 ? out : out.parent_path() / (out.stem().string() + suffix + ".ply");
                write_ply(file, with_positions(face.mesh, V));
            }
        }
    }
    json r{{"subject", face.subject.pseudonym}, {"out", out.string()}, {"format", kind}, {"frames", n}, {"fps", fps}};
    if (timeline) r["timeline"] = a.c.timeline;
    else r.update({{"pose", a.pose}, {"to", to}, {"curve", processing::curve_name(curve)}});
    add_origin(r, "fleet_origin", origin);
    print_result(a.c.json, r, "wrote " + out.string() + " (" + face.subject.pseudonym + ", " + (timeline ? a.c.timeline : a.pose + " to " + a.to) +
                                  ", " + std::to_string(n) + (n == 1 ? " frame" : " frames") + origin_text(origin) + ")");
}

void add_animate_command(CLI::App& app, int& exit_status) {
    auto a = std::make_shared<AnimateArgs>();
    auto* cmd = app.add_subcommand("animate",
                                   "A subject making a pose from rest to --to (or along a timeline), as .glb, .mp4, .png or .ply.\n"
                                   "Timeline JSON: {\"fps\": 30, \"curve\": \"linear\"|\"ease\", \"keys\": [{\"t\": 0, \"weights\": {\"joy\": 0}}, "
                                   "{\"t\": 1, \"weights\": {\"joy\": 1, \"surprise\": 0.3}}]}");
    cmd->add_option("--subject", a->subject, "pseudonym or id, or STATION/ID of a fleet subject at the centre")->required();
    cmd->add_option("--pose", a->pose, "pose name (joy, sadness, fear, anger, surprise, disgust, eyes_closed)");
    cmd->add_option("--to", a->to, "amount of the pose at the end, 0..1 (.png and .ply show this amount)")->capture_default_str();
    cmd->add_flag("--ease", a->ease, "ease in and out (smoothstep) instead of the paper's linear interpolation");
    cmd->add_option("--frames", a->frames, "frames from rest to --to for .glb and .mp4 (default: one second)");
    auto* fps = cmd->add_option("--fps", a->fps, "frames per second (default: 30, or the timeline's own)");
    add_common(cmd, a->c, "output file: .glb, .mp4, .png or .ply (with --timeline: .ply writes one file per frame, NAME-0000.ply ...)", true);
    add_central_options(cmd, a->c.central, "--subject");
    cmd->callback([a, fps, &exit_status] {
        a->fps_given = fps->count() > 0;
        exit_status = run_reporting_errors(a->c.json, [&] { run_animate(*a); });
    });
}
const bool kAnimateRegistered = register_command(add_animate_command);

// ------------------------------------------------------------------ blend

struct BlendArgs {
    CommonArgs c;
    std::string subject, weights;
};

void run_blend(const BlendArgs& a) {
    const fs::path out(a.c.out);
    const std::string kind = require_kind(out, {"glb", "ply", "png"});
    const auto weights = processing::parse_pose_weights(a.weights);
    if (weights.empty()) throw_error(ErrorCode::kInvalidArgument, "--weights is empty: give e.g. joy=0.6,surprise=0.3");
    progress("loading " + a.subject, a.c.json);
    json origin;
    const SubjectFace face = load_face(a.c, a.subject, kind != "ply", true, origin);
    const Positions V = processing::blend(face.basis, weights);
    make_parent(out);
    if (kind == "ply") {
        write_ply(out, with_positions(face.mesh, V));
    } else if (kind == "png") {
        write_png(out, render_face(face.mesh, V, texture_colours(face.mesh, face.texture), framing_box(face.basis)));
    } else {
        // The blend itself as the file's geometry (textured, no morph targets): what opens is what was asked for.
        PoseBasis blended;
        blended.neutral = V;
        processing::write_glb(out, gltf_face(face.mesh, blended, face.texture));
    }
    json w = json::object();
    for (const auto& pw : weights) w[pw.pose] = pw.weight;
    json r{{"subject", face.subject.pseudonym}, {"out", out.string()}, {"format", kind}, {"weights", w}};
    add_origin(r, "fleet_origin", origin);
    print_result(a.c.json, r, "wrote " + out.string() + " (" + face.subject.pseudonym + ", " + a.weights + origin_text(origin) + ")");
}

void add_blend_command(CLI::App& app, int& exit_status) {
    auto a = std::make_shared<BlendArgs>();
    auto* cmd = app.add_subcommand("blend", "A weighted blend of a subject's poses, V = N + sum w_k M_k, as .glb, .ply or .png");
    cmd->add_option("--subject", a->subject, "pseudonym or id, or STATION/ID of a fleet subject at the centre")->required();
    cmd->add_option("--weights", a->weights, "pose=weight list, weights 0..1, e.g. joy=0.6,surprise=0.3")->required();
    add_common(cmd, a->c, "output file: .glb, .ply or .png", false);
    add_central_options(cmd, a->c.central, "--subject");
    cmd->callback([a, &exit_status] { exit_status = run_reporting_errors(a->c.json, [&] { run_blend(*a); }); });
}
const bool kBlendRegistered = register_command(add_blend_command);

// ------------------------------------------------------------------ transfer

struct TransferArgs {
    CommonArgs c;
    std::string base, to, pose;
};

void run_transfer(const TransferArgs& a) {
    const fs::path out(a.c.out);
    const std::string kind = require_kind(out, {"glb", "ply", "png", "mp4"});
    if (kind == "ply" && a.pose.empty()) throw_error(ErrorCode::kInvalidArgument, "a .ply holds one pose: give --pose NAME");
    if (!a.c.timeline.empty() && kind != "glb" && kind != "mp4")
        throw_error(ErrorCode::kInvalidArgument, "--timeline needs a .glb or .mp4 output");
    const auto catalogue = open_catalogue_read_only(data_dir_or_default(a.c.data));
    progress("loading the target " + a.to, a.c.json);
    const SubjectFace target = load_subject_neutral(catalogue, a.to, kind != "ply");

    PoseBasis base;
    json base_json, origin;
    if (a.base == "average") {
        // Every processed subject but the target: a person's own expressions must not help predict them.
        std::vector<PoseBasis> bases;
        std::vector<std::string> names;
        for (const auto& s : processed_subjects(catalogue)) {
            if (s.id == target.subject.id) continue;
            progress("loading " + s.pseudonym + " for the average base", a.c.json);
            bases.push_back(load_subject_face(catalogue, s, false).basis);
            names.push_back(s.pseudonym);
        }
        if (bases.empty())
            throw_error(ErrorCode::kNotFound, "--base average needs at least one processed subject besides " + target.subject.pseudonym);
        base = processing::average_pose_basis(bases);
        base_json = {{"average_of", names}};
    } else if (const auto source = central_source(a.c.central, data_dir_or_default(a.c.data), a.base)) {
        // The base from the fleet's centre (issue 13 item 5): only its neutral and matrices are needed.
        progress("fetching the base " + a.base + " from the centre", a.c.json);
        const auto b = load_central_face(*source, a.base, true, false, origin, a.c.json);
        base = b.basis;
        base_json = b.subject.pseudonym;
    } else {
        const auto b = load_subject_face(catalogue, a.base, false);
        base = b.basis;
        base_json = b.subject.pseudonym;
    }
    const auto r = processing::transfer_poses(base, target.mesh.V);
    const PoseBasis& t = r.target;
    make_parent(out);
    progress("writing " + out.string(), a.c.json);
    const Colours colours = texture_colours(target.mesh, target.texture);
    if (kind == "ply") {
        write_ply(out, with_positions(target.mesh, processing::interpolate(t, a.pose, 1.0)));
    } else if (kind == "png") {
        const auto box = framing_box(t);
        if (!a.pose.empty()) {
            write_png(out, render_face(target.mesh, processing::interpolate(t, a.pose, 1.0), colours, box));
        } else {
            // The target's neutral and every transferred pose, in a row.
            std::vector<ColourImage> tiles{render_face(target.mesh, t.neutral, colours, box, {256, 320})};
            for (const auto& p : t.names) tiles.push_back(render_face(target.mesh, processing::interpolate(t, p, 1.0), colours, box, {256, 320}));
            write_png(out, tile_grid(tiles, static_cast<int>(tiles.size())));
        }
    } else {
        const auto tl = a.c.timeline.empty() ? demo_timeline(t.names) : read_timeline_file(a.c.timeline);
        const auto frames = timeline_frames(t, tl, tl.fps);
        if (kind == "mp4") {
            write_video(out, target.mesh, t, colours, frames, tl.fps);
        } else {
            auto g = gltf_face(target.mesh, t, target.texture);
            g.animations.push_back(to_gltf_animation(frames, a.c.timeline.empty() ? "every pose in turn" : fs::path(a.c.timeline).stem().string()));
            processing::write_glb(out, g);
        }
    }
    json result{{"base", base_json}, {"target", target.subject.pseudonym}, {"out", out.string()}, {"format", kind}, {"poses", t.names},
                {"box_scale", {r.scale.x(), r.scale.y(), r.scale.z()}}};
    add_origin(result, "fleet_origin", origin);
    print_result(a.c.json, result,
                 "wrote " + out.string() + " (" + (a.base == "average" ? std::string("the average base") : base_json.get<std::string>()) +
                     "'s " + std::to_string(t.names.size()) + " poses on " + target.subject.pseudonym + origin_text(origin) + ")");
}

void add_transfer_command(CLI::App& app, int& exit_status) {
    auto a = std::make_shared<TransferArgs>();
    auto* cmd = app.add_subcommand("transfer",
                                   "A subject's poses (or the average of all others') transferred to another subject's neutral, "
                                   "as .glb, .ply, .png or .mp4");
    cmd->add_option("--base", a->base,
                    "pseudonym or id of the subject whose expressions are used, 'average', or STATION/ID of a fleet subject at the centre")
        ->required();
    cmd->add_option("--to", a->to, "pseudonym or id of the subject that receives them (its neutral is enough)")->required();
    cmd->add_option("--pose", a->pose, "one pose for .ply (required) and .png (default: a row of every pose)");
    add_common(cmd, a->c, "output file: .glb, .ply, .png or .mp4", true);
    add_central_options(cmd, a->c.central, "--base");
    cmd->callback([a, &exit_status] { exit_status = run_reporting_errors(a->c.json, [&] { run_transfer(*a); }); });
}
const bool kTransferRegistered = register_command(add_transfer_command);

// ------------------------------------------------------------------ caricature

struct CaricatureArgs {
    CommonArgs c;
    std::string subject, factor, average_of = "all", regions;
};

constexpr double kMaxFactor = 5.0;  // beyond this the face folds through itself; nobody wants that mesh

double parse_factor(const std::string& option, const std::string& text) {
    const double f = parse_number(option, text);
    if (std::abs(f) > kMaxFactor)
        throw_error(ErrorCode::kInvalidArgument, option + " must be between -5 and 5, got " + text);
    return f;
}

void run_caricature(const CaricatureArgs& a) {
    const fs::path out(a.c.out);
    const std::string kind = require_kind(out, {"ply", "png"});
    const double factor = parse_factor("--factor", a.factor);
    // --region mouth=2,nose=1.2: those regions get their own factor, the others --factor.
    std::array<double, processing::kFaceRegionCount> by_region;
    by_region.fill(factor);
    bool regional = false;
    std::stringstream items(a.regions);
    for (std::string item; std::getline(items, item, ',');) {
        const auto eq = item.find('=');
        if (eq == std::string::npos) throw_error(ErrorCode::kInvalidArgument, "--region item '" + item + "' is not region=factor");
        const std::string name = item.substr(0, eq);
        int found = -1;
        std::string known;
        for (int r = 0; r < processing::kFaceRegionCount; ++r) {
            const std::string n(processing::face_region_name(static_cast<processing::FaceRegion>(r)));
            known += (known.empty() ? "" : ", ") + n;
            if (n == name) found = r;
        }
        if (found < 0) throw_error(ErrorCode::kInvalidArgument, "unknown face region '" + name + "' (known: " + known + ")");
        by_region[static_cast<std::size_t>(found)] = parse_factor("--region " + name, item.substr(eq + 1));
        regional = true;
    }

    progress("loading " + a.subject, a.c.json);
    json origin;
    const SubjectFace face = load_face(a.c, a.subject, false, false, origin);
    std::vector<std::string> keys;
    if (a.average_of == "all") {
        // The station's own processed subjects (a fleet subject's neutral is averaged with them, not for them).
        std::error_code ec;
        if (origin.is_null() || fs::exists(data_dir_or_default(a.c.data) / "catalogue.db", ec))
            for (const auto& s : processed_subjects(open_catalogue_read_only(data_dir_or_default(a.c.data)))) keys.push_back(s.pseudonym);
    } else {
        std::stringstream ss(a.average_of);
        for (std::string k; std::getline(ss, k, ',');)
            if (!k.empty()) keys.push_back(k);
        if (keys.empty()) throw_error(ErrorCode::kInvalidArgument, "--average-of is empty: give 'all' or a comma-separated list of subjects");
    }
    std::vector<Positions> neutrals;
    std::vector<std::string> names;
    json origins = json::array();
    if (keys.empty()) {
        neutrals.push_back(face.mesh.V);
        names.push_back(face.subject.pseudonym);
    }
    for (const auto& k : keys) {
        json o;
        const auto f = load_face(a.c, k, false, false, o);
        neutrals.push_back(f.mesh.V);
        names.push_back(f.subject.pseudonym);
        if (!o.is_null()) origins.push_back(o);
    }
    if (neutrals.size() == 1 && names.front() == face.subject.pseudonym)
        progress("warning: the average of " + names.front() + " alone is that face, so every factor returns it", a.c.json);
    const Positions average = processing::average_face(neutrals);
    const Positions V = regional ? processing::caricature(face.mesh.V, average, processing::region_alphas(by_region))
                                 : processing::caricature(face.mesh.V, average, factor);
    make_parent(out);
    if (kind == "ply") {
        write_ply(out, with_positions(face.mesh, V));
    } else {
        Eigen::AlignedBox3d box;
        for (Eigen::Index i = 0; i < V.rows(); ++i) box.extend(V.row(i).transpose());
        write_png(out, render_face(face.mesh, V, {}, box));
    }
    json r{{"subject", face.subject.pseudonym}, {"out", out.string()}, {"format", kind}, {"factor", factor}, {"average_of", names}};
    add_origin(r, "fleet_origin", origin);
    if (!origins.empty()) r["average_fleet_origins"] = origins;
    if (regional) {
        json reg = json::object();
        for (int i = 0; i < processing::kFaceRegionCount; ++i)
            reg[std::string(processing::face_region_name(static_cast<processing::FaceRegion>(i)))] = by_region[static_cast<std::size_t>(i)];
        r["region_factors"] = reg;
    }
    print_result(a.c.json, r,
                 "wrote " + out.string() + " (" + face.subject.pseudonym + " at factor " + a.factor + " against the average of " +
                     std::to_string(names.size()) + (names.size() == 1 ? " subject)" : " subjects)"));
}

void add_caricature_command(CLI::App& app, int& exit_status) {
    auto a = std::make_shared<CaricatureArgs>();
    auto* cmd = app.add_subcommand("caricature",
                                   "A subject's neutral moved from the average face by a factor, v' = a + factor (v - a): above 1 "
                                   "exaggerates, 0..1 goes towards the average, below 0 gives the anti-face; as .ply or .png");
    cmd->add_option("--subject", a->subject, "pseudonym or id, or STATION/ID of a fleet subject at the centre")->required();
    cmd->add_option("--factor", a->factor, "alpha, -5..5 (1 returns the subject, 0 the average)")->required();
    cmd->add_option("--average-of", a->average_of, "'all' processed subjects, or a comma-separated list")->capture_default_str();
    cmd->add_option("--region", a->regions,
                    "per-region factors overriding --factor, e.g. mouth=2,nose=1.5 (forehead, brows, eyes, nose, cheeks, mouth, chin_jaw)");
    add_common(cmd, a->c, "output file: .ply or .png", false);
    add_central_options(cmd, a->c.central, "--subject and --average-of");
    cmd->callback([a, &exit_status] { exit_status = run_reporting_errors(a->c.json, [&] { run_caricature(*a); }); });
}
const bool kCaricatureRegistered = register_command(add_caricature_command);

// ------------------------------------------------------------------ export

struct ExportArgs {
    CommonArgs c;
    std::string subject;
};

void run_export(const ExportArgs& a) {
    const fs::path dir(a.c.out);
    const auto tl_given = !a.c.timeline.empty();
    const processing::Timeline tl_file = tl_given ? read_timeline_file(a.c.timeline) : processing::Timeline{};
    progress("loading " + a.subject, a.c.json);
    json origin;
    const SubjectFace face = load_face(a.c, a.subject, true, true, origin);
    const auto& b = face.basis;
    const auto tl = tl_given ? tl_file : demo_timeline(b.names);
    fs::create_directories(dir);
    progress("writing " + (dir / "face.glb").string(), a.c.json);
    auto g = gltf_face(face.mesh, b, face.texture);
    const auto frames = timeline_frames(b, tl, 0.0);
    g.animations.push_back(to_gltf_animation(frames, tl_given ? fs::path(a.c.timeline).stem().string() : "every pose in turn"));
    processing::write_glb(dir / "face.glb", g);
    json files = json::array({"face.glb", "neutral.ply"});
    Mesh neutral = face.mesh;  // with the uv the .glb uses
    write_ply(dir / "neutral.ply", neutral);
    for (std::size_t k = 0; k < b.names.size(); ++k) {
        neutral.V = b.neutral + b.displacements[k];
        write_ply(dir / (b.names[k] + ".ply"), neutral);
        files.push_back(b.names[k] + ".ply");
    }
    json r{{"subject", face.subject.pseudonym}, {"out", dir.string()}, {"files", files}, {"morph_targets", b.names},
           {"animation_frames", frames.weights.rows()}, {"animation_s", processing::timeline_duration(tl)}, {"textured", face.texture.has_value()}};
    add_origin(r, "fleet_origin", origin);
    print_result(a.c.json, r,
                 "wrote " + dir.string() + ": face.glb (" + std::to_string(b.names.size()) + " morph targets, texture, " +
                     std::to_string(frames.weights.rows()) + "-frame animation) and " + std::to_string(b.names.size() + 1) + " .ply files");
}

void add_export_command(CLI::App& app, int& exit_status) {
    auto a = std::make_shared<ExportArgs>();
    auto* cmd = app.add_subcommand("export",
                                   "A subject as DIR/face.glb (neutral, texture, a morph target per pose, an animation) and DIR/<pose>.ply");
    cmd->add_option("--subject", a->subject, "pseudonym or id, or STATION/ID of a fleet subject at the centre")->required();
    add_common(cmd, a->c, "output folder", true);
    add_central_options(cmd, a->c.central, "--subject");
    cmd->callback([a, &exit_status] { exit_status = run_reporting_errors(a->c.json, [&] { run_export(*a); }); });
}
const bool kExportRegistered = register_command(add_export_command);

// ------------------------------------------------------------------ figures

struct FiguresArgs {
    std::string data, out;
    bool json = false;
};

void run_figures(const FiguresArgs& a) {
    const fs::path out(a.out);
    progress("writing the animation outputs and the paper's figures to " + out.string(), a.json);
    write_animation_outputs(data_dir_or_default(a.data), out);
    const auto report = nlohmann::json::parse(slurp_file(out / "figures.json"));
    print_result(a.json, report, "wrote " + out.string() + ": <subject>/face.glb, fig3-heatmaps.png, fig3-vectors.png, fig4-poses.png, "
                                 "fig5-transfer.png, fig8-caricature.png, animation-joy-surprise.mp4, figures.json");
}

void add_figures_command(CLI::App& app, int& exit_status) {
    auto a = std::make_shared<FiguresArgs>();
    auto* cmd = app.add_subcommand("figures",
                                   "The demo's animation outputs for a catalogue: per subject face.glb, the paper's Fig. 3, 4, 5 and 8 "
                                   "as PNG, and a joy -> surprise video");
    cmd->add_option("--data", a->data, "data directory (default: $FACESTATION_DATA, else the XDG data folder)");
    cmd->add_option("--out", a->out, "output folder")->required();
    cmd->add_flag("--json", a->json, "print figures.json on stdout");
    cmd->callback([a, &exit_status] { exit_status = run_reporting_errors(a->json, [&] { run_figures(*a); }); });
}
const bool kFiguresRegistered = register_command(add_figures_command);

}  // namespace
}  // namespace facestation::ui
