// `facestation serve`: the station in the browser: the kiosk screen, the operator console,
// the JSON API, live events and the camera preview, on loopback unless told otherwise; on a station
// in a fleet, the uploader in the background (--no-fleet-sync turns it off).
#include <csignal>
#include <iostream>
#include <thread>

#include "facestation/capture/station.h"
#include "facestation/core/error.h"
#include "facestation/server/station_server.h"
#include "facestation/storage/catalogue.h"
#include "facestation/storage/data_dir.h"
#include "facestation/ui/cli_support.h"

namespace facestation::ui {
namespace {

struct ServeArgs {
    std::string data, bind = "127.0.0.1", web, modules, consent;
    int port = 8080;
    bool kiosk = false, sim = false, no_process = false, sim_still = false, no_fleet_sync = false;
    double time_scale = 0.2, operator_wait_s = 30.0;
    int countdown_s = 3;
    std::uint64_t subject_seed = 1;
    std::vector<std::string> sim_retake, host_names;
    std::string auto_landmarks = "auto", landmarks_model, refine;
    int auto_landmarks_min_subjects = 10;
};

void run(const ServeArgs& a) {
    if (!a.sim)
        throw_error(ErrorCode::kUnsupported, "serve without --sim needs the station's hardware; use --sim here");
    if (!(a.time_scale > 0.0 && a.time_scale <= 10.0)) throw_error(ErrorCode::kInvalidArgument, "--time-scale must be in (0, 10]");
    if (a.port < 0 || a.port > 65535) throw_error(ErrorCode::kInvalidArgument, "--port must be 0-65535");
    parse_refine_option(a.refine);  // a bad value is a one-line error before anything is created
    server::ServerOptions o;
    o.data_dir = a.data.empty() ? storage::default_data_dir() : std::filesystem::path(a.data);
    {
        storage::CatalogueOptions co;
        co.create = true;
        co.actor = "serve";
        storage::Catalogue catalogue(o.data_dir, co);  // creates or migrates it before the threads start
    }
    const std::filesystem::path source = FACESTATION_SOURCE_DIR;
    o.web_root = !a.web.empty() ? std::filesystem::path(a.web) : source / "ui" / "web";
    o.modules_root = !a.modules.empty() ? std::filesystem::path(a.modules) : source / ".tools" / "node_modules";
    o.consent_file = a.consent;
    o.bind = a.bind;
    o.host_names = a.host_names;
    o.port = a.port;
    o.kiosk = a.kiosk;
    o.sim = a.sim;
    o.time_scale = a.time_scale;
    o.countdown_s = a.countdown_s;
    o.subject_seed = a.subject_seed;
    o.sim_retakes = a.sim_retake;
    o.sim_still = a.sim_still;
    o.operator_wait_s = a.operator_wait_s;
    o.process = !a.no_process;
    o.refine = a.refine;
    o.fleet_sync = !a.no_fleet_sync;
    if (!capture::parse_auto_landmark_mode(a.auto_landmarks))
        throw_error(ErrorCode::kInvalidArgument, "--auto-landmarks must be on, off or auto, not \"" + a.auto_landmarks + "\"");
    if (a.auto_landmarks_min_subjects < 2) throw_error(ErrorCode::kInvalidArgument, "--auto-landmarks-min-subjects must be at least 2");
    o.auto_landmarks = a.auto_landmarks;
    o.auto_landmarks_min_subjects = a.auto_landmarks_min_subjects;
    o.landmarks_model = a.landmarks_model;

    // SIGINT / SIGTERM end the server cleanly: blocked here (inherited by every thread) and taken by
    // one thread with sigwait.
    sigset_t signals;
    sigemptyset(&signals);
    sigaddset(&signals, SIGINT);
    sigaddset(&signals, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &signals, nullptr);

    server::StationServer srv(o);
    const int port = srv.bind();
    const bool loopback = o.bind == "localhost" || o.bind == "::1" || o.bind.rfind("127.", 0) == 0;
    if (!loopback)
        std::cerr << "facestation serve: warning: " << o.bind << " is reachable beyond this machine over plain HTTP; the session cookies are "
                  << "marked Secure, so browsers keep them only over HTTPS: serve it behind a TLS proxy" << std::endl;
    std::cout << "facestation serve: listening on http://" << o.bind << ":" << port << "/" << (a.kiosk ? " (kiosk)" : "") << std::endl;
    std::thread waiter([&] {
        int sig = 0;
        sigwait(&signals, &sig);
        srv.stop();
    });
    srv.listen();
    pthread_kill(waiter.native_handle(), SIGTERM);
    waiter.join();
    progress("stopped");
}

void add_serve_command(CLI::App& app, int& exit_status) {
    auto a = std::make_shared<ServeArgs>();
    auto* cmd = app.add_subcommand("serve", "Serve the kiosk screen, the operator console, the JSON API, live events (SSE) and the "
                                            "camera preview (MJPEG)");
    cmd->add_flag("--kiosk", a->kiosk, "the kiosk screen (subject-facing) may start enrolments; / opens it");
    cmd->add_flag("--sim", a->sim, "the simulated station and simulated people");
    add_data_option(*cmd, a->data);
    cmd->add_option("--bind", a->bind, "address to listen on (loopback unless told otherwise)")->capture_default_str();
    cmd->add_option("--host-name", a->host_names,
                    "a further name browsers may reach the station by (a TLS proxy's public name); other Host headers get 400");
    cmd->add_option("--port", a->port, "port (0: any free one, printed)")->capture_default_str();
    cmd->add_option("--web", a->web, "the front end folder (default: ui/web of the source tree)");
    cmd->add_option("--modules", a->modules, "node_modules with three.js (default: .tools/node_modules of the source tree)");
    cmd->add_option("--consent", a->consent, "the consent text, JSON {\"en\": ..., \"pt\": ...} (default: ui/web/kiosk/consent.json)");
    cmd->add_option("--time-scale", a->time_scale, "real seconds per simulated device second")->capture_default_str();
    cmd->add_option("--countdown", a->countdown_s, "countdown before each scan, device seconds")->capture_default_str();
    cmd->add_option("--subject-seed", a->subject_seed, "the first simulated person")->capture_default_str();
    cmd->add_option("--sim-retake", a->sim_retake, "poses whose first attempt the simulated person spoils by blinking (a forced retake)");
    cmd->add_flag("--sim-still", a->sim_still, "the simulated person never moves, blinks or under-acts unless --sim-retake says so");
    cmd->add_option("--operator-wait", a->operator_wait_s, "seconds a pose out of attempts waits for the console before it is accepted anyway")
        ->capture_default_str();
    cmd->add_flag("--no-process", a->no_process, "leave processing jobs queued");
    cmd->add_option("--refine", a->refine, "the processing's refinement: none, nicp, flow or both (default: as `process`, nicp)");
    cmd->add_flag("--no-fleet-sync", a->no_fleet_sync,
                  "on a station in a fleet, do not send to the centre in the background (GET /api/fleet still shows the backlog)");
    cmd->add_option("--auto-landmarks", a->auto_landmarks,
                    "place the landmarks with the catalogue's landmarks model: auto (when one with enough subjects is there), on (required), off")
        ->capture_default_str();
    cmd->add_option("--auto-landmarks-min-subjects", a->auto_landmarks_min_subjects, "use a landmarks model only when trained on this many subjects")
        ->capture_default_str();
    cmd->add_option("--landmarks-model", a->landmarks_model, "the landmarks model's name (default: the newest)");
    cmd->callback([a, &exit_status] { exit_status = run_reporting_errors(false, [&] { run(*a); }); });
}
const bool kRegistered = register_command(add_serve_command);

}  // namespace
}  // namespace facestation::ui
