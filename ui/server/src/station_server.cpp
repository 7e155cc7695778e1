// StationServer (station_server.h): the routes, the access rules and the streams.
#include "facestation/server/station_server.h"

#include <arpa/inet.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstring>
#include <fstream>
#include <regex>
#include <sstream>

#include "facestation/capture/landmark_models.h"
#include "facestation/capture/processing_jobs.h"
#include "facestation/capture/station.h"
#include "facestation/core/error.h"
#include "facestation/core/image_io.h"
#include "facestation/faces/catalogue_faces.h"
#include "facestation/faces/face_edits.h"
#include "facestation/faces/face_export.h"
#include "facestation/faces/speech_face.h"
#include "facestation/processing/auto_landmarks.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/face_model.h"
#include "facestation/processing/gltf_export.h"
#include "facestation/processing/mesh_render.h"
#include "facestation/processing/scan_mesh.h"
#include "facestation/server/operator_accounts.h"
#include "facestation/server/web_security.h"
#include "facestation/sim/expression_recipes.h"
#include "facestation/sim/person.h"
#include "facestation/sim/resampled_face.h"
#include "facestation/fleet/central_fetch.h"
#include "facestation/fleet/fleet_sync.h"
#include "facestation/storage/capture_files.h"
#include "facestation/storage/subject_archive.h"
#include "live_station.h"

// Last: httplib pulls in <resolv.h>, whose `_res` macro breaks Eigen's headers.
#include <httplib.h>

