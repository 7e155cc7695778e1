// Building, storing and loading the artificial viseme set (viseme_set.h).
#include "facestation/faces/viseme_set.h"

#include <algorithm>
#include <nlohmann/json.hpp>

#include "facestation/core/error.h"
#include "facestation/core/pose.h"
#include "facestation/faces/catalogue_faces.h"
#include "facestation/processing/speech.h"
#include "facestation/storage/provenance.h"

namespace facestation::faces {

using nlohmann::json;

StoredVisemeSet build_and_store_viseme_set(storage::Catalogue& catalogue, const std::string& name, const processing::FaceModel& model,
                                           const std::vector<int>& landmark_vertices, int target_vertices,
                                           const std::function<void(const std::string&)>& progress) {
    const auto say = [&](const std::string& m) {
        if (progress) progress(m);
    };
    if (const auto existing = catalogue.registry().find_subject(name); existing && existing->kind != storage::SubjectKind::kArtificial)
        throw_error(ErrorCode::kInvalidArgument, "subject " + name + " exists and is not an artificial viseme set: choose another --name");
    processing::ArtificialHeadOptions ho;
    ho.target_vertices = target_vertices;
    say("decimating the face region to " + std::to_string(target_vertices) + " vertices and making " + std::to_string(ho.recipes.size()) +
        " poses");
    // The landmark vertices are known exactly on the model (the paper's operator clicked them on the
    // FaceGen heads); the decimation keeps them.
    const auto head = processing::build_artificial_head(model, landmark_vertices, ho);
    say("subdividing and projecting every pose");
    StoredVisemeSet out;
    out.set = processing::correspond_artificial_head(head);

    json provenance = {{"method", "ICT face region decimated with OpenMesh (quadric), poses from viseme_recipes.json"},
                       {"head_vertices", out.set.head_vertices},
                       {"head_triangles", out.set.head_triangles},
                       {"poses", out.set.basis.names}};
    catalogue.write_batch([&] {
        auto subject = catalogue.registry().find_subject(name);
        if (!subject) {
            storage::NewSubject s(name, std::nullopt, storage::SubjectKind::kArtificial, provenance.dump());
            subject = catalogue.registry().subject(catalogue.registry().add_subject(s));
        }
        storage::NewSession ns;
        ns.subject = subject->id;
        ns.station = "visemes build";
        ns.operator_name = "facestation";
        const auto session = catalogue.records().open_session(ns);
        storage::NewCapture c;
        c.session = session;
        c.pose = std::string(kNeutralPoseName);
        c.verdict = storage::CaptureVerdict::kAccepted;
        c.verdict_reason = "artificial";
        c.settings_json = provenance.dump();
        const auto capture = catalogue.records().add_capture(c);
        catalogue.records().put_mesh(capture, 4, out.set.neutral);
        catalogue.records().set_session_state(session, storage::SessionState::kCompleted);
        for (std::size_t k = 0; k < out.set.basis.names.size(); ++k) {
            storage::NewDisplacements d;
            d.subject = subject->id;
            d.pose = out.set.basis.names[k];
            d.capture = capture;
            d.provenance = storage::Provenance::kOwn;
            storage::MatrixProvenance provenance;
            provenance.neutral_capture = capture;
            provenance.artificial = true;
            d.provenance_detail = storage::encode_provenance(provenance);
            d.D = out.set.basis.displacements[k].cast<float>();
            catalogue.records().put_displacements(d);
        }
        out.subject = *subject;
    });
    return out;
}

Face load_viseme_set(const storage::Catalogue& catalogue, const std::string& name) {
    const auto subject = catalogue.registry().find_subject(name);
    if (!subject) throw_error(ErrorCode::kNotFound, "no viseme set " + name + " in the catalogue: run `facestation visemes build` first");
    if (subject->kind != storage::SubjectKind::kArtificial)
        throw_error(ErrorCode::kInvalidArgument, "subject " + name + " is not an artificial viseme set");
    auto face = load_face(catalogue, *subject, false);
    for (int v = 1; v < processing::kVisemeCount; ++v)
        if (std::find(face.basis.names.begin(), face.basis.names.end(), processing::viseme_pose(v)) == face.basis.names.end())
            throw_error(ErrorCode::kCorrupt, "viseme set " + name + " lacks " + processing::viseme_pose(v) + ": rebuild it (facestation visemes build)");
    return face;
}

}  // namespace facestation::faces
