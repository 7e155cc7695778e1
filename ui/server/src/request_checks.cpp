// The checks before any route (StationServer::Impl::check_request): the Host must name the address
// served and an Origin be the station's own, and the numeric parameters must be numbers (a 400 naming
// the parameter, never a failed conversion's 500).
#include <arpa/inet.h>
#include <unistd.h>

#include <charconv>
#include <cmath>

#include "server_state.h"

namespace facestation::server {

namespace {

std::optional<double> parse_number(const std::string& text) {
    double v = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (text.empty() || ec != std::errc() || end != text.data() + text.size() || !std::isfinite(v)) return std::nullopt;
    return v;
}

bool is_ip_literal(const std::string& host) {
    unsigned char buf[16];
    if (host.size() > 2 && host.front() == '[' && host.back() == ']') return inet_pton(AF_INET6, host.substr(1, host.size() - 2).c_str(), buf) == 1;
    return inet_pton(AF_INET, host.c_str(), buf) == 1;
}

}  // namespace

// The Host a request names must be the address served (a page of another site reaching the
// station through DNS rebinding names its own); the port must be ours.
bool StationServer::Impl::host_allowed(const std::string& host) const {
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

// Before any route: the Host and Origin must be the station's own, and the numeric query
// parameters numbers (a 400 naming the parameter, never a failed conversion's 500).
bool StationServer::Impl::check_request(const httplib::Request& req, httplib::Response& res) const {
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

}  // namespace facestation::server
