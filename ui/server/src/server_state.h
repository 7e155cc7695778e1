// Internal to the server: what every route file shares. StationServer::Impl holds the server's state
// (the HTTP server, sessions, login limits, the live station, the preview, the caches) and the access
// rules a handler calls; each resource's routes are registered by one member function, defined in
// <resource>_routes.cpp. Include this header last: it includes httplib, whose <resolv.h> defines a
// `_res` macro that breaks Eigen's headers.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "facestation/server/event_hub.h"
#include "facestation/server/operator_accounts.h"
#include "facestation/server/station_server.h"
#include "facestation/server/web_security.h"
#include "facestation/storage/catalogue.h"
#include "live_station.h"

#include <httplib.h>

namespace facestation::server {

using json = nlohmann::json;
// An operator's session and a kiosk's are separate cookies: a kiosk opened in a browser that holds an
// operator's session starts its own beside it instead of replacing it.
inline constexpr const char* kCookie = "fs_session";
inline constexpr const char* kKioskCookie = "fs_kiosk";

// An API failure: status, stable code, message for a person.
struct HttpError {
    int status;
    std::string code;
    std::string message;
};
[[noreturn]] void fail(int status, const std::string& code, const std::string& message);

void send_json(httplib::Response& res, const json& body, int status = 200);
std::string cookie_value(const httplib::Request& req, const std::string& name);
// A whole number from a request (a path id, a query parameter); nullopt unless it is all digits and
// fits in 63 bits.
std::optional<std::int64_t> parse_int(const std::string& text);
// 127.x, localhost or ::1.
bool is_loopback(const std::string& address);
// The id a route's pattern matched (digits): 400 naming it when it does not fit in 63 bits.
std::int64_t id_at(const httplib::Request& req, int k);

// The access a request has: who, and its session token.
struct Caller {
    WebSession session;
    std::string token;
    bool is_operator() const { return session.kind == SessionKind::kOperator; }
};

using RouteHandler = std::function<void(const httplib::Request&, httplib::Response&)>;

struct StationServer::Impl {
    explicit Impl(ServerOptions o);

    ServerOptions options;
    httplib::Server http;
    EventHub hub;
    OperatorAccounts accounts;
    // Logins: a lock per operator name that doubles with every failure past the limit, a budget per
    // client address large enough that one person's mistakes lock out nobody else on a shared address
    // (every kiosk and console of a station is 127.0.0.1), and at most a few Argon2id checks at once.
    LoginLimiter account_limit, address_limit;
    ConcurrencyLimit hashing;
    SessionStore sessions;
    int port = 0;  // the port served (bind())
    PreviewHub preview;
    LiveStation live;
    // cache_mutex guards the three caches below.
    std::mutex cache_mutex;
    std::map<std::string, std::string> example_pngs;
    std::map<std::int64_t, std::string> scan_glbs;
    // The latest speech per subject for the viewer: its .glb (morph targets + the speech animation) and WAV.
    struct Speech {
        std::string glb, wav;
    };
    std::map<std::int64_t, Speech> speeches;
    std::atomic<bool> stopping{false};

    // A catalogue connection for this request (one per thread, catalogue.h), writing the audit log
    // under the caller's name.
    storage::Catalogue catalogue(const Caller& caller) const;
    // The caller of a shared route: the operator's session when the browser holds one, else the
    // kiosk's (an operator may have the kiosk open in a tab of the console's browser). 401 without.
    Caller require_session(const httplib::Request& req);
    // The caller of a kiosk route (/api/kiosk/...): the kiosk's cookie only.
    Caller require_kiosk(const httplib::Request& req);
    Caller require_operator(const httplib::Request& req);
    // A subject the caller may see: any for an operator, only its own for a kiosk.
    void require_subject_access(const Caller& caller, std::int64_t subject);
    // State-changing requests: a JSON body and the session's CSRF token in X-CSRF-Token.
    void require_csrf(const httplib::Request& req, const Caller& caller);
    static json body_json(const httplib::Request& req);
    // An operator's state-changing request, checked in that order: an operator's session, its CSRF
    // token, a JSON object body.
    struct OperatorPost {
        Caller caller;
        json body;
    };
    OperatorPost operator_post(const httplib::Request& req);
    // Session cookies: HttpOnly, SameSite=Strict, and Secure when the station is served beyond
    // loopback (a browser then keeps them only over HTTPS, i.e. behind a TLS proxy).
    std::string cookie(const std::string& name, const std::string& value, bool clear = false) const;
    // A kiosk session may watch the camera only while its own person's enrolment runs.
    bool kiosk_may_watch(const WebSession& s) const;
    void audit(const Caller& caller, const std::string& action, const std::string& kind, std::int64_t id, const json& detail = json::object());

    // Before any route (request_checks.cpp): the Host and Origin must be the station's own, and the
    // numeric query parameters numbers. True when it answered the request (refused it).
    bool check_request(const httplib::Request& req, httplib::Response& res) const;
    bool host_allowed(const std::string& host) const;

    // Every handler's failures become a JSON error with a status; nothing reaches httplib's default page.
    void get(const std::string& pattern, RouteHandler h);
    void post(const std::string& pattern, RouteHandler h);

    // The route table (station_server.cpp) and one registration per resource, each in its file.
    void routes();
    void static_routes();   // static_routes.cpp: the front end, three.js, the pose examples
    void session_routes();  // session_routes.cpp: login, logout, me
    void kiosk_routes();    // kiosk_routes.cpp: the kiosk's session, consent, enrolment
    void station_routes();  // station_routes.cpp: status, fleet, the console's live session
    void stream_routes();   // stream_routes.cpp: events (SSE) and the camera preview
    void subject_routes();  // subject_routes.cpp: subjects, audit, jobs, reprocessing
    void capture_routes();  // capture_routes.cpp: a capture's scan in 3D and its colour image
    void landmark_routes(); // landmark_routes.cpp: the landmark editor (sets, checks, reviews, base face)
    void face_routes();     // face_routes.cpp: a subject's face (transfer, caricature), export, erasure
    void speech_routes();   // speech_routes.cpp: a subject speaking typed text
};

}  // namespace facestation::server
