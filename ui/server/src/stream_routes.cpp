// The streams: the workflow's events as Server-Sent Events and the camera preview as MJPEG (and one
// JPEG), each ending with its session, a kiosk's scoped to its own person.
#include <algorithm>
#include <chrono>
#include <memory>


// Last (server_state.h): it includes httplib.
#include "server_state.h"

namespace facestation::server {

void StationServer::Impl::stream_routes() {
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
}

}  // namespace facestation::server
