// `facestation reconstruct`: a 3D face from one frontal photo and its 2D landmarks (a file, or found
// automatically with dlib: --landmarks auto), with a reconstruction model from the catalogue
// (processing/reconstruction.h). Writes the textured mesh and a summary into --out; --new-subject also
// stores it as a catalogue subject of kind "reconstructed" that transfer and export take like any other.
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>

#include "facestation/faces/catalogue_faces.h"
#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"
#include "facestation/core/file_read.h"
#include "facestation/core/image_io.h"
#include "facestation/core/mesh_io.h"
#include "facestation/core/stats.h"
#include "facestation/processing/face_landmarks_2d.h"
#include "facestation/processing/rigid_alignment.h"
#include "facestation/storage/sha256.h"
#include "facestation/ui/cli_support.h"
#include "facestation/faces/reconstruction_catalogue.h"

namespace facestation::ui {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct ReconstructArgs {
    std::string photo, landmarks, method = "landmark-fit", model, out, data, truth;
    bool new_subject = false, json = false, orthographic = false;
    double focal_px = 0.0;
};

std::string read_file_bytes(const fs::path& p, const std::string& what) {
    return read_whole_file(p, p.string() + ": no such " + what);
}

void run(const ReconstructArgs& a) {
    const auto method = processing::parse_method(a.method);
    if (!method) throw_error(ErrorCode::kInvalidArgument, "unknown --method \"" + a.method + "\" (texture-pca or landmark-fit)");
    const std::string png = read_file_bytes(a.photo, "photo");
    const ColourImage photo = decode_png(png, a.photo);
    processing::Landmarks2D landmarks;
    json faces_found;  // with --landmarks auto: how many faces the photo shows, and which one is used
    if (a.landmarks == "auto") {
        progress("finding the face and its 68 points (dlib)", a.json);
        const auto detected = processing::detect_landmarks_2d(photo);
        landmarks = detected.landmarks;
        const Eigen::RowVector2d centre = detected.points68.colwise().mean();
        faces_found = {{"count", detected.faces_found}, {"used_centre_px", {std::lround(centre.x()), std::lround(centre.y())}},
                       {"used_box_width_px", std::lround(detected.box_width_px)}};
        // A group photo would otherwise become one person's face without a word.
        if (detected.faces_found > 1)
            std::cerr << "facestation: warning: " << a.photo << " shows " << detected.faces_found << " faces; reconstructing the largest ("
                      << std::lround(detected.box_width_px) << " px wide, centred at x " << std::lround(centre.x()) << ", y "
                      << std::lround(centre.y()) << "); crop the photo to choose another" << std::endl;
    } else {
        landmarks = processing::read_landmarks_2d(a.landmarks);
    }
    const fs::path data = data_dir_or_default(a.data);
    const auto stored = [&] {
        const auto c = faces::open_catalogue_read_only(data);
        return faces::load_reconstruction_model(c, a.model);
    }();
    processing::ReconstructionOptions o;
    o.method = *method;
    o.orthographic_only = a.orthographic;
    if (a.focal_px > 0) o.camera = processing::PinholeCamera{photo.width, photo.height, a.focal_px, 0.5 * photo.width - 0.5, 0.5 * photo.height - 0.5};
    progress("reconstructing with " + a.method + " and model \"" + stored.info.name + "\"", a.json);
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = processing::reconstruct_face(stored.model, photo, landmarks, o);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    json result{{"method", a.method},
                {"model", stored.info.name},
                {"residual_px", r.residual_px},
                {"coefficients", r.coefficients.size()},
                {"landmarks", r.landmarks_used},
                {"visible_vertices", r.visible_vertices},
                {"camera", r.pinhole ? "pinhole" : "orthographic"},
                {"seconds", seconds}};
    if (!a.truth.empty()) {
        // Simulated input: the true neutral geometry in correspondence, compared after rigid alignment.
        const Mesh truth = read_mesh(a.truth);
        if (truth.V.rows() != r.mesh.V.rows())
            throw_error(ErrorCode::kInvalidArgument, a.truth + ": " + std::to_string(truth.V.rows()) + " vertices, the reconstruction has " +
                                                         std::to_string(r.mesh.V.rows()));
        const Eigen::Isometry3d T = processing::rigid_fit(r.mesh.V, truth.V);
        const Positions aligned = processing::transformed(T, r.mesh.V);
        const Eigen::VectorXd e = (aligned - truth.V).rowwise().norm();
        result["error_mm"] = to_json(summarise(std::vector<double>(e.data(), e.data() + e.size())));
    }
    const fs::path out(a.out);
    fs::create_directories(out);
    write_ply(out / "face.ply", r.mesh);
    write_png(out / "texture.png", r.texture);
    write_file_atomically(out / "landmarks_2d.json", processing::format_landmarks_2d(landmarks));
    if (a.new_subject) {
        storage::Catalogue c(data);
        const json provenance{{"photo_sha256", storage::sha256_hex(png)},
                              {"method", a.method},
                              {"model", stored.info.name},
                              {"model_id", stored.info.id.value},
                              {"residual_px", r.residual_px},
                              {"landmarks_source", landmarks.source},
                              {"landmarks", r.landmarks_used},
                              {"coefficients", r.coefficients.size()}};
        const auto subject = faces::store_reconstructed_subject(c, r, stored.model, png, landmarks, provenance.dump());
        result["subject"] = subject.pseudonym;
    }
    if (!faces_found.is_null()) result["faces_found"] = faces_found;
    result["out"] = out.string();
    write_file_atomically(out / "reconstruction.json", result.dump(1) + "\n");
    if (a.json) std::cout << result.dump() << std::endl;
    else
        std::cout << "reconstructed " << a.photo << " (" << a.method << ", residual " << r.residual_px << " px) into " << out.string()
                  << (result.contains("subject") ? " as subject " + result["subject"].get<std::string>() : std::string()) << std::endl;
}

void add_reconstruct_command(CLI::App& app, int& exit_status) {
    auto a = std::make_shared<ReconstructArgs>();
    auto* cmd = app.add_subcommand("reconstruct", "A 3D face from one frontal photo and its 2D landmarks");
    cmd->add_option("--photo", a->photo, "frontal photo (PNG or JPEG)")->required();
    cmd->add_option("--landmarks", a->landmarks, "2D landmark file (JSON, pixel positions), or 'auto' for dlib's detector")->required();
    cmd->add_option("--method", a->method, "texture-pca (the paper's) or landmark-fit")->capture_default_str();
    cmd->add_option("--model", a->model, "reconstruction model name (default: the newest)");
    cmd->add_flag("--new-subject", a->new_subject, "store the result as a catalogue subject of kind reconstructed");
    cmd->add_option("--out", a->out, "output folder: face.ply, texture.png, landmarks_2d.json, reconstruction.json")->required();
    cmd->add_option("--truth", a->truth, "the true neutral mesh in correspondence (simulated input): adds error_mm");
    cmd->add_option("--focal-px", a->focal_px, "the photo camera's focal length in pixels (default: the model's camera when the size matches)");
    cmd->add_flag("--orthographic", a->orthographic, "fit a scaled orthographic camera only");
    add_data_option(*cmd, a->data);
    on_run(*cmd, a->json, "one JSON object: method, residual_px, coefficients, seconds (and error_mm with --truth)", exit_status, [a] { run(*a); });
}
const bool kRegistered = register_command(add_reconstruct_command);

}  // namespace
}  // namespace facestation::ui
