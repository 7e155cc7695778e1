// The station as the console sees it: its status, its place in a fleet, and the live session the
// console starts and steers (accept anyway, retake, skip, abort).
#include "facestation/core/error.h"
#include "facestation/fleet/central_fetch.h"
#include "facestation/fleet/fleet_sync.h"
// Last (server_state.h): it includes httplib.
#include "server_state.h"

namespace facestation::server {

namespace {

json fleet_json(const StationServer::Impl& server) {
    json j{{"joined", false}};
    try {
        const auto s = fleet::fleet_status(server.options.data_dir);
        const auto opt = [](const std::optional<std::int64_t>& v) { return v ? json(*v) : json(nullptr); };
        j = {{"joined", s.joined},
             {"backlog", {{"subjects", s.backlog_subjects}, {"bytes", s.backlog_bytes}, {"erasures", s.backlog_tombstones}, {"audit_rows", s.backlog_audit_rows}}},
             {"lag_ms", opt(s.lag_ms)},
             {"last_success_ms", opt(s.last_success_ms)},
             {"last_error", s.last_error},
             {"last_error_ms", opt(s.last_error_ms)}};
        if (s.joined)
            j.update({{"station", s.config.station},
                      {"central", fleet::url_without_credentials(s.config.central)},
                      {"store", fleet::url_without_credentials(s.config.store)},
                      {"bucket", s.config.bucket}});
    } catch (const Error& e) {
        j["error"] = e.what();  // a broken fleet.json or catalogue shows here, the station goes on
    }
    const auto b = server.live.fleet_sync_state();
    j["background"] = {{"running", b.running},
                       {"enabled", server.options.fleet_sync},
                       {"in_pass", b.in_pass},
                       {"passes", b.passes},
                       {"failures", b.failures},
                       {"consecutive_failures", b.consecutive_failures},
                       {"subjects_sent", b.subjects_sent},
                       {"next_retry_ms", b.next_retry_ms ? json(b.next_retry_ms) : json(nullptr)},
                       {"last_error", b.last_error}};
    return j;
}

}  // namespace

void StationServer::Impl::station_routes() {
    get("/api/status", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_operator(req);
        (void)c;
        json j{{"station", "station-1"}, {"kiosk", options.kiosk}, {"sim", options.sim}, {"live", live.status()},
               {"preview_frames", preview.frames()}, {"last_event", hub.last_seq()}, {"kiosk_sessions", sessions.kiosk_sessions()},
               {"login", {{"keys", account_limit.keys() + address_limit.keys()}, {"peak_checks", hashing.peak()}}}};
        send_json(res, j);
    });
    // The fleet: joined or not, where to (URLs without credentials, never a secret), the
    // backlog, the lag, the last error and the last success, and the background uploader's state.
    get("/api/fleet", [this](const httplib::Request& req, httplib::Response& res) {
        (void)require_operator(req);
        send_json(res, fleet_json(*this));
    });
    post("/api/live/start", [this](const httplib::Request& req, httplib::Response& res) {
        const auto [c, body] = operator_post(req);
        auto cat = catalogue(c);
        storage::SubjectId id;
        if (body.contains("subject")) id = cat.registry().subject(storage::SubjectId(body.at("subject").get<std::int64_t>())).id;
        else id = cat.registry().add_subject({});
        // mode "kiosk": the kiosk's workflow (session mode kiosk, unsure automatic landmarks left for the
        // editor, nobody asked to click during the enrolment), started and watched from the console.
        const std::string mode = body.value("mode", std::string("operator"));
        if (mode != "operator" && mode != "kiosk") fail(400, "bad_request", "the parameter mode must be operator or kiosk, not \"" + mode.substr(0, 24) + "\"");
        const std::uint64_t from = hub.last_seq();
        live.start(id.value, mode == "kiosk", c.session.operator_name, {"capture", "research"});
        audit(c, "operator.live_start", "subject", id.value, {{"mode", mode}});
        send_json(res, {{"subject", id.value}, {"events_after", from}, {"mode", mode}});
    });
    post("/api/live/decision", [this](const httplib::Request& req, httplib::Response& res) {
        const auto [c, body] = operator_post(req);
        const std::string d = body.at("decision").get<std::string>();
        LiveDecision decision;
        if (d == "accept_anyway") decision = LiveDecision::kAcceptAnyway;
        else if (d == "retake") decision = LiveDecision::kRetake;
        else if (d == "skip") decision = LiveDecision::kSkip;
        else if (d == "abort") decision = LiveDecision::kAbort;
        else fail(400, "bad_request", "decision must be accept_anyway, retake, skip or abort");
        live.decide(decision);
        audit(c, "operator.decision", "subject", live.subject(), {{"decision", d}});
        send_json(res, {{"ok", true}});
    });
}

}  // namespace facestation::server
