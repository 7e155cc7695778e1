// The catalogue in the console: subjects (search, one subject's captures, consents, sessions, results
// and audit trail), the audit log, the processing queue, and reprocessing a subject.
#include <algorithm>
#include <set>

#include "facestation/capture/processing_jobs.h"
// Last (server_state.h): it includes httplib.
#include "server_state.h"

namespace facestation::server {

namespace {

json subject_json(const storage::Subject& s) {
    return {{"id", s.id.value}, {"pseudonym", s.pseudonym}, {"display_name", s.display_name.value_or("")}, {"created_ms", s.created_ms}};
}

json capture_json(const storage::Capture& c) {
    json files = json::array();
    for (const auto& f : c.files) files.push_back({{"role", f.role}, {"kind", f.kind}, {"size", f.size}});
    return {{"id", c.id.value},       {"session", c.session.value},       {"pose", c.pose},
            {"attempt", c.attempt},   {"verdict", storage::to_string(c.verdict)}, {"reason", c.verdict_reason},
            {"quality", c.quality},   {"captured_ms", c.captured_ms},     {"files", files}};
}

json job_json(const storage::Job& j) {
    return {{"id", j.id.value},
            {"kind", j.kind},
            {"subject", j.subject ? j.subject->value : 0},
            {"state", storage::to_string(j.state)},
            {"attempts", j.attempts},
            {"error", j.last_error},
            {"created_ms", j.created_ms},
            {"updated_ms", j.updated_ms}};
}

}  // namespace

void StationServer::Impl::subject_routes() {
    get("/api/subjects", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_operator(req);
        const std::string q = req.get_param_value("q");
        auto cat = catalogue(c);
        json out = json::array();
        for (const auto& s : cat.registry().subjects()) {
            const std::string name = s.display_name.value_or("");
            if (!q.empty() && s.pseudonym.find(q) == std::string::npos && name.find(q) == std::string::npos &&
                std::to_string(s.id.value) != q)
                continue;
            json j = subject_json(s);
            j["processed"] = !cat.records().displacements(s.id).empty();
            out.push_back(j);
        }
        send_json(res, {{"subjects", out}});
    });
    get(R"(/api/subjects/(\d+))", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_operator(req);
        auto cat = catalogue(c);
        const auto s = cat.registry().subject(storage::SubjectId(id_at(req, 1)));
        json j = subject_json(s);
        j["captures"] = json::array();
        for (const auto& cap : cat.records().subject_captures(s.id)) {
            json cj = capture_json(cap);
            const auto sets = cat.records().landmarks(cap.id);
            cj["landmark_sets"] = sets.size();
            if (!sets.empty()) {
                cj["landmark_source"] = storage::to_string(sets.back().source);
                cj["landmark_review"] = storage::to_string(sets.back().review);
            }
            j["captures"].push_back(cj);
        }
        j["consents"] = json::array();
        for (const auto& k : cat.registry().consents(s.id))
            j["consents"].push_back({{"id", k.id.value}, {"purposes", k.purposes}, {"given_ms", k.given_ms}, {"operator", k.operator_name},
                                     {"withdrawn_ms", k.withdrawn_ms ? *k.withdrawn_ms : 0}});
        j["sessions"] = json::array();
        for (const auto& ss : cat.records().sessions(s.id))
            j["sessions"].push_back({{"id", ss.id.value}, {"mode", storage::to_string(ss.mode)}, {"state", storage::to_string(ss.state)},
                                     {"started_ms", ss.started_ms}, {"operator", ss.operator_name}});
        j["poses"] = json::array();
        std::int64_t newest = 0;
        for (const auto& d : cat.records().displacements(s.id)) {
            j["poses"].push_back(d.pose);
            newest = std::max(newest, d.created_ms);
        }
        j["result_ms"] = newest;
        j["audit"] = json::array();
        std::set<std::int64_t> mine{s.id.value};
        for (const auto& cap : cat.records().subject_captures(s.id)) mine.insert(cap.id.value);
        for (const auto& a : cat.audit().audit_log(2000)) {
            const bool about = (a.target_kind == "subject" && a.target_id == s.id.value) ||
                               (a.target_kind == "capture" && mine.count(a.target_id) && a.target_id != s.id.value);
            if (about)
                j["audit"].push_back({{"time_ms", a.time_ms}, {"actor", a.actor}, {"action", a.action}, {"target", a.target_kind},
                                      {"target_id", a.target_id}, {"detail", a.detail_json}});
        }
        audit(c, "operator.view_subject", "subject", s.id.value);
        send_json(res, j);
    });
    get("/api/audit", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_operator(req);
        auto cat = catalogue(c);
        json out = json::array();
        for (const auto& a : cat.audit().audit_log(200))
            out.push_back({{"id", a.id}, {"time_ms", a.time_ms}, {"actor", a.actor}, {"action", a.action}, {"target", a.target_kind},
                           {"target_id", a.target_id}, {"detail", a.detail_json}});
        send_json(res, {{"audit", out}});
    });
    get("/api/jobs", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_operator(req);
        auto cat = catalogue(c);
        json out = json::array();
        for (const auto& j : cat.job_queue().jobs()) out.push_back(job_json(j));
        send_json(res, {{"jobs", out}});
    });
    post(R"(/api/subjects/(\d+)/reprocess)", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = operator_post(req).caller;
        auto cat = catalogue(c);
        const auto s = cat.registry().subject(storage::SubjectId(id_at(req, 1)));
        const auto job = cat.job_queue().enqueue_job(capture::kProcessSubjectJob, s.id, std::nullopt);
        audit(c, "operator.reprocess", "subject", s.id.value, {{"job", job.value}});
        live.kick_processing();
        send_json(res, {{"job", job.value}});
    });
}

}  // namespace facestation::server
