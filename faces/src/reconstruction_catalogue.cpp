// Catalogue glue of the photo-to-3D reconstruction (reconstruction_catalogue.h).
#include "facestation/faces/reconstruction_catalogue.h"

#include <algorithm>
#include <map>
#include <nlohmann/json.hpp>

#include "facestation/core/error.h"
#include "facestation/core/image_io.h"
#include "facestation/core/pose.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/scan_mesh.h"
#include "facestation/storage/capture_files.h"

namespace facestation::faces {

CatalogueTrainingSet training_set_from_catalogue(const storage::Catalogue& catalogue, const std::vector<storage::Subject>& subjects,
                                                 const std::function<void(const std::string&)>& progress) {
    CatalogueTrainingSet out;
    for (const auto& s : subjects) {
        std::map<std::string, storage::Capture> newest;
        for (const auto& c : catalogue.records().subject_captures(s.id)) {
            if (c.verdict != storage::CaptureVerdict::kAccepted) continue;
            const auto levels = catalogue.records().mesh_levels(c.id);
            if (std::find(levels.begin(), levels.end(), 4) == levels.end()) continue;
            if (!storage::has_capture_file(c, FileRole::kRange) || !storage::has_capture_file(c, FileRole::kColour)) continue;
            auto it = newest.find(c.pose);
            if (it == newest.end() || it->second.id < c.id) newest[c.pose] = c;
        }
        if (newest.empty())
            throw_error(ErrorCode::kNotFound, "subject " + s.pseudonym + " has no accepted capture with a corresponded mesh and its scan: process it first");
        if (progress) progress("reading " + s.pseudonym + " (" + std::to_string(newest.size()) + " poses)");
        for (const auto& [pose, c] : newest) {
            const ColourImage colour = storage::read_capture_colour_image(catalogue, c);
            auto mesh = catalogue.records().mesh(c.id, 4);
            processing::TrainingFace face;
            face.subject = s.pseudonym;
            face.pose = pose;
            face.V = mesh->V;
            face.photo = colour;
            // The uv stored with the mesh give its pixels; a mesh corresponded before they were kept
            // takes them from its raw scan.
            face.pixels = mesh->uv.rows() == mesh->V.rows()
                              ? processing::uv_pixels(mesh->uv, colour.width, colour.height)
                              : processing::registered_pixels(processing::mesh_from_range_image(storage::read_capture_range_image(catalogue, c), &colour).mesh,
                                                              face.V, colour.width, colour.height);
            const auto sets = catalogue.records().landmarks(c.id);
            if (!sets.empty() && sets.back().positions.rows() == processing::BaseFace::kLandmarkCount) face.landmarks = sets.back().positions;
            if (out.F.rows() == 0) out.F = mesh->F;
            out.faces.push_back(std::move(face));
        }
        out.subjects.push_back(s.id);
    }
    return out;
}

StoredReconstructionModel load_reconstruction_model(const storage::Catalogue& catalogue, const std::string& name) {
    std::optional<storage::ModelInfo> best;
    for (const auto& m : catalogue.records().models())
        if (m.purpose == kReconstructionPurpose && (name.empty() || m.name == name) && (!best || best->id < m.id)) best = m;
    if (!best)
        throw_error(ErrorCode::kNotFound, name.empty() ? std::string("no reconstruction model in the catalogue: train one with `facestation model train`")
                                                       : "no reconstruction model named \"" + name + "\" (see `facestation model list`)");
    if (best->format_version != processing::ReconstructionModel::kFormatVersion)
        throw_error(ErrorCode::kCorrupt, "model \"" + best->name + "\" has format version " + std::to_string(best->format_version) +
                                             "; retrain it with this build");
    // Erasure marks the models trained on the erased subject stale: their mean and modes carry that face.
    if (best->stale)
        throw_error(ErrorCode::kUnsupported, "model \"" + best->name +
                                                 "\" is stale (a subject it was trained on was erased); retrain it with `facestation model train`");
    return {*best, processing::deserialise_model(catalogue.records().model_blob(best->id))};
}

storage::Subject store_reconstructed_subject(storage::Catalogue& catalogue, const processing::Reconstruction& r,
                                             const processing::ReconstructionModel& model, const std::string& photo_png,
                                             const processing::Landmarks2D& landmarks, const std::string& provenance_json) {
    storage::SubjectId id;
    catalogue.write_batch([&] {
        id = catalogue.registry().add_subject(storage::NewSubject({}, std::nullopt, storage::SubjectKind::kReconstructed, provenance_json));
        const auto session = catalogue.records().open_session({id, "reconstruction", "facestation reconstruct", storage::SessionMode::kOperator, std::nullopt});
        storage::NewCapture c;
        c.session = session;
        c.pose = std::string(kNeutralPoseName);
        c.settings_json = nlohmann::json{{"method", processing::method_name(r.method)}, {"pinhole", r.pinhole}}.dump();
        c.quality["residual_px"] = r.residual_px;
        c.verdict = storage::CaptureVerdict::kAccepted;
        c.verdict_reason = "reconstructed from a photo";
        c.files = {{"photo", "png", photo_png},
                   {"colour", "png", encode_png(r.texture)},
                   {"landmarks_2d", "json", processing::format_landmarks_2d(landmarks)}};
        const auto capture = catalogue.records().add_capture(c);
        // The landmark set: the 48 base landmarks on the reconstructed mesh (mm), which is what the paper
        // has an operator place on a reconstruction; the photo's pixel positions are the landmarks_2d file.
        storage::LandmarkSet set;
        set.capture = capture;
        set.source = landmarks.source == "manual" ? storage::LandmarkSource::kManual
                     : landmarks.source == "auto" ? storage::LandmarkSource::kAuto
                                                  : storage::LandmarkSource::kSimulated;
        set.author = "reconstruction (" + processing::method_name(r.method) + ") from 2D landmarks: " + landmarks.source;
        set.positions.resize(processing::BaseFace::kLandmarkCount, 3);
        for (const auto& l : processing::base_face().landmarks) set.names.push_back(l.name);
        for (int l = 0; l < processing::BaseFace::kLandmarkCount; ++l) set.positions.row(l) = r.mesh.V.row(model.landmark_vertices[static_cast<std::size_t>(l)]);
        catalogue.records().add_landmarks(set);
        catalogue.records().put_mesh(capture, 4, r.mesh);
        catalogue.records().set_session_state(session, storage::SessionState::kCompleted);
    });
    return catalogue.registry().subject(id);
}

}  // namespace facestation::faces
