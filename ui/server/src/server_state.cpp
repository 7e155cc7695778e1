// The helpers every route shares (server_state.h): JSON errors, cookies, ids in paths, and the
// access rules (sessions, kiosk scoping, CSRF, JSON bodies, the audit log).
#include <charconv>

#include "facestation/core/error.h"
#include "server_state.h"

namespace facestation::server {

namespace {

int status_of(ErrorCode code) {
    switch (code) {
        case ErrorCode::kNotFound: return 404;
        case ErrorCode::kInvalidArgument: return 400;
        case ErrorCode::kBusy: return 409;
        case ErrorCode::kUnsupported: return 501;
        default: return 500;
    }
}

httplib::Server::Handler guarded(RouteHandler h) {
    return [h = std::move(h)](const httplib::Request& req, httplib::Response& res) {
        try {
            h(req, res);
        } catch (const HttpError& e) {
            send_json(res, {{"error", {{"code", e.code}, {"message", e.message}}}}, e.status);
        } catch (const Error& e) {
            send_json(res, {{"error", {{"code", std::string(error_code_name(e.code()))}, {"message", e.what()}}}}, status_of(e.code()));
        } catch (const json::exception& e) {
            send_json(res, {{"error", {{"code", "bad_request"}, {"message", std::string("bad request: ") + e.what()}}}}, 400);
        } catch (const std::exception& e) {
            send_json(res, {{"error", {{"code", "internal"}, {"message", e.what()}}}}, 500);
        }
    };
}

}  // namespace

bool is_loopback(const std::string& address) {
    return address == "localhost" || address == "::1" || address.rfind("127.", 0) == 0;
}

void fail(int status, const std::string& code, const std::string& message) { throw HttpError{status, code, message}; }

void send_json(httplib::Response& res, const json& body, int status) {
    res.status = status;
    res.set_header("Cache-Control", "no-store");
    res.set_content(body.dump(), "application/json");
}

std::string cookie_value(const httplib::Request& req, const std::string& name) {
    const std::string header = req.get_header_value("Cookie");
    std::size_t pos = 0;
    while (pos < header.size()) {
        while (pos < header.size() && (header[pos] == ' ' || header[pos] == ';')) ++pos;
        const auto end = header.find(';', pos);
        const std::string item = header.substr(pos, end == std::string::npos ? std::string::npos : end - pos);
        const auto eq = item.find('=');
        if (eq != std::string::npos && item.substr(0, eq) == name) return item.substr(eq + 1);
        if (end == std::string::npos) break;
        pos = end + 1;
    }
    return {};
}

std::optional<std::int64_t> parse_int(const std::string& text) {
    std::int64_t v = 0;
    if (text.empty() || text[0] == '-') return std::nullopt;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (ec != std::errc() || end != text.data() + text.size()) return std::nullopt;
    return v;
}

std::int64_t id_at(const httplib::Request& req, int k) {
    if (const auto v = parse_int(req.matches[k].str())) return *v;
    const std::string what = req.path.rfind("/api/captures/", 0) == 0 ? "capture id" : req.path.rfind("/api/subjects/", 0) == 0 ? "subject id" : "id";
    fail(400, "bad_request", "the " + what + " in the path (" + req.matches[k].str().substr(0, 24) + ") is not a whole number below 2^63");
}

void StationServer::Impl::get(const std::string& pattern, RouteHandler h) { http.Get(pattern, guarded(std::move(h))); }
void StationServer::Impl::post(const std::string& pattern, RouteHandler h) { http.Post(pattern, guarded(std::move(h))); }

storage::Catalogue StationServer::Impl::catalogue(const Caller& caller) const {
    storage::CatalogueOptions co;
    co.actor = caller.is_operator() ? "operator:" + caller.session.operator_name : "kiosk";
    return storage::Catalogue(options.data_dir, co);
}

Caller StationServer::Impl::require_session(const httplib::Request& req) {
    const std::string token = cookie_value(req, kCookie);
    if (const auto s = sessions.find(token); s && s->kind == SessionKind::kOperator) return {*s, token};
    const std::string kiosk = cookie_value(req, kKioskCookie);
    if (const auto s = sessions.find(kiosk); s && s->kind == SessionKind::kKiosk) return {*s, kiosk};
    fail(401, "unauthenticated", "log in first");
}

Caller StationServer::Impl::require_kiosk(const httplib::Request& req) {
    const std::string token = cookie_value(req, kKioskCookie);
    if (const auto s = sessions.find(token); s && s->kind == SessionKind::kKiosk) return {*s, token};
    fail(401, "unauthenticated", "the kiosk session has ended: start again");
}

Caller StationServer::Impl::require_operator(const httplib::Request& req) {
    Caller c = require_session(req);
    if (!c.is_operator()) fail(403, "forbidden", "operators only");
    return c;
}

void StationServer::Impl::require_subject_access(const Caller& caller, std::int64_t subject) {
    if (!caller.is_operator() && (caller.session.subject == 0 || caller.session.subject != subject))
        fail(403, "forbidden", "a kiosk sees only its own enrolment");
}

void StationServer::Impl::require_csrf(const httplib::Request& req, const Caller& caller) {
    if (!tokens_equal(req.get_header_value("X-CSRF-Token"), caller.session.csrf))
        fail(403, "csrf", "missing or wrong CSRF token: reload the page");
}

json StationServer::Impl::body_json(const httplib::Request& req) {
    const auto type = req.get_header_value("Content-Type");
    if (type.rfind("application/json", 0) != 0) fail(415, "content_type", "send the request body as application/json");
    try {
        json j = json::parse(req.body);
        if (!j.is_object()) fail(400, "bad_request", "the body must be a JSON object");
        return j;
    } catch (const json::parse_error& e) {
        fail(400, "bad_json", std::string("malformed JSON: ") + e.what());
    }
}

StationServer::Impl::OperatorPost StationServer::Impl::operator_post(const httplib::Request& req) {
    Caller caller = require_operator(req);
    require_csrf(req, caller);
    return {std::move(caller), body_json(req)};
}

std::string StationServer::Impl::cookie(const std::string& name, const std::string& value, bool clear) const {
    std::string c = name + "=" + value + "; Path=/; HttpOnly; SameSite=Strict";
    if (!is_loopback(options.bind)) c += "; Secure";
    if (clear) c += "; Max-Age=0";
    return c;
}

bool StationServer::Impl::kiosk_may_watch(const WebSession& s) const { return s.subject != 0 && live.running() && live.subject() == s.subject; }

void StationServer::Impl::audit(const Caller& caller, const std::string& action, const std::string& kind, std::int64_t id, const json& detail) {
    auto cat = catalogue(caller);
    cat.audit().record_action(action, kind, id, detail.dump());
}

}  // namespace facestation::server
