// Speech in the viewer: a subject says typed text (English or Portuguese), the .glb and WAV kept for
// the viewer until the subject's next speech.
#include "facestation/faces/face_export.h"
#include "facestation/faces/speech_face.h"
#include "facestation/processing/speech.h"
// Last (server_state.h): it includes httplib.
#include "server_state.h"

namespace facestation::server {

void StationServer::Impl::speech_routes() {
    // Speech in the viewer (`facestation speak` in the browser): the subject says the typed text; the
    // .glb and its WAV are kept until the next speech of that subject. The audit records the length of
    // the text, not the words (they may be personal).
    post(R"(/api/subjects/(\d+)/speak)", [this](const httplib::Request& req, httplib::Response& res) {
        const auto [c, body] = operator_post(req);
        auto cat = catalogue(c);
        const auto s = cat.registry().subject(storage::SubjectId(id_at(req, 1)));
        faces::SpeechRequest r;
        r.subject = std::to_string(s.id.value);
        r.text = body.at("text").get<std::string>();
        r.lang = body.value("lang", std::string("en"));
        if (r.text.size() > 2000) fail(400, "bad_request", "the text is too long (2,000 characters at most)");
        const faces::PreparedSpeech prepared = faces::prepare_speech(cat, r);
        Speech spoken{faces::encode_face_glb(prepared.face, prepared.animation),
                      processing::wav_bytes(prepared.speech.sample_rate, prepared.speech.samples)};
        {
            std::lock_guard lock(cache_mutex);
            speeches[s.id.value] = std::move(spoken);
        }
        audit(c, "operator.speak", "subject", s.id.value, {{"characters", r.text.size()}, {"lang", r.lang}});
        const std::string base = "/api/subjects/" + std::to_string(s.id.value) + "/speech";
        send_json(res, {{"glb", base + ".glb"},
                        {"wav", base + ".wav"},
                        {"duration_s", prepared.speech.duration_s()},
                        {"frames", prepared.timeline.weights.rows()},
                        {"poses", prepared.animation.basis.names.size()}});
    });
    get(R"(/api/subjects/(\d+)/speech\.(glb|wav))", [this](const httplib::Request& req, httplib::Response& res) {
        (void)require_operator(req);
        const std::int64_t id = id_at(req, 1);
        std::lock_guard lock(cache_mutex);
        const auto it = speeches.find(id);
        if (it == speeches.end()) fail(404, "not_found", "no speech for this subject yet: POST its /speak first");
        res.set_header("Cache-Control", "no-store");
        if (req.matches[2] == "glb") res.set_content(it->second.glb, "model/gltf-binary");
        else res.set_content(it->second.wav, "audio/wav");
    });
}

}  // namespace facestation::server
