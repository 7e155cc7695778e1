// The kiosk's own routes (/api/kiosk/...): its session (kept across reloads and tabs), consent, which
// binds the session to a new subject and starts the enrolment, the enrolment's state, and the end.
#include <filesystem>
#include <fstream>
#include <sstream>

#include "facestation/capture/processing_jobs.h"
#include "facestation/capture/station.h"
#include "facestation/core/error.h"
// Last (server_state.h): it includes httplib.
#include "server_state.h"

namespace facestation::server {

namespace {

std::string read_text_file(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw_error(ErrorCode::kNotFound, "cannot read " + path.string());
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

json consent_texts(const ServerOptions& options) {
    const auto file = options.consent_file.empty() ? options.web_root / "kiosk" / "consent.json" : options.consent_file;
    try {
        return json::parse(read_text_file(file));
    } catch (const json::parse_error&) {
        throw_error(ErrorCode::kCorrupt, file.string() + ": not JSON");
    }
}

}  // namespace

void StationServer::Impl::kiosk_routes() {
    // The kiosk screen opens (or reloads, or opens in a second tab): the browser's kiosk session is
    // kept when it has one (before consent, or while its person's enrolment runs: the page then
    // reattaches to it); otherwise a new one starts. "busy" says another enrolment runs (the page
    // asks the person to wait for the operator); "operator" names the operator whose console session
    // the same browser holds (it stays logged in: the cookies are separate).
    post("/api/kiosk/start", [this](const httplib::Request& req, httplib::Response& res) {
        if (!options.kiosk) fail(403, "forbidden", "this station is not in kiosk mode (serve --kiosk)");
        (void)body_json(req);
        std::string token = cookie_value(req, kKioskCookie);
        auto s = sessions.find(token);
        const bool attach = s && s->kind == SessionKind::kKiosk && s->subject != 0 && kiosk_may_watch(*s);
        // After the captures, while the person's face is being built (or is ready, not yet shown): the
        // finale, reattached.
        std::string after_capture;
        if (s && s->kind == SessionKind::kKiosk && s->subject != 0 && !attach) {
            const Caller kc{*s, token};
            auto cat = catalogue(kc);
            for (const auto& j : cat.job_queue().jobs()) {
                if (!j.subject || j.subject->value != s->subject || j.kind != capture::kProcessSubjectJob) continue;
                if (j.state == storage::JobState::kQueued || j.state == storage::JobState::kRunning) after_capture = "building";
                else if (j.state == storage::JobState::kDone && after_capture.empty() && !cat.records().displacements(storage::SubjectId(s->subject)).empty())
                    after_capture = "processed";
            }
        }
        const bool keep = s && s->kind == SessionKind::kKiosk && (s->subject == 0 || attach || !after_capture.empty());
        if (!keep) {
            if (s) sessions.remove(token);
            token = sessions.create({SessionKind::kKiosk, "", 0, "", {}});
            s = sessions.find(token);
            hub.wake_readers();  // the streams of the session replaced end
        }
        json poses = json::array();
        for (const auto& pose : capture::EnrolmentPlan{}.poses) {
            const auto p = capture::prompt_for(pose);
            poses.push_back({{"pose", pose}, {"en", p.english}, {"pt", p.portuguese}});
        }
        json out{{"csrf", s->csrf}, {"consent", consent_texts(options)}, {"poses", poses}, {"busy", live.running() && !attach}, {"enrolment", nullptr}};
        if (attach) {
            const std::uint64_t from = hub.last_seq();
            json status = live.status();
            status.erase("faults");
            out["enrolment"] = {{"subject", s->subject}, {"events_after", from}, {"live", status}};
        } else if (!after_capture.empty()) {
            out["enrolment"] = {{"subject", s->subject}, {"events_after", hub.last_seq()}, {"finale", after_capture}};
        }
        const auto op = sessions.peek(cookie_value(req, kCookie));
        out["operator"] = op && op->kind == SessionKind::kOperator ? json(op->operator_name) : json(nullptr);
        if (!keep) res.set_header("Set-Cookie", cookie(kKioskCookie, token));
        send_json(res, out);
    });
    post("/api/kiosk/consent", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_kiosk(req);
        require_csrf(req, c);
        const json body = body_json(req);
        // A second tab agreeing to the enrolment the first started: the same enrolment, reattached.
        if (c.session.subject != 0) {
            if (!kiosk_may_watch(c.session)) fail(409, "conflict", "this kiosk session's enrolment has ended: start again");
            auto cat = catalogue(c);
            send_json(res, {{"subject", c.session.subject}, {"pseudonym", cat.registry().subject(storage::SubjectId(c.session.subject)).pseudonym},
                            {"events_after", hub.last_seq()}, {"attached", true}});
            return;
        }
        if (!body.value("accepted", false)) fail(400, "bad_request", "consent was not given: nothing is captured");
        if (live.running()) fail(409, "busy", "the station is busy with another enrolment: please wait for the operator");
        auto cat = catalogue(c);
        const auto id = cat.registry().add_subject({});
        const std::uint64_t from = hub.last_seq();
        sessions.bind_subject(c.token, id.value);
        live.start(id.value, true, "kiosk", {"capture", "research"});
        send_json(res, {{"subject", id.value}, {"pseudonym", cat.registry().subject(id).pseudonym}, {"events_after", from}});
    });
    get("/api/kiosk/enrolment", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_kiosk(req);
        if (c.session.subject == 0) fail(404, "not_found", "no enrolment yet: give consent first");
        json j{{"subject", c.session.subject}};
        if (live.subject() == c.session.subject) j["live"] = live.status();
        j["live"].erase("faults");
        send_json(res, j);
    });
    // The kiosk's person is done (an end screen timed out, or they left): the session ends, and the
    // next person starts a new one.
    post("/api/kiosk/end", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_kiosk(req);
        require_csrf(req, c);
        sessions.remove(c.token);
        hub.wake_readers();
        res.set_header("Set-Cookie", cookie(kKioskCookie, "", true));
        send_json(res, {{"ok", true}});
    });
}

}  // namespace facestation::server
