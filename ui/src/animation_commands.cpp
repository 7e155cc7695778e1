// `facestation animate | blend | transfer | caricature | export | figures`: catalogue faces animated,
// blended, transferred or caricatured, written as .glb (morph targets, texture, animation), .ply, .png
// renders or .mp4 video. Thin: parse, load a Face (faces/catalogue_faces.h, or from the fleet's centre
// through central_subject.h), make it (faces/face_edits.h), write it (faces/face_export.h), print.
#include <array>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include "central_subject.h"
#include "facestation/core/error.h"
#include "facestation/core/image_io.h"
#include "facestation/faces/catalogue_faces.h"
#include "facestation/faces/face_edits.h"
#include "facestation/faces/face_export.h"
#include "facestation/faces/figures.h"
#include "facestation/processing/caricature.h"
#include "facestation/processing/face_regions.h"
#include "facestation/ui/cli_support.h"

namespace facestation::ui {
namespace {

namespace fs = std::filesystem;
using faces::Face;
using faces::OutputFormat;
using nlohmann::json;
using processing::PoseBasis;

// Options every animation command takes.
struct CommonArgs {
    std::string data;
    std::string out;
    std::string timeline;
    bool json = false;
    bool bare = false;    // the face mesh alone, without the eyes and the inner mouth
    CentralArgs central;  // where a fleet subject comes from (the commands that take one)
};

// A subject from the centre (a "STATION/ID" key, or any with --central; face.origin set, textured from
// the object store when the station has joined the fleet) or from the local catalogue.
Face load_face_as_stored(const CommonArgs& c, const std::string& key, bool with_texture, bool require_matrices) {
    const auto dir = data_dir_or_default(c.data);
    if (const auto source = central_source(c.central, dir, key)) {
        progress("fetching " + key + " from the centre", c.json);
        return load_central_face(*source, key, require_matrices, with_texture, c.json);
    }
    const auto catalogue = faces::open_catalogue_read_only(dir);
    if (!require_matrices) return faces::load_neutral(catalogue, key, with_texture);
    // A face reconstructed from a photo animates with the average base's poses (faces/face_edits.h).
    std::string poses_from;
    Face face = faces::load_animatable_face(catalogue, key, with_texture, &poses_from);
    // Said even with --json (on stderr): the poses are not the subject's own.
    if (poses_from != "own") progress(face.subject.pseudonym + " has no poses of its own: using the " + poses_from);
    return face;
}
Face load_face(const CommonArgs& c, const std::string& key, bool with_texture, bool require_matrices) {
    Face face = load_face_as_stored(c, key, with_texture, require_matrices);
    face.eyes_and_mouth = !c.bare;
    return face;
}

// The result's provenance: where a centre's subject came from.
void add_origin(nlohmann::json& result, const char* key, const std::optional<faces::FleetOrigin>& origin) {
    if (origin) result[key] = fleet_origin_json(*origin);
}
std::string origin_text(const std::optional<faces::FleetOrigin>& origin) {
    if (!origin) return "";
    return "; from the centre: " + origin->station + "/" + std::to_string(origin->id);
}

void add_common(CLI::App* cmd, CommonArgs& a, const std::string& out_help, bool timeline) {
    add_data_option(*cmd, a.data);
    cmd->add_option("--out", a.out, out_help)->required();
    if (timeline) cmd->add_option("--timeline", a.timeline, "keyframed weights (JSON, see `facestation animate --help`) instead of the default animation");
    cmd->add_flag("--json", a.json, "one JSON object describing what was written");
    cmd->add_flag("--bare", a.bare, "the face mesh alone: no eyeballs and inner mouth in .glb, .png and .mp4");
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
    const OutputFormat kind = faces::output_format(out, {OutputFormat::kGlb, OutputFormat::kMp4, OutputFormat::kPng, OutputFormat::kPly});
    check_fps(a.fps);
    const bool timeline = !a.c.timeline.empty();
    if (timeline && !a.pose.empty()) throw_error(ErrorCode::kInvalidArgument, "give --pose or --timeline, not both");
    if (!timeline && a.pose.empty()) throw_error(ErrorCode::kInvalidArgument, "animate needs --pose NAME (or --timeline FILE.json)");
    if (timeline && kind == OutputFormat::kPng)
        throw_error(ErrorCode::kInvalidArgument, "a timeline is written as .glb, .mp4 or .ply (one per frame), not .png");
    const double to = parse_number("--to", a.to);
    if (to < 0 || to > 1) throw_error(ErrorCode::kInvalidArgument, "--to must be between 0 and 1, got " + a.to);
    if (a.frames < 0 || a.frames > 100000) throw_error(ErrorCode::kInvalidArgument, "--frames must be between 1 and 100000");
    const auto curve = a.ease ? processing::Curve::kEaseInOut : processing::Curve::kLinear;
    const processing::Timeline tl = timeline ? faces::read_timeline_file(a.c.timeline) : processing::Timeline{};

    progress("loading " + a.subject, a.c.json);
    const bool still = kind == OutputFormat::kPng || kind == OutputFormat::kPly;
    const Face face = load_face(a.c, a.subject, kind != OutputFormat::kPly, true);

    // The frames: a timeline's samples, or `frames` steps from rest to `to` of the pose (default 1 s).
    faces::Animation animation;
    animation.basis = face.basis;
    animation.fps = timeline && !a.fps_given ? tl.fps : a.fps;
    animation.name = timeline ? fs::path(a.c.timeline).stem().string() : a.pose;
    auto& frames = animation.frames;
    if (timeline) {
        frames = faces::timeline_frames(face.basis, tl, animation.fps);
    } else {
        const int k = processing::pose_index(face.basis, a.pose);
        const int n = still ? 1 : (a.frames > 0 ? a.frames : static_cast<int>(std::lround(a.fps)) + 1);
        frames.weights = Eigen::MatrixXd::Zero(n, static_cast<Eigen::Index>(face.basis.names.size()));
        for (int i = 0; i < n; ++i) {
            const double amount = n == 1 ? to : to * i / (n - 1);
            frames.times_s.push_back(i / animation.fps);
            frames.weights(i, k) = processing::apply_curve(amount, curve);
        }
    }
    const Eigen::Index n = frames.weights.rows();
    progress("writing " + out.string() + " (" + std::to_string(n) + (n == 1 ? " frame)" : " frames)"), a.c.json);
    if (still && !timeline) {
        // Exact arithmetic for one pose (0 gives the neutral bit for bit); the packed float path of
        // write_face for timelines, where speed matters and 1e-6 mm does not.
        faces::write_face_shape(out, kind, face, processing::interpolate(face.basis, a.pose, to, curve), faces::framing_box(face.basis));
    } else {
        faces::write_face(out, kind, face, animation);
    }
    json r{{"subject", face.subject.pseudonym}, {"out", out.string()}, {"format", faces::output_format_name(kind)}, {"frames", n}, {"fps", animation.fps}};
    if (timeline) r["timeline"] = a.c.timeline;
    else r.update({{"pose", a.pose}, {"to", to}, {"curve", processing::curve_name(curve)}});
    add_origin(r, "fleet_origin", face.origin);
    print_result(a.c.json, r, "wrote " + out.string() + " (" + face.subject.pseudonym + ", " + (timeline ? a.c.timeline : a.pose + " to " + a.to) +
                                  ", " + std::to_string(n) + (n == 1 ? " frame" : " frames") + origin_text(face.origin) + ")");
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
    const OutputFormat kind = faces::output_format(out, {OutputFormat::kGlb, OutputFormat::kPly, OutputFormat::kPng});
    const auto weights = processing::parse_pose_weights(a.weights);
    if (weights.empty()) throw_error(ErrorCode::kInvalidArgument, "--weights is empty: give e.g. joy=0.6,surprise=0.3");
    progress("loading " + a.subject, a.c.json);
    const Face face = load_face(a.c, a.subject, kind != OutputFormat::kPly, true);
    faces::write_face_shape(out, kind, face, processing::blend(face.basis, weights), faces::framing_box(face.basis));
    json w = json::object();
    for (const auto& pw : weights) w[pw.pose] = pw.weight;
    json r{{"subject", face.subject.pseudonym}, {"out", out.string()}, {"format", faces::output_format_name(kind)}, {"weights", w}};
    add_origin(r, "fleet_origin", face.origin);
    print_result(a.c.json, r, "wrote " + out.string() + " (" + face.subject.pseudonym + ", " + a.weights + origin_text(face.origin) + ")");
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
    std::string base, to, pose, method = "box";
};

void run_transfer(const TransferArgs& a) {
    const fs::path out(a.c.out);
    const OutputFormat kind = faces::output_format(out, {OutputFormat::kGlb, OutputFormat::kPly, OutputFormat::kPng, OutputFormat::kMp4});
    if (kind == OutputFormat::kPly && a.pose.empty()) throw_error(ErrorCode::kInvalidArgument, "a .ply holds one pose: give --pose NAME");
    if (!a.c.timeline.empty() && kind != OutputFormat::kGlb && kind != OutputFormat::kMp4)
        throw_error(ErrorCode::kInvalidArgument, "--timeline needs a .glb or .mp4 output");
    const auto method = processing::parse_transfer_method(a.method);
    if (!method) throw_error(ErrorCode::kInvalidArgument, "--method must be box or deformation, got '" + a.method + "'");
    const auto catalogue = faces::open_catalogue_read_only(data_dir_or_default(a.c.data));
    progress("loading the target " + a.to, a.c.json);
    Face target = faces::load_neutral(catalogue, a.to, kind != OutputFormat::kPly);
    target.eyes_and_mouth = !a.c.bare;

    PoseBasis base;
    json base_json;
    std::optional<faces::FleetOrigin> origin;
    if (a.base == "average") {
        std::vector<std::string> names;
        base = faces::average_base(catalogue, target.subject, &names, [&](const std::string& m) { progress(m, a.c.json); });
        base_json = {{"average_of", names}};
    } else if (const auto source = central_source(a.c.central, data_dir_or_default(a.c.data), a.base)) {
        // The base from the fleet's centre: only its neutral and matrices are needed.
        progress("fetching the base " + a.base + " from the centre", a.c.json);
        const auto b = load_central_face(*source, a.base, true, false, a.c.json);
        base = b.basis;
        base_json = b.subject.pseudonym;
        origin = b.origin;
    } else {
        const auto b = faces::load_face(catalogue, a.base, false);
        base = b.basis;
        base_json = b.subject.pseudonym;
    }
    processing::TransferResult fit;
    Face moved = faces::transferred(base, target, &fit, *method);
    const PoseBasis& t = moved.basis;
    progress("writing " + out.string(), a.c.json);
    if (kind == OutputFormat::kPly) {
        faces::write_face_shape(out, kind, moved, processing::interpolate(t, a.pose, 1.0));
    } else if (kind == OutputFormat::kPng) {
        const auto box = faces::framing_box(t);
        if (!a.pose.empty()) {
            faces::write_face_shape(out, kind, moved, processing::interpolate(t, a.pose, 1.0), box);
        } else {
            // The target's neutral and every transferred pose, in a row.
            const Colours colours = faces::texture_colours(moved);
            std::vector<ColourImage> tiles{faces::render_face(moved, t.neutral, colours, box, {256, 320})};
            for (const auto& p : t.names) tiles.push_back(faces::render_face(moved, processing::interpolate(t, p, 1.0), colours, box, {256, 320}));
            if (out.has_parent_path()) fs::create_directories(out.parent_path());
            write_png(out, faces::tile_grid(tiles, static_cast<int>(tiles.size())));
        }
    } else {
        const auto tl = a.c.timeline.empty() ? faces::every_pose_in_turn(t.names) : faces::read_timeline_file(a.c.timeline);
        faces::Animation animation;
        animation.basis = t;
        animation.fps = tl.fps;
        animation.frames = faces::timeline_frames(t, tl, tl.fps);
        animation.name = a.c.timeline.empty() ? faces::kEveryPoseInTurn : fs::path(a.c.timeline).stem().string();
        faces::write_face(out, kind, moved, animation);
    }
    json result{{"base", base_json}, {"target", target.subject.pseudonym}, {"out", out.string()}, {"format", faces::output_format_name(kind)},
                {"poses", t.names}, {"method", processing::transfer_method_name(*method)},
                {"box_scale", {fit.scale.x(), fit.scale.y(), fit.scale.z()}}};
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
    cmd->add_option("--method", a->method,
                    "box: the paper's bounding-box scaling; deformation: deformation transfer (Sumner and Popovic), which "
                    "folds far fewer triangles")
        ->capture_default_str();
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
    const OutputFormat kind = faces::output_format(out, {OutputFormat::kPly, OutputFormat::kPng});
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
    const Face face = load_face(a.c, a.subject, false, false);
    std::vector<std::string> keys;
    if (a.average_of == "all") {
        // The station's own processed subjects (a fleet subject's neutral is averaged with them, not for them).
        std::error_code ec;
        if (!face.origin || fs::exists(data_dir_or_default(a.c.data) / "catalogue.db", ec))
            for (const auto& s : faces::processed_subjects(faces::open_catalogue_read_only(data_dir_or_default(a.c.data)))) keys.push_back(s.pseudonym);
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
        const auto f = load_face(a.c, k, false, false);
        neutrals.push_back(f.mesh.V);
        names.push_back(f.subject.pseudonym);
        if (f.origin) origins.push_back(fleet_origin_json(*f.origin));
    }
    if (neutrals.size() == 1 && names.front() == face.subject.pseudonym)
        progress("warning: the average of " + names.front() + " alone is that face, so every factor returns it", a.c.json);
    const Positions average = processing::average_face(neutrals);
    const Positions V = regional ? processing::caricature(face.mesh.V, average, processing::region_alphas(by_region))
                                 : processing::caricature(face.mesh.V, average, factor);
    faces::write_face_shape(out, kind, face, V);
    json r{{"subject", face.subject.pseudonym}, {"out", out.string()}, {"format", faces::output_format_name(kind)}, {"factor", factor}, {"average_of", names}};
    add_origin(r, "fleet_origin", face.origin);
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
    const processing::Timeline tl_file = tl_given ? faces::read_timeline_file(a.c.timeline) : processing::Timeline{};
    progress("loading " + a.subject, a.c.json);
    const Face face = load_face(a.c, a.subject, true, true);
    faces::Animation animation;
    animation.basis = face.basis;
    const auto tl = tl_given ? tl_file : faces::every_pose_in_turn(face.basis.names);
    animation.frames = faces::timeline_frames(face.basis, tl, 0.0);
    animation.name = tl_given ? fs::path(a.c.timeline).stem().string() : faces::kEveryPoseInTurn;
    progress("writing " + (dir / "face.glb").string(), a.c.json);
    const auto files = faces::write_face_folder(dir, face, animation);
    const auto& b = face.basis;
    const auto n = animation.frames.weights.rows();
    json r{{"subject", face.subject.pseudonym}, {"out", dir.string()}, {"files", files}, {"morph_targets", b.names},
           {"animation_frames", n}, {"animation_s", processing::timeline_duration(tl)}, {"textured", face.texture.has_value()}};
    add_origin(r, "fleet_origin", face.origin);
    print_result(a.c.json, r,
                 "wrote " + dir.string() + ": face.glb (" + std::to_string(b.names.size()) + " morph targets, texture, " + std::to_string(n) +
                     "-frame animation) and " + std::to_string(b.names.size() + 1) + " .ply files");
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
    faces::write_animation_outputs(data_dir_or_default(a.data), out);
    const auto report = nlohmann::json::parse(slurp_file(out / "figures.json"));
    print_result(a.json, report, "wrote " + out.string() + ": <subject>/face.glb, fig3-heatmaps.png, fig3-vectors.png, fig4-poses.png, "
                                 "fig5-transfer.png, fig8-caricature.png, animation-joy-surprise.mp4, figures.json");
}

void add_figures_command(CLI::App& app, int& exit_status) {
    auto a = std::make_shared<FiguresArgs>();
    auto* cmd = app.add_subcommand("figures",
                                   "The demo's animation outputs for a catalogue: per subject face.glb, the paper's Fig. 3, 4, 5 and 8 "
                                   "as PNG, and a joy -> surprise video");
    add_data_option(*cmd, a->data);
    cmd->add_option("--out", a->out, "output folder")->required();
    on_run(*cmd, a->json, "print figures.json on stdout", exit_status, [a] { run_figures(*a); });
}
const bool kFiguresRegistered = register_command(add_figures_command);

}  // namespace
}  // namespace facestation::ui
