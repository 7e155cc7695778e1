// `facestation correspond`: subdivision-with-projection correspondence of one scan, or of a face made
// from the model (--demo), reporting Table I per level.
#include <chrono>
#include <filesystem>
#include <iostream>

#include "facestation/core/error.h"
#include "facestation/core/mesh_io.h"
#include "facestation/processing/correspondence.h"
#include "facestation/processing/face_model.h"
#include "facestation/processing/landmark_file.h"
#include "facestation/core/image_io.h"
#include "facestation/processing/nonrigid_refinement.h"
#include "facestation/processing/photometric_refinement.h"
#include "facestation/sim/resampled_face.h"
#include "facestation/ui/cli_support.h"

namespace facestation::ui {

namespace {

struct CorrespondArgs {
    std::string scan, landmarks, out;
    // The refinement and its template (the subject's corresponded neutral); by default nicp when a
    // neutral is given (the station's default), none otherwise (a neutral itself).
    std::string refine, neutral;
    std::string colour, neutral_scan, neutral_colour;  // flow, both: the two colour images and the neutral's raw scan
    int levels = 4;
    bool demo = false, json = false;
    std::uint64_t seed = 1;
};

nlohmann::json report_json(const processing::CorrespondenceResult& r, double seconds) {
    nlohmann::json levels = nlohmann::json::array();
    for (const auto& l : r.levels)
        levels.push_back({{"level", l.level}, {"vertices", l.vertices}, {"triangles", l.triangles},
                          {"projection_mm", to_json(l.projection_mm)}, {"fallbacks", l.fallbacks}});
    return {{"levels", levels}, {"seconds", seconds}};
}

void print_table(const processing::CorrespondenceResult& r) {
    std::printf("level  vertices  triangles  projection mm (mean / p95 / max)  fallbacks\n");
    for (const auto& l : r.levels)
        std::printf("%5d  %8d  %9d  %8.3f / %6.3f / %6.3f          %9d\n", l.level, l.vertices, l.triangles,
                    l.projection_mm.mean, l.projection_mm.p95, l.projection_mm.max, l.fallbacks);
}

void run(const CorrespondArgs& a) {
    processing::CorrespondenceOptions options;
    options.levels = a.levels;
    if (a.levels < 0 || a.levels > 4) throw_error(ErrorCode::kInvalidArgument, "--levels must be between 0 and 4");
    const std::string method = !a.refine.empty() ? a.refine : a.neutral.empty() ? "none" : "nicp";
    const auto refine = processing::parse_refine_method(method);
    if (!refine) throw_error(ErrorCode::kInvalidArgument, "--refine takes none, nicp, flow or both, not \"" + a.refine + "\"");
    const bool nicp = *refine == processing::RefineMethod::kNicp || *refine == processing::RefineMethod::kBoth;
    const bool flow = processing::refine_method_uses_colour(*refine);
    if (flow && (a.colour.empty() || a.neutral_scan.empty() || a.neutral_colour.empty()))
        throw_error(ErrorCode::kInvalidArgument, "--refine " + method +
                                                     " needs --colour (the scan's colour image), --neutral-scan (the neutral's raw scan, with uv) and --neutral-colour");
    if (*refine != processing::RefineMethod::kNone && (a.demo || a.neutral.empty()))
        throw_error(ErrorCode::kInvalidArgument, "--refine " + method + " needs --neutral (the subject's corresponded neutral) and a --scan");
    if (!a.out.empty()) check_mesh_extension(a.out, "--out");
    if (a.demo) {
        progress("loading the face model", a.json);
        const auto& model = processing::default_face_model();
        progress("making a face (seed " + std::to_string(a.seed) + ") and resampling it", a.json);
        const auto face = sim::make_resampled_face(model, a.seed);
        progress("corresponding " + std::to_string(face.scan.mesh.V.rows()) + " scan vertices", a.json);
        const auto t0 = std::chrono::steady_clock::now();
        const auto result = processing::correspond(face.scan.mesh, face.landmarks, options);
        const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const processing::SurfaceQuery truth(face.truth.V, face.truth.F);
        std::vector<double> err;
        for (Eigen::Index v = 0; v < result.mesh.V.rows(); ++v) err.push_back(truth.closest_point(result.mesh.V.row(v).transpose())->t);
        const DistanceStats surface = summarise(err);
        if (!a.out.empty()) write_ply(a.out, result.mesh);
        if (a.json) {
            auto j = report_json(result, seconds);
            j["scan_vertices"] = face.scan.mesh.V.rows();
            j["surface_error_mm"] = {{"mean", surface.mean}, {"max", surface.max}, {"p95", surface.p95}};
            std::cout << j.dump() << std::endl;
        } else {
            std::printf("demo face (seed %llu): scan of %ld vertices, %ld triangles\n", static_cast<unsigned long long>(a.seed),
                        static_cast<long>(face.scan.mesh.V.rows()), static_cast<long>(face.scan.mesh.F.rows()));
            print_table(result);
            std::printf("surface error of the final vertices: mean %.4f mm, p95 %.4f mm, max %.4f mm\n", surface.mean,
                        surface.p95, surface.max);
            std::printf("correspondence took %.1f ms\n", seconds * 1000.0);
        }
        return;
    }
    if (a.scan.empty() || a.landmarks.empty() || a.out.empty())
        throw_error(ErrorCode::kInvalidArgument, "correspond needs --scan, --landmarks and --out (or --demo)");
    const Mesh scan = read_mesh(a.scan);
    const auto landmarks = processing::read_landmarks(a.landmarks);
    std::optional<Mesh> neutral;
    if (*refine != processing::RefineMethod::kNone) {
        neutral = read_mesh(a.neutral);
        if (neutral->V.rows() != processing::kTableOne[4].vertices || a.levels != 4)
            throw_error(ErrorCode::kInvalidArgument, "--neutral must be a corresponded neutral of " + std::to_string(processing::kTableOne[4].vertices) +
                                                         " vertices (the output of correspond on the neutral scan) and --levels 4; " +
                                                         a.neutral + " has " + std::to_string(neutral->V.rows()));
    }
    const auto t0 = std::chrono::steady_clock::now();
    const processing::SurfaceQuery query(scan.V, scan.F);
    auto result = processing::correspond(query, landmarks, options);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::optional<processing::NonrigidResult> refined;
    std::optional<processing::PhotometricResult> photometric;
    if (nicp) {
        refined = processing::refine_nonrigid(neutral->V, neutral->F, result, query);
        result.mesh.V = refined->V;
        result.fallback = refined->kept;
    }
    if (flow) {
        const Mesh neutral_raw = read_mesh(a.neutral_scan);
        const ColourImage colour = read_png(a.colour), neutral_colour = read_png(a.neutral_colour);
        photometric = processing::refine_photometric(neutral->V, neutral->F, {&neutral_raw, &neutral_colour}, result, {&scan, &colour});
        result.mesh.V = photometric->V;
    }
    write_ply(a.out, result.mesh);
    if (a.json) {
        auto j = report_json(result, seconds);
        j["refine"] = {{"method", method}};
        if (refined)
            j["refine"].update({{"data_mm", to_json(refined->data_mm)},
                                {"landmark_mm", to_json(refined->landmark_mm)},
                                {"moved_mm", to_json(refined->moved_mm)},
                                {"kept_vertices", refined->kept_count},
                                {"seconds", refined->total_ms / 1000.0}});
        if (photometric)
            j["refine"]["flow"] = {{"moved_mm", to_json(photometric->moved_mm)},
                                   {"flow_px", to_json(photometric->flow_px)},
                                   {"consistent_share", photometric->consistent_share},
                                   {"kept_vertices", photometric->kept_count},
                                   {"seconds", photometric->total_ms / 1000.0}};
        std::cout << j.dump() << std::endl;
    } else {
        print_table(result);
        if (refined)
            std::printf("refined (%s): moved %.3f mean / %.3f max mm, point-to-plane residual %.3f mm, %d vertices kept (holes), %.0f ms\n",
                        method.c_str(), refined->moved_mm.mean, refined->moved_mm.max, refined->data_mm.mean, refined->kept_count,
                        refined->total_ms);
        if (photometric)
            std::printf("refined (flow): moved %.3f mean / %.3f max mm, %.0f %% of the vertices with a consistent flow, %d kept, %.0f ms\n",
                        photometric->moved_mm.mean, photometric->moved_mm.max, 100.0 * photometric->consistent_share, photometric->kept_count,
                        photometric->total_ms);
        std::printf("wrote %s (%.1f ms)\n", a.out.c_str(), seconds * 1000.0);
    }
}

}  // namespace

namespace {
void add_correspond_command(CLI::App& app, int& exit_status) {
    auto args = std::make_shared<CorrespondArgs>();
    auto* cmd = app.add_subcommand("correspond", "Put a raw scan into the station's 9,648-vertex correspondence "
                                                 "(48 landmarks -> base mesh -> 2 linear + 2 Loop subdivisions with projection)");
    cmd->add_option("--scan", args->scan, "raw scan mesh (.ply or .obj), millimetres");
    cmd->add_option("--landmarks", args->landmarks, "landmark file: {\"units\":\"mm\",\"landmarks\":[{\"name\":..,\"position\":[x,y,z]}]}");
    cmd->add_option("--out", args->out, "output mesh (.ply); with --demo optional");
    cmd->add_option("--levels", args->levels, "subdivision levels after the base mesh (0-4)")->capture_default_str();
    cmd->add_option("--refine", args->refine, "refine an expression against its neutral: none, nicp (non-rigid ICP), flow (optical flow between the colour images) or both (nicp, then flow); default nicp with --neutral, none without")
        ->capture_default_str();
    cmd->add_option("--neutral", args->neutral, "with --refine: the subject's corresponded neutral (.ply from correspond)");
    cmd->add_option("--colour", args->colour, "with --refine flow|both: the scan's registered colour image (.png; the scan's uv index it)");
    cmd->add_option("--neutral-scan", args->neutral_scan, "with --refine flow|both: the neutral's raw scan (.ply with uv)");
    cmd->add_option("--neutral-colour", args->neutral_colour, "with --refine flow|both: the neutral's colour image (.png)");
    cmd->add_flag("--demo", args->demo, "no input: make a face from the model, resample it like a scan, correspond it");
    cmd->add_option("--seed", args->seed, "random identity for --demo")->capture_default_str();
    on_run(*cmd, args->json, "print one JSON object with the figures", exit_status, [args] { run(*args); });
}
const bool kRegistered = register_command(add_correspond_command);
}  // namespace

}  // namespace facestation::ui
