// StationServer (station_server.h): the server's setup, its route table (one registration per
// resource, each in <resource>_routes.cpp; the shared state and access rules in server_state.h) and
// its life: bind, listen, stop.
#include "facestation/server/station_server.h"

#include <sys/socket.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "facestation/core/error.h"
// Last (server_state.h): it includes httplib.
#include "server_state.h"

namespace facestation::server {

StationServer::Impl::Impl(ServerOptions o)
    : options(std::move(o)),
      accounts(OperatorAccounts::file_in(options.data_dir)),
      account_limit(options.login_max_failures, std::chrono::minutes(15), std::chrono::seconds(options.login_lockout_s)),
      address_limit(options.login_address_budget, std::chrono::minutes(15), std::chrono::minutes(15)),
      hashing(options.login_hash_slots, options.login_hash_queue),
      sessions(std::chrono::minutes(30), static_cast<std::size_t>(options.max_kiosk_sessions)),
      preview(options.preview_fps),
      live(options, hub, preview) {}

// Patterns are matched whole (std::regex_match), so the order below is the reading order only.
void StationServer::Impl::routes() {
    static_routes();
    session_routes();
    kiosk_routes();
    station_routes();
    stream_routes();
    subject_routes();
    capture_routes();
    landmark_routes();
    face_routes();
    speech_routes();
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
