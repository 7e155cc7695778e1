// A subject's face and what leaves the station: the exporter's .glb (optionally with another subject's
// poses transferred onto it, or caricatured), the export of everything held on the subject, erasure.
#include <filesystem>

#include "facestation/faces/catalogue_faces.h"
#include "facestation/faces/face_edits.h"
#include "facestation/faces/face_export.h"
#include "facestation/storage/subject_archive.h"
// Last (server_state.h): it includes httplib.
#include "server_state.h"

namespace facestation::server {

namespace {

// The exporter's file (the demo's face.glb, `facestation export`): morph target per pose, texture,
// every pose in turn. With `transfer_from`, the poses are another subject's transferred onto this
// one's neutral (`facestation transfer`); with caricature != 1, the neutral is exaggerated away from
// the average of every processed subject (`facestation caricature`), the poses kept.
std::string subject_glb(const storage::Catalogue& cat, const storage::Subject& s, std::int64_t transfer_from, double caricature) {
    faces::Face face = transfer_from ? faces::load_neutral(cat, s.pseudonym, true) : faces::load_face(cat, s, true);
    if (transfer_from) face = faces::transferred(faces::load_face(cat, cat.registry().subject(storage::SubjectId(transfer_from)), false).basis, std::move(face));
    if (caricature != 1.0) {
        if (faces::processed_subjects(cat).size() < 2) fail(409, "conflict", "a caricature needs at least two processed subjects for the average face");
        face = faces::caricatured(std::move(face), faces::average_neutral(cat), caricature);
    }
    return faces::encode_face_glb(face, faces::default_animation(face));
}

// The subject of the path, once the operator has typed its pseudonym in the body's "confirm" (what
// leaves the station or is erased is never one click away).
storage::Subject confirmed_subject(const storage::Catalogue& cat, const httplib::Request& req, const json& body, const std::string& action) {
    auto s = cat.registry().subject(storage::SubjectId(id_at(req, 1)));
    if (body.value("confirm", std::string()) != s.pseudonym)
        fail(400, "confirmation", "type the subject's pseudonym " + s.pseudonym + " to confirm the " + action);
    return s;
}

}  // namespace

void StationServer::Impl::face_routes() {
    get(R"(/api/subjects/(\d+)/face\.glb)", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_session(req);
        const std::int64_t id = id_at(req, 1);
        require_subject_access(c, id);
        auto cat = catalogue(c);
        const auto s = cat.registry().subject(storage::SubjectId(id));
        const std::int64_t from = req.has_param("transfer_from") ? std::stoll(req.get_param_value("transfer_from")) : 0;
        const double k = req.has_param("caricature") ? std::stod(req.get_param_value("caricature")) : 1.0;
        if ((from || k != 1.0) && !c.is_operator()) fail(403, "forbidden", "operators only");
        if (!(k >= 0.0 && k <= 3.0)) fail(400, "bad_request", "caricature must be in [0, 3]");
        res.set_header("Cache-Control", "no-store");
        res.set_content(subject_glb(cat, s, from, k), "model/gltf-binary");
    });
    post(R"(/api/subjects/(\d+)/export)", [this](const httplib::Request& req, httplib::Response& res) {
        const auto [c, body] = operator_post(req);
        auto cat = catalogue(c);
        const auto s = confirmed_subject(cat, req, body, "export");
        const auto folder = options.data_dir / "exports" / (s.pseudonym + "-" + std::to_string(storage::now_ms()));
        (void)storage::export_subject(cat, s.id, folder);
        audit(c, "operator.export", "subject", s.id.value);
        json files = json::array();
        for (const auto& e : std::filesystem::recursive_directory_iterator(folder))
            if (e.is_regular_file()) files.push_back(std::filesystem::relative(e.path(), folder).string());
        send_json(res, {{"folder", folder.string()}, {"files", files}});
    });
    post(R"(/api/subjects/(\d+)/erase)", [this](const httplib::Request& req, httplib::Response& res) {
        const auto [c, body] = operator_post(req);
        auto cat = catalogue(c);
        const auto s = confirmed_subject(cat, req, body, "erasure");
        if (live.running() && live.subject() == s.id.value) fail(409, "busy", "the subject is being enrolled: abort first");
        (void)cat.maintenance().erase_subject(s.id);
        {
            std::lock_guard lock(cache_mutex);
            scan_glbs.clear();
            speeches.clear();
        }
        audit(c, "operator.erase", "subject", s.id.value);
        live.wake_fleet_sync();  // the erasure's tombstone goes to the centre
        send_json(res, {{"erased", s.id.value}});
    });
}

}  // namespace facestation::server
