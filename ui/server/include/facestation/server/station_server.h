// `facestation serve`: the station in the browser. One HTTP server (cpp-httplib, Debian's
// libcpp-httplib: a maintained, threaded HTTP/1.1 library small enough to audit, enough for a
// loopback station; Boost.Beast would add an async framework we do not need) serving the front end
// (ui/web, plain ES modules, three.js from .tools/node_modules: nothing from the network), a JSON API,
// the workflow's events as Server-Sent Events, and the camera preview as MJPEG. It drives one
// enrolment at a time (the kiosk's or the operator's) and a processing worker.
//
// Security (web_security.h, operator_accounts.h): every /api route but the login, the kiosk's start
// and the status needs a session; a kiosk session reaches only its own subject's enrolment; every
// POST needs the session's CSRF token in X-CSRF-Token and a JSON body; every operator action is in
// the catalogue's audit log; passwords, tokens and cookies are never logged.
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace facestation::server {

struct ServerOptions {
    std::filesystem::path data_dir;
    std::filesystem::path web_root;       // ui/web
    std::filesystem::path modules_root;   // .tools/node_modules (three)
    std::filesystem::path consent_file;   // JSON {"en": "...", "pt": "..."}; empty: <web_root>/kiosk/consent.json
    std::string bind = "127.0.0.1";
    std::vector<std::string> host_names;  // further names the Host header may give (a TLS proxy's public name), any port
    int port = 8080;                      // 0: any free port
    bool kiosk = false;                   // the kiosk screen may start enrolments
    bool sim = false;                     // the simulated station (the only one there is here)
    double time_scale = 0.02;             // simulated device seconds -> real seconds
    int countdown_s = 3;
    std::uint64_t subject_seed = 1;       // the first simulated person; the next enrolment takes the next
    std::vector<std::string> sim_retakes; // poses whose first attempt the simulated person spoils (blinks)
    bool sim_still = false;               // the simulated person spoils nothing else (deterministic tests)
    double operator_wait_s = 30.0;        // how long a pose out of attempts waits for the console, then accepted anyway
    bool process = true;                  // run queued processing jobs
    std::string refine;                   // their refinement: none | nicp | flow | both; empty: the pipeline's default
    std::string auto_landmarks = "auto";  // off | auto (when the catalogue has a landmarks model) | on (capture/station.h)
    int auto_landmarks_min_subjects = 10; // the smallest landmarks model the station uses
    std::string landmarks_model;          // its name; empty: the newest
    bool fleet_sync = true;               // on a station in a fleet, the uploader runs in the background
    int login_max_failures = 5;           // per operator name; then locked login_lockout_s, doubled per further failure (1 h at most)
    int login_lockout_s = 300;
    int login_address_budget = 100;       // failed logins per client address in 15 min before it waits 15 min
    int login_hash_slots = 2;             // Argon2id checks at once (64 MiB each)
    int login_hash_queue = 8;             // logins waiting (up to 2 s) for a check; beyond: 429
    int max_kiosk_sessions = 32;          // kiosk sessions kept (the least recently used unconsented ones go first)
    int preview_fps = 25;
};

class StationServer {
public:
    explicit StationServer(ServerOptions options);
    ~StationServer();
    StationServer(const StationServer&) = delete;
    StationServer& operator=(const StationServer&) = delete;

    // Binds (throws Error(kIo) when the address cannot be bound) and returns the port.
    int bind();
    // Serves until stop() (from another thread or a signal handler's thread).
    void listen();
    void stop();

    struct Impl;

private:
    std::unique_ptr<Impl> impl_;
};

}  // namespace facestation::server