namespace facestation::server {

namespace {

using json = nlohmann::json;
// An operator's session and a kiosk's are separate cookies: a kiosk opened in a browser that holds an
// operator's session starts its own beside it instead of replacing it.
constexpr const char* kCookie = "fs_session";
constexpr const char* kKioskCookie = "fs_kiosk";

// An API failure: status, stable code, message for a person.
struct HttpError {
    int status;
    std::string code;
    std::string message;
};
[[noreturn]] void fail(int status, const std::string& code, const std::string& message) { throw HttpError{status, code, message}; }

void send_json(httplib::Response& res, const json& body, int status = 200) {
    res.status = status;
    res.set_header("Cache-Control", "no-store");
    res.set_content(body.dump(), "application/json");
}

int status_of(ErrorCode code) {
    switch (code) {
        case ErrorCode::kNotFound: return 404;
        case ErrorCode::kInvalidArgument: return 400;
        case ErrorCode::kBusy: return 409;
        case ErrorCode::kUnsupported: return 501;
        default: return 500;
    }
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

std::string read_text_file(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw_error(ErrorCode::kNotFound, "cannot read " + path.string());
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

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

// 48 landmarks [x, y, z] in mm from a request body; 400 otherwise.
Positions landmark_positions(const json& pos) {
    if (!pos.is_array() || pos.size() != static_cast<std::size_t>(processing::BaseFace::kLandmarkCount))
        fail(400, "bad_request", "positions must be 48 [x, y, z] points in mm");
    Positions p(processing::BaseFace::kLandmarkCount, 3);
    for (int i = 0; i < processing::BaseFace::kLandmarkCount; ++i)
        for (int k = 0; k < 3; ++k) {
            const double v = pos.at(static_cast<std::size_t>(i)).at(static_cast<std::size_t>(k)).get<double>();
            if (!std::isfinite(v) || std::abs(v) > 5000) fail(400, "bad_request", "a landmark coordinate is out of range");
            p(i, k) = v;
        }
    return p;
}

// The access a request has: who, and its session token.
struct Caller {
    WebSession session;
    std::string token;
    bool is_operator() const { return session.kind == SessionKind::kOperator; }
};

// A whole number from a request (a path id, a query parameter); nullopt unless it is all digits and
// fits in 63 bits.
std::optional<std::int64_t> parse_int(const std::string& text) {
    std::int64_t v = 0;
    if (text.empty() || text[0] == '-') return std::nullopt;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (ec != std::errc() || end != text.data() + text.size()) return std::nullopt;
    return v;
}

std::optional<double> parse_number(const std::string& text) {
    double v = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (text.empty() || ec != std::errc() || end != text.data() + text.size() || !std::isfinite(v)) return std::nullopt;
    return v;
}

bool is_loopback(const std::string& address) {
    return address == "localhost" || address == "::1" || address.rfind("127.", 0) == 0;
}

bool is_ip_literal(const std::string& host) {
    unsigned char buf[16];
    if (host.size() > 2 && host.front() == '[' && host.back() == ']') return inet_pton(AF_INET6, host.substr(1, host.size() - 2).c_str(), buf) == 1;
    return inet_pton(AF_INET, host.c_str(), buf) == 1;
}

}  // namespace

struct StationServer::Impl {
    explicit Impl(ServerOptions o)
        : options(std::move(o)),
          accounts(OperatorAccounts::file_in(options.data_dir)),
          account_limit(options.login_max_failures, std::chrono::minutes(15), std::chrono::seconds(options.login_lockout_s)),
          address_limit(options.login_address_budget, std::chrono::minutes(15), std::chrono::minutes(15)),
          hashing(options.login_hash_slots, options.login_hash_queue),
          sessions(std::chrono::minutes(30), static_cast<std::size_t>(options.max_kiosk_sessions)),
          preview(options.preview_fps),
          live(options, hub, preview) {}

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
    storage::Catalogue catalogue(const Caller& caller) const {
        storage::CatalogueOptions co;
        co.actor = caller.is_operator() ? "operator:" + caller.session.operator_name : "kiosk";
        return storage::Catalogue(options.data_dir, co);
    }

    // The caller of a shared route: the operator's session when the browser holds one, else the
    // kiosk's (an operator may have the kiosk open in a tab of the console's browser).
    Caller require_session(const httplib::Request& req) {
        const std::string token = cookie_value(req, kCookie);
        if (const auto s = sessions.find(token); s && s->kind == SessionKind::kOperator) return {*s, token};
        const std::string kiosk = cookie_value(req, kKioskCookie);
        if (const auto s = sessions.find(kiosk); s && s->kind == SessionKind::kKiosk) return {*s, kiosk};
        fail(401, "unauthenticated", "log in first");
    }

    // The caller of a kiosk route (/api/kiosk/...): the kiosk's cookie only.
    Caller require_kiosk(const httplib::Request& req) {
        const std::string token = cookie_value(req, kKioskCookie);
        if (const auto s = sessions.find(token); s && s->kind == SessionKind::kKiosk) return {*s, token};
        fail(401, "unauthenticated", "the kiosk session has ended: start again");
    }

    // Session cookies: HttpOnly, SameSite=Strict, and Secure when the station is served beyond
    // loopback (a browser then keeps them only over HTTPS, i.e. behind a TLS proxy).
    std::string cookie(const std::string& name, const std::string& value, bool clear = false) const {
        std::string c = name + "=" + value + "; Path=/; HttpOnly; SameSite=Strict";
        if (!is_loopback(options.bind)) c += "; Secure";
        if (clear) c += "; Max-Age=0";
        return c;
    }

    // A kiosk session may watch the camera only while its own person's enrolment runs.
    bool kiosk_may_watch(const WebSession& s) const { return s.subject != 0 && live.running() && live.subject() == s.subject; }

    // The Host a request names must be the address served (a page of another site reaching the
    // station through DNS rebinding names its own); the port must be ours.
    bool host_allowed(const std::string& host) const {
        for (const auto& n : options.host_names)
            if (host == n || host.rfind(n + ":", 0) == 0) return true;
        const auto colon = host.rfind(':');
        if (colon == std::string::npos || host.back() == ']') return false;
        const auto p = parse_int(host.substr(colon + 1));
        if (!p || *p != port) return false;
        const std::string name = host.substr(0, colon);
        if (name == options.bind || name == "[" + options.bind + "]") return true;
        if (is_loopback(options.bind)) return name == "localhost" || name == "[::1]" || name.rfind("127.", 0) == 0;
        if (options.bind == "0.0.0.0" || options.bind == "::") {
            if (is_ip_literal(name) || name == "localhost") return true;
            char hostname[256] = {};
            if (gethostname(hostname, sizeof hostname - 1) == 0 && (name == hostname || name == std::string(hostname) + ".local")) return true;
        }
        return false;
    }

    // State-changing requests: a JSON body and the session's CSRF token in X-CSRF-Token.
    void require_csrf(const httplib::Request& req, const Caller& caller) {
        if (!tokens_equal(req.get_header_value("X-CSRF-Token"), caller.session.csrf))
            fail(403, "csrf", "missing or wrong CSRF token: reload the page");
    }

    json fleet_json() const {
        json j{{"joined", false}};
        try {
            const auto s = fleet::fleet_status(options.data_dir);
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
        const auto b = live.fleet_sync_state();
        j["background"] = {{"running", b.running},
                           {"enabled", options.fleet_sync},
                           {"in_pass", b.in_pass},
                           {"passes", b.passes},
                           {"failures", b.failures},
                           {"consecutive_failures", b.consecutive_failures},
                           {"subjects_sent", b.subjects_sent},
                           {"next_retry_ms", b.next_retry_ms ? json(b.next_retry_ms) : json(nullptr)},
                           {"last_error", b.last_error}};
        return j;
    }

    Caller require_operator(const httplib::Request& req) {
        Caller c = require_session(req);
        if (!c.is_operator()) fail(403, "forbidden", "operators only");
        return c;
    }

    // A subject the caller may see: any for an operator, only its own for a kiosk.
    void require_subject_access(const Caller& caller, std::int64_t subject) {
        if (!caller.is_operator() && (caller.session.subject == 0 || caller.session.subject != subject))
            fail(403, "forbidden", "a kiosk sees only its own enrolment");
    }

    static json body_json(const httplib::Request& req) {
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

    void audit(const Caller& caller, const std::string& action, const std::string& kind, std::int64_t id, const json& detail = json::object()) {
        auto cat = catalogue(caller);
        cat.record_action(action, kind, id, detail.dump());
    }

    std::string example_png(const std::string& pose) {
        std::lock_guard lock(cache_mutex);
        auto it = example_pngs.find(pose);
        if (it != example_pngs.end()) return it->second;
        const auto p = parse_pose(pose);
        if (!p) fail(404, "not_found", "no pose \"" + pose + "\"");
        // An average face (identity weights 0) making the pose as person 0 makes it: the example the
        // prompt shows, rendered from the face model.
        const auto& model = processing::default_face_model();
        const sim::Person person = sim::make_person(model, 0);
        const auto variation = sim::scan_variation(model, person, *p, 0);
        const Mesh face = sim::face_area(model, Eigen::VectorXd::Zero(person.identity_weights.size()), variation.expression_weights);
        processing::RenderOptions ro;
        ro.width = 320;
        ro.height = 400;
        ro.background = {246, 246, 248};
        const std::string png = encode_png(processing::render_mesh(face, ro));
        example_pngs[pose] = png;
        return png;
    }

    std::string scan_glb(const storage::Catalogue& cat, const storage::Capture& c) {
        {
            std::lock_guard lock(cache_mutex);
            auto it = scan_glbs.find(c.id.value);
            if (it != scan_glbs.end()) return it->second;
        }
        const RangeImage range = storage::read_capture_range_image(cat, c);
        const ColourImage colour = storage::read_capture_colour_image(cat, c);
        processing::GltfFace face;
        face.neutral = processing::mesh_from_range_image(range, &colour).mesh;
        if (face.neutral.uv.rows() == face.neutral.V.rows()) face.texture = colour;
        std::string glb = processing::encode_glb(face);
        std::lock_guard lock(cache_mutex);
        if (scan_glbs.size() > 32) scan_glbs.erase(scan_glbs.begin());
        scan_glbs[c.id.value] = glb;
        return glb;
    }

    // The exporter's file (the demo's face.glb, `facestation export`): morph target per pose, texture,
    // every pose in turn. With `transfer_from`, the poses are another subject's transferred onto this
    // one's neutral (`facestation transfer`); with caricature != 1, the neutral is exaggerated away from
    // the average of every processed subject (`facestation caricature`), the poses kept.
    static std::string subject_glb(const storage::Catalogue& cat, const storage::Subject& s, std::int64_t transfer_from, double caricature) {
        faces::Face face = transfer_from ? faces::load_neutral(cat, s.pseudonym, true) : faces::load_face(cat, s, true);
        if (transfer_from) face = faces::transferred(faces::load_face(cat, cat.subject(storage::SubjectId(transfer_from)), false).basis, std::move(face));
        if (caricature != 1.0) {
            if (faces::processed_subjects(cat).size() < 2) fail(409, "conflict", "a caricature needs at least two processed subjects for the average face");
            face = faces::caricatured(std::move(face), faces::average_neutral(cat), caricature);
        }
        return faces::encode_face_glb(face, faces::default_animation(face));
    }

    json consent_texts() const {
        const auto file = options.consent_file.empty() ? options.web_root / "kiosk" / "consent.json" : options.consent_file;
        try {
            return json::parse(read_text_file(file));
        } catch (const json::parse_error&) {
            throw_error(ErrorCode::kCorrupt, file.string() + ": not JSON");
        }
    }

    // Before any route: the Host and Origin must be the station's own, and the numeric query
    // parameters numbers (a 400 naming the parameter, never a failed conversion's 500).
    bool check_request(const httplib::Request& req, httplib::Response& res) const {
        const auto refuse = [&](int status, const std::string& code, const std::string& message) {
            send_json(res, {{"error", {{"code", code}, {"message", message}}}}, status);
            return true;
        };
        const std::string host = req.get_header_value("Host");
        if (!host_allowed(host))
            return refuse(400, "bad_host", "the Host header (" + host.substr(0, 80) + ") is not this station's address (" + options.bind + ":" +
                                               std::to_string(port) + ")");
        const std::string origin = req.get_header_value("Origin");
        if (!origin.empty() && origin != "http://" + host && origin != "https://" + host)
            return refuse(403, "bad_origin", "requests from another site (Origin " + origin.substr(0, 80) + ") are refused");
        for (const char* name : {"after", "transfer_from"})
            if (req.has_param(name) && !parse_int(req.get_param_value(name)))
                return refuse(400, "bad_request", std::string("the parameter ") + name + " must be a whole number, not \"" +
                                                      req.get_param_value(name).substr(0, 24) + "\"");
        if (req.has_param("caricature") && !parse_number(req.get_param_value("caricature")))
            return refuse(400, "bad_request", "the parameter caricature must be a number, not \"" + req.get_param_value("caricature").substr(0, 24) + "\"");
        if (req.has_header("Last-Event-ID") && !parse_int(req.get_header_value("Last-Event-ID")))
            return refuse(400, "bad_request", "the Last-Event-ID header must be a whole number");
        return false;
    }

    void routes();
    void get(const std::string& pattern, std::function<void(const httplib::Request&, httplib::Response&)> h);
    void post(const std::string& pattern, std::function<void(const httplib::Request&, httplib::Response&)> h);
};

namespace {

// Every handler's failures become a JSON error with a status; nothing reaches httplib's default page.
httplib::Server::Handler guarded(std::function<void(const httplib::Request&, httplib::Response&)> h) {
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

// The id a route's pattern matched (digits): 400 naming it when it does not fit in 63 bits.
std::int64_t id_at(const httplib::Request& req, int k) {
    if (const auto v = parse_int(req.matches[k].str())) return *v;
    const std::string what = req.path.rfind("/api/captures/", 0) == 0 ? "capture id" : req.path.rfind("/api/subjects/", 0) == 0 ? "subject id" : "id";
    fail(400, "bad_request", "the " + what + " in the path (" + req.matches[k].str().substr(0, 24) + ") is not a whole number below 2^63");
}

}  // namespace

void StationServer::Impl::get(const std::string& pattern, std::function<void(const httplib::Request&, httplib::Response&)> h) {
    http.Get(pattern, guarded(std::move(h)));
}
void StationServer::Impl::post(const std::string& pattern, std::function<void(const httplib::Request&, httplib::Response&)> h) {
    http.Post(pattern, guarded(std::move(h)));
}

void StationServer::Impl::routes() {
    http.set_default_headers({{"Content-Security-Policy",
                               "default-src 'self'; img-src 'self' blob: data:; connect-src 'self' blob: data:; style-src 'self' 'unsafe-inline'; "
                               "script-src 'self' 'unsafe-inline'; frame-ancestors 'none'"},
                              {"X-Content-Type-Options", "nosniff"},
                              {"Referrer-Policy", "no-referrer"}});
    http.set_file_extension_and_mimetype_mapping("mjs", "text/javascript");
    http.set_file_extension_and_mimetype_mapping("glb", "model/gltf-binary");
    if (!http.set_mount_point("/app", options.web_root.string()))
        throw_error(ErrorCode::kNotFound, "the front end is not in " + options.web_root.string());
    if (!http.set_mount_point("/vendor/three", (options.modules_root / "three").string()))
        throw_error(ErrorCode::kNotFound, "three.js is not in " + (options.modules_root / "three").string() + ": run scripts/setup");

    http.Get("/", [this](const httplib::Request&, httplib::Response& res) {
        res.set_redirect(options.kiosk ? "/app/kiosk/index.html" : "/app/console/index.html");
    });

    // ------------------------------------------------------------ sessions
    // The attempt is counted before its password is hashed (LoginLimiter::admit), and at most
    // login_hash_slots Argon2id checks run at once with login_hash_queue more waiting: N wrong
    // passwords sent at once get at most the free attempts left as 401 and the rest 429, and the
    // memory of the checks is bounded (64 MiB each) whatever the rate.
    post("/api/login", [this](const httplib::Request& req, httplib::Response& res) {
        const json body = body_json(req);
        const std::string name = body.at("name").get<std::string>();
        const std::string password = body.at("password").get<std::string>();
        // A name no account can have shares one key, so that the table stays small and 429s reveal
        // nothing about which names exist.
        bool valid_name = !name.empty() && name.size() <= 64;
        for (const char ch : name) valid_name = valid_name && (std::isalnum(static_cast<unsigned char>(ch)) || ch == '.' || ch == '_' || ch == '-');
        const std::string by_name = valid_name ? "name:" + name : "name:<invalid>", by_address = "addr:" + req.remote_addr;
        const auto refuse = [&](int wait, const std::string& message) {
            res.set_header("Retry-After", std::to_string(wait));
            fail(429, "rate_limited", message);
        };
        if (const int wait = address_limit.admit(by_address))
            refuse(wait, "too many failed logins from this address: try again in " + std::to_string(wait) + " s");
        if (const int wait = account_limit.admit(by_name)) {
            address_limit.released(by_address);
            refuse(wait, "too many failed logins for this name: try again in " + std::to_string(wait) + " s");
        }
        bool ok = false;
        try {
            ConcurrencyLimit::Slot slot(hashing, std::chrono::seconds(2));
            if (!slot) refuse(1, "the station is checking other logins: try again in a moment");
            ok = password.size() <= 1024 && accounts.verify(name, password);
        } catch (...) {
            account_limit.released(by_name);
            address_limit.released(by_address);
            throw;
        }
        Caller who{{SessionKind::kOperator, name, 0, "", {}}, ""};
        if (!ok) {
            account_limit.failed(by_name);
            address_limit.failed(by_address);
            {
                storage::CatalogueOptions co;
                co.actor = "server";
                storage::Catalogue(options.data_dir, co).record_action("operator.login_failed", "operator", 0, json{{"name_length", name.size()}}.dump());
            }
            fail(401, "unauthenticated", "wrong name or password");
        }
        account_limit.succeeded(by_name);
        address_limit.released(by_address);  // a success spends no budget, and restores none
        const std::string token = sessions.create({SessionKind::kOperator, name, 0, "", {}});
        const auto s = sessions.find(token);
        audit(who, "operator.login", "operator", 0);
        res.set_header("Set-Cookie", cookie(kCookie, token));
        send_json(res, {{"operator", name}, {"csrf", s->csrf}});
    });
    // Ends the caller's session (the operator's when the browser holds both); every stream of that
    // session ends at its next frame or event.
    post("/api/logout", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_session(req);
        require_csrf(req, c);
        if (c.is_operator()) audit(c, "operator.logout", "operator", 0);
        sessions.remove(c.token);
        hub.wake_readers();
        res.set_header("Set-Cookie", cookie(c.is_operator() ? kCookie : kKioskCookie, "", true));
        send_json(res, {{"ok", true}});
    });
    get("/api/me", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_session(req);
        send_json(res, {{"kind", c.is_operator() ? "operator" : "kiosk"},
                        {"operator", c.session.operator_name},
                        {"subject", c.session.subject},
                        {"csrf", c.session.csrf}});
    });

    // ------------------------------------------------------------ kiosk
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
            for (const auto& j : cat.jobs()) {
                if (!j.subject || j.subject->value != s->subject || j.kind != capture::kProcessSubjectJob) continue;
                if (j.state == storage::JobState::kQueued || j.state == storage::JobState::kRunning) after_capture = "building";
                else if (j.state == storage::JobState::kDone && after_capture.empty() && !cat.displacements(storage::SubjectId(s->subject)).empty())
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
        json out{{"csrf", s->csrf}, {"consent", consent_texts()}, {"poses", poses}, {"busy", live.running() && !attach}, {"enrolment", nullptr}};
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
            send_json(res, {{"subject", c.session.subject}, {"pseudonym", cat.subject(storage::SubjectId(c.session.subject)).pseudonym},
                            {"events_after", hub.last_seq()}, {"attached", true}});
            return;
        }
        if (!body.value("accepted", false)) fail(400, "bad_request", "consent was not given: nothing is captured");
        if (live.running()) fail(409, "busy", "the station is busy with another enrolment: please wait for the operator");
        auto cat = catalogue(c);
        const auto id = cat.add_subject({});
        const std::uint64_t from = hub.last_seq();
        sessions.bind_subject(c.token, id.value);
        live.start(id.value, true, "kiosk", {"capture", "research"});
        send_json(res, {{"subject", id.value}, {"pseudonym", cat.subject(id).pseudonym}, {"events_after", from}});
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

    // ------------------------------------------------------------ station
    get("/api/status", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_operator(req);
        (void)c;
        json j{{"station", "station-1"}, {"kiosk", options.kiosk}, {"sim", options.sim}, {"live", live.status()},
               {"preview_frames", preview.frames()}, {"last_event", hub.last_seq()}, {"kiosk_sessions", sessions.kiosk_sessions()},
               {"login", {{"keys", account_limit.keys() + address_limit.keys()}, {"peak_checks", hashing.peak()}}}};
        send_json(res, j);
    });
    // The fleet (issue 13): joined or not, where to (URLs without credentials, never a secret), the
    // backlog, the lag, the last error and the last success, and the background uploader's state.
    get("/api/fleet", [this](const httplib::Request& req, httplib::Response& res) {
        (void)require_operator(req);
        send_json(res, fleet_json());
    });
    // The event stream (Server-Sent Events). Its session is re-checked (without refreshing it) each
    // time the stream wakes and again before anything is sent: a logout or a replaced kiosk session
    // wakes every stream (EventHub::wake_readers), so a stream ends within one event of its session's
    // end, and sends nothing after it; it wakes by itself when its session would expire. A kiosk
    // session receives only its own subject's events.
    const auto events_route = [this](const httplib::Request& req, httplib::Response& res, const Caller& c) {
        std::uint64_t after = hub.last_seq();
        // Both were checked as numbers before routing (check_request).
        if (req.has_param("after")) after = static_cast<std::uint64_t>(*parse_int(req.get_param_value("after")));
        if (req.has_header("Last-Event-ID")) after = static_cast<std::uint64_t>(*parse_int(req.get_header_value("Last-Event-ID")));
        const bool op = c.is_operator();
        const std::string token = c.token;
        res.set_header("Cache-Control", "no-store");
        res.set_header("X-Accel-Buffering", "no");
        res.set_chunked_content_provider("text/event-stream", [this, after, op, token](std::size_t, httplib::DataSink& sink) mutable {
            if (stopping || !sessions.peek(token)) return false;
            const auto wait = std::clamp(sessions.expires_in(token) + std::chrono::milliseconds(20), std::chrono::milliseconds(20),
                                         std::chrono::milliseconds(10000));
            bool gap = false;
            const auto events = hub.since(after, wait, gap);
            // The session as it is now, after the wait: a kiosk's subject is bound at consent.
            const auto s = sessions.peek(token);
            if (stopping || !s) return false;
            std::string out;
            if (gap) out += "event: gap\ndata: {}\n\n";
            for (const auto& e : events) {
                after = e.seq;
                if (!op && (!e.kiosk_visible || s->subject == 0 || e.subject != s->subject)) continue;
                out += "id: " + std::to_string(e.seq) + "\ndata: " + e.data + "\n\n";
            }
            if (out.empty()) out = ": keep-alive\n\n";
            return sink.write(out.data(), out.size());
        });
    };
    get("/api/events", [this, events_route](const httplib::Request& req, httplib::Response& res) { events_route(req, res, require_session(req)); });
    get("/api/kiosk/events", [this, events_route](const httplib::Request& req, httplib::Response& res) { events_route(req, res, require_kiosk(req)); });

    // The camera preview (MJPEG). Every frame re-checks the session (a logout or expiry ends the
    // stream at the next frame) and, for a kiosk, that its own person's enrolment still runs and that
    // the frame shows that person or the empty head rest (PreviewHub tags each frame with its subject):
    // the stream ends with the enrolment, and never carries another person's face.
    const auto preview_route = [this](const httplib::Request&, httplib::Response& res, const Caller& c) {
        // Nothing of the person is shown before they consent, nor after their enrolment.
        if (!c.is_operator() && !kiosk_may_watch(c.session)) fail(403, "forbidden", "the camera is on only during your own enrolment");
        preview.watch(+1);
        auto last = std::make_shared<std::uint64_t>(0);
        const bool op = c.is_operator();
        const std::string token = c.token;
        res.set_header("Cache-Control", "no-store");
        res.set_chunked_content_provider(
            "multipart/x-mixed-replace; boundary=fsframe",
            [this, last, op, token](std::size_t, httplib::DataSink& sink) {
                if (stopping) return false;
                std::string jpeg;
                std::int64_t owner = 0;
                const auto seq = preview.next_frame(*last, std::chrono::milliseconds(500), jpeg, owner);
                const auto s = sessions.peek(token);
                if (!s || (!op && !kiosk_may_watch(*s))) return false;
                if (seq == 0) return true;
                *last = seq;
                // Someone else's scene (the previous person's, not yet replaced): skipped. The empty head
                // rest (0) shows no one.
                if (!op && owner != s->subject && owner != 0) return true;
                std::string part = "--fsframe\r\nContent-Type: image/jpeg\r\nContent-Length: " + std::to_string(jpeg.size()) +
                                   "\r\nX-Frame: " + std::to_string(seq) + "\r\n\r\n";
                part += jpeg;
                part += "\r\n";
                return sink.write(part.data(), part.size());
            },
            [this](bool) { preview.watch(-1); });
    };
    get("/api/preview.mjpg", [this, preview_route](const httplib::Request& req, httplib::Response& res) { preview_route(req, res, require_session(req)); });
    get("/api/kiosk/preview.mjpg", [this, preview_route](const httplib::Request& req, httplib::Response& res) { preview_route(req, res, require_kiosk(req)); });
    get("/api/preview.jpg", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_session(req);
        if (!c.is_operator() && !kiosk_may_watch(c.session)) fail(403, "forbidden", "the camera is on only during your own enrolment");
        preview.watch(+1);
        std::string jpeg;
        std::int64_t owner = 0;
        std::uint64_t seq = 0, after = 0;
        const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(3);
        while (std::chrono::steady_clock::now() < until) {
            const auto got = preview.next_frame(after, std::chrono::milliseconds(500), jpeg, owner);
            if (got == 0) continue;
            after = got;
            if (c.is_operator() || owner == c.session.subject || owner == 0) {
                seq = got;
                break;
            }
            if (!kiosk_may_watch(c.session)) break;
        }
        preview.watch(-1);
        if (seq == 0) fail(503, "unavailable", "no preview frame");
        res.set_header("Cache-Control", "no-store");
        res.set_content(jpeg, "image/jpeg");
    });
    get(R"(/api/examples/([a-z_]+)\.png)", [this](const httplib::Request& req, httplib::Response& res) {
        (void)require_session(req);
        res.set_header("Cache-Control", "max-age=3600");
        res.set_content(example_png(req.matches[1].str()), "image/png");
    });
    get("/api/base-face", [this](const httplib::Request& req, httplib::Response& res) {
        (void)require_operator(req);
        const auto& b = processing::base_face();
        json lm = json::array(), tri = json::array();
        for (const auto& l : b.landmarks) lm.push_back({{"name", l.name}, {"description", l.description}});
        for (Eigen::Index t = 0; t < b.triangles.rows(); ++t) tri.push_back({b.triangles(t, 0), b.triangles(t, 1), b.triangles(t, 2)});
        send_json(res, {{"landmarks", lm}, {"triangles", tri}});
    });

    // ------------------------------------------------------------ live session (console)
    post("/api/live/start", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_operator(req);
        require_csrf(req, c);
        const json body = body_json(req);
        auto cat = catalogue(c);
        storage::SubjectId id;
        if (body.contains("subject")) id = cat.subject(storage::SubjectId(body.at("subject").get<std::int64_t>())).id;
        else id = cat.add_subject({});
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
        const Caller c = require_operator(req);
        require_csrf(req, c);
        const json body = body_json(req);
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

    // ------------------------------------------------------------ catalogue
    get("/api/subjects", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_operator(req);
        const std::string q = req.get_param_value("q");
        auto cat = catalogue(c);
        json out = json::array();
        for (const auto& s : cat.subjects()) {
            const std::string name = s.display_name.value_or("");
            if (!q.empty() && s.pseudonym.find(q) == std::string::npos && name.find(q) == std::string::npos &&
                std::to_string(s.id.value) != q)
                continue;
            json j = subject_json(s);
            j["processed"] = !cat.displacements(s.id).empty();
            out.push_back(j);
        }
        send_json(res, {{"subjects", out}});
    });
    get(R"(/api/subjects/(\d+))", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_operator(req);
        auto cat = catalogue(c);
        const auto s = cat.subject(storage::SubjectId(id_at(req, 1)));
        json j = subject_json(s);
        j["captures"] = json::array();
        for (const auto& cap : cat.subject_captures(s.id)) {
            json cj = capture_json(cap);
            const auto sets = cat.landmarks(cap.id);
            cj["landmark_sets"] = sets.size();
            if (!sets.empty()) {
                cj["landmark_source"] = storage::to_string(sets.back().source);
                cj["landmark_review"] = storage::to_string(sets.back().review);
            }
            j["captures"].push_back(cj);
        }
        j["consents"] = json::array();
        for (const auto& k : cat.consents(s.id))
            j["consents"].push_back({{"id", k.id.value}, {"purposes", k.purposes}, {"given_ms", k.given_ms}, {"operator", k.operator_name},
                                     {"withdrawn_ms", k.withdrawn_ms ? *k.withdrawn_ms : 0}});
        j["sessions"] = json::array();
        for (const auto& ss : cat.sessions(s.id))
            j["sessions"].push_back({{"id", ss.id.value}, {"mode", storage::to_string(ss.mode)}, {"state", storage::to_string(ss.state)},
                                     {"started_ms", ss.started_ms}, {"operator", ss.operator_name}});
        j["poses"] = json::array();
        std::int64_t newest = 0;
        for (const auto& d : cat.displacements(s.id)) {
            j["poses"].push_back(d.pose);
            newest = std::max(newest, d.created_ms);
        }
        j["result_ms"] = newest;
        j["audit"] = json::array();
        std::set<std::int64_t> mine{s.id.value};
        for (const auto& cap : cat.subject_captures(s.id)) mine.insert(cap.id.value);
        for (const auto& a : cat.audit_log(2000)) {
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
        for (const auto& a : cat.audit_log(200))
            out.push_back({{"id", a.id}, {"time_ms", a.time_ms}, {"actor", a.actor}, {"action", a.action}, {"target", a.target_kind},
                           {"target_id", a.target_id}, {"detail", a.detail_json}});
        send_json(res, {{"audit", out}});
    });
    get("/api/jobs", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_operator(req);
        auto cat = catalogue(c);
        json out = json::array();
        for (const auto& j : cat.jobs()) out.push_back(job_json(j));
        send_json(res, {{"jobs", out}});
    });
    get(R"(/api/captures/(\d+)/scan\.glb)", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_session(req);
        auto cat = catalogue(c);
        const auto cap = cat.capture(storage::CaptureId(id_at(req, 1)));
        require_subject_access(c, cap.subject.value);
        res.set_content(scan_glb(cat, cap), "model/gltf-binary");
    });
    get(R"(/api/captures/(\d+)/colour\.png)", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_operator(req);
        auto cat = catalogue(c);
        const auto cap = cat.capture(storage::CaptureId(id_at(req, 1)));
        res.set_content(encode_png(storage::read_capture_colour_image(cat, cap)), "image/png");
    });
    get(R"(/api/captures/(\d+)/landmarks)", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_operator(req);
        auto cat = catalogue(c);
        const auto cap = cat.capture(storage::CaptureId(id_at(req, 1)));
        const auto sets = cat.landmarks(cap.id);
        if (sets.empty()) fail(404, "not_found", "capture " + std::to_string(cap.id.value) + " has no landmarks");
        const auto& s = sets.back();
        json pos = json::array();
        for (Eigen::Index i = 0; i < s.positions.rows(); ++i) pos.push_back({s.positions(i, 0), s.positions(i, 1), s.positions(i, 2)});
        json out{{"set", s.id.value}, {"sets", sets.size()}, {"source", storage::to_string(s.source)}, {"author", s.author},
                 {"names", s.names}, {"positions", pos}, {"review", storage::to_string(s.review)}, {"review_reasons", s.review_reasons}};
        // An automatic fit: its model and confidences, which the editor colours the landmarks by.
        if (s.model) out["model"] = s.model->value;
        if (!s.confidence.empty()) out["confidence"] = s.confidence;
        if (s.overall_confidence) out["overall_confidence"] = *s.overall_confidence;
        send_json(res, out);
    });
    // The captures whose newest landmarks wait for an operator (automatic fits below their threshold,
    // kept by a kiosk enrolment), for the console's review list.
    get("/api/landmark-reviews", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_operator(req);
        auto cat = catalogue(c);
        json out = json::array();
        for (const auto id : cat.captures_needing_landmark_review()) {
            const auto cap = cat.capture(id);
            const auto sets = cat.landmarks(id);
            out.push_back({{"capture", id.value},
                           {"subject", cap.subject.value},
                           {"pseudonym", cat.subject(cap.subject).pseudonym},
                           {"pose", cap.pose},
                           {"overall_confidence", sets.back().overall_confidence.value_or(0.0)},
                           {"reasons", sets.back().review_reasons}});
        }
        send_json(res, {{"reviews", out}});
    });
    post(R"(/api/captures/(\d+)/landmarks)", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_operator(req);
        require_csrf(req, c);
        const json body = body_json(req);
        auto cat = catalogue(c);
        const auto cap = cat.capture(storage::CaptureId(id_at(req, 1)));
        const auto& base = processing::base_face();
        storage::LandmarkSet set;
        set.capture = cap.id;
        set.source = storage::LandmarkSource::kManual;
        set.author = c.session.operator_name;
        set.review = storage::LandmarkReview::kReviewed;  // a person placed them: they may train the landmarks model
        set.positions = landmark_positions(body.at("positions"));
        for (int i = 0; i < 48; ++i) set.names.push_back(base.landmarks[static_cast<std::size_t>(i)].name);
        std::int64_t set_id = 0, job_id = 0;
        cat.write_batch([&] {
            set_id = cat.add_landmarks(set).value;
            job_id = cat.enqueue_job(capture::kProcessSubjectJob, cap.subject, std::nullopt).value;
        });
        audit(c, "operator.landmarks_edit", "capture", cap.id.value, {{"set", set_id}, {"job", job_id}, {"moved", body.value("moved", 0)}});
        live.kick_processing();
        send_json(res, {{"set", set_id}, {"job", job_id}});
    });
    // The editor's check of landmarks being placed: those far from where the catalogue's landmarks
    // model expects them (processing::landmark_deviations), to warn before they are saved.
    post(R"(/api/captures/(\d+)/landmarks/check)", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_operator(req);
        require_csrf(req, c);
        const json body = body_json(req);
        auto cat = catalogue(c);
        (void)cat.capture(storage::CaptureId(id_at(req, 1)));
        const Positions p = landmark_positions(body.at("positions"));
        json out{{"model", nullptr}, {"warnings", json::array()}};
        std::optional<capture::StoredLandmarkModel> model;
        try {
            model = capture::find_landmark_model(cat);
        } catch (const Error& e) {
            out["model_error"] = e.what();  // stale or unreadable: nothing to check against
        }
        if (model) {
            out["model"] = model->info.name;
            const auto& base = processing::base_face();
            for (const auto& d : processing::landmark_deviations(model->model, p))
                if (d.far())
                    out["warnings"].push_back({{"landmark", d.landmark}, {"name", base.landmarks[static_cast<std::size_t>(d.landmark)].name},
                                               {"distance_mm", d.distance_mm}, {"limit_mm", d.limit_mm}});
        }
        send_json(res, out);
    });
    post(R"(/api/subjects/(\d+)/reprocess)", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_operator(req);
        require_csrf(req, c);
        (void)body_json(req);
        auto cat = catalogue(c);
        const auto s = cat.subject(storage::SubjectId(id_at(req, 1)));
        const auto job = cat.enqueue_job(capture::kProcessSubjectJob, s.id, std::nullopt);
        audit(c, "operator.reprocess", "subject", s.id.value, {{"job", job.value}});
        live.kick_processing();
        send_json(res, {{"job", job.value}});
    });
    get(R"(/api/subjects/(\d+)/face\.glb)", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_session(req);
        const std::int64_t id = id_at(req, 1);
        require_subject_access(c, id);
        auto cat = catalogue(c);
        const auto s = cat.subject(storage::SubjectId(id));
        const std::int64_t from = req.has_param("transfer_from") ? std::stoll(req.get_param_value("transfer_from")) : 0;
        const double k = req.has_param("caricature") ? std::stod(req.get_param_value("caricature")) : 1.0;
        if ((from || k != 1.0) && !c.is_operator()) fail(403, "forbidden", "operators only");
        if (!(k >= 0.0 && k <= 3.0)) fail(400, "bad_request", "caricature must be in [0, 3]");
        res.set_header("Cache-Control", "no-store");
        res.set_content(subject_glb(cat, s, from, k), "model/gltf-binary");
    });
    // Speech in the viewer (`facestation speak` in the browser): the subject says the typed text; the
    // .glb and its WAV are kept until the next speech of that subject. The audit records the length of
    // the text, not the words (they may be personal).
    post(R"(/api/subjects/(\d+)/speak)", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_operator(req);
        require_csrf(req, c);
        const json body = body_json(req);
        auto cat = catalogue(c);
        const auto s = cat.subject(storage::SubjectId(id_at(req, 1)));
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
    post(R"(/api/subjects/(\d+)/export)", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_operator(req);
        require_csrf(req, c);
        const json body = body_json(req);
        auto cat = catalogue(c);
        const auto s = cat.subject(storage::SubjectId(id_at(req, 1)));
        if (body.value("confirm", std::string()) != s.pseudonym)
            fail(400, "confirmation", "type the subject's pseudonym " + s.pseudonym + " to confirm the export");
        const auto folder = options.data_dir / "exports" / (s.pseudonym + "-" + std::to_string(storage::now_ms()));
        (void)storage::export_subject(cat, s.id, folder);
        audit(c, "operator.export", "subject", s.id.value);
        json files = json::array();
        for (const auto& e : std::filesystem::recursive_directory_iterator(folder))
            if (e.is_regular_file()) files.push_back(std::filesystem::relative(e.path(), folder).string());
        send_json(res, {{"folder", folder.string()}, {"files", files}});
    });
    post(R"(/api/subjects/(\d+)/erase)", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_operator(req);
        require_csrf(req, c);
        const json body = body_json(req);
        auto cat = catalogue(c);
        const auto s = cat.subject(storage::SubjectId(id_at(req, 1)));
        if (body.value("confirm", std::string()) != s.pseudonym)
            fail(400, "confirmation", "type the subject's pseudonym " + s.pseudonym + " to confirm the erasure");
        if (live.running() && live.subject() == s.id.value) fail(409, "busy", "the subject is being enrolled: abort first");
        (void)cat.erase_subject(s.id);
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

StationServer::StationServer(ServerOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {
    auto& h = impl_->http;
    // One thread per open stream (20 event and 5 preview clients in the load test) plus the API.
    h.new_task_queue = [] { return new httplib::ThreadPool(64); };
    // No request needs more than a few kB (48 landmarks, 2,000 characters of speech): 256 KiB bounds
    // what the 64 threads may hold in bodies (16 MiB).
    h.set_payload_max_length(256 << 10);
    h.set_pre_routing_handler([impl = impl_.get()](const httplib::Request& req, httplib::Response& res) {
        return impl->check_request(req, res) ? httplib::Server::HandlerResponse::Handled : httplib::Server::HandlerResponse::Unhandled;
    });
    // Without SO_REUSEPORT (cpp-httplib's default sets it), so that a second server on a port in use
    // fails to bind instead of sharing the requests with the first.
    h.set_socket_options([](socket_t sock) {
        int yes = 1;
        setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    });
    h.set_keep_alive_max_count(100);
    h.set_read_timeout(10);
    h.set_write_timeout(5);
    h.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr) {
        send_json(res, {{"error", {{"code", "internal"}, {"message", "internal error"}}}}, 500);
    });
    // One line per request: method, path (no query: it may carry nothing secret, but keep it short),
    // status. No cookie, token or body is logged.
    h.set_logger([](const httplib::Request& req, const httplib::Response& res) {
        if (req.path.rfind("/api/", 0) == 0 && req.path != "/api/events" && req.path != "/api/preview.mjpg")
            std::fprintf(stderr, "facestation serve: %s %s %d\n", req.method.c_str(), req.path.c_str(), res.status);
    });
    impl_->routes();
}

StationServer::~StationServer() {
    stop();
    impl_->live.shutdown();
    impl_->preview.stop();
}

int StationServer::bind() {
    auto& o = impl_->options;
    int port = o.port;
    errno = 0;
    if (port == 0) port = impl_->http.bind_to_any_port(o.bind);
    else if (!impl_->http.bind_to_port(o.bind, port)) port = -1;
    const int err = errno;
    if (port <= 0) {
        const std::string where = "cannot listen on " + o.bind + ":" + std::to_string(o.port);
        if (err == EADDRINUSE) throw_error(ErrorCode::kBusy, where + ": another process listens on that port");
        throw_error(ErrorCode::kIo, where + (err ? std::string(": ") + std::strerror(err) : std::string()));
    }
    impl_->port = port;
    impl_->preview.start();
    return port;
}

void StationServer::listen() { impl_->http.listen_after_bind(); }

void StationServer::stop() {
    impl_->stopping = true;
    impl_->hub.close();
    impl_->http.stop();
}

}  // namespace facestation::server
