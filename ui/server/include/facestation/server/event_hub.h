// The station's events on their way to browsers: every event gets a sequence
// number and the engine's emit time, and is kept in a bounded ring so that each Server-Sent Events
// client reads at its own pace from its own position (Last-Event-ID on reconnect): a slow client
// never slows the station or the others, and loses nothing unless it falls more than `capacity`
// events behind, in which case it is told so (a "gap" event) instead of silently missing some.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace facestation::server {

struct HubEvent {
    std::uint64_t seq = 0;
    std::int64_t subject = 0;   // the subject concerned (0: station-wide)
    bool kiosk_visible = false; // a kiosk sees only its own subject's enrolment events
    std::string data;           // the JSON text sent
};

class EventHub {
public:
    explicit EventHub(std::size_t capacity = 4096) : capacity_(capacity) {}

    // Adds "seq" and "ts_us" (system clock, microseconds: the engine's emit time) to `event`.
    std::uint64_t publish(nlohmann::json event, std::int64_t subject, bool kiosk_visible);

    // The events after `after` (all kept ones when it is older than the ring), waiting up to
    // `wait` for one when there is none yet. `gap` is set when events after `after` were dropped.
    std::vector<HubEvent> since(std::uint64_t after, std::chrono::milliseconds wait, bool& gap);
    std::uint64_t last_seq() const;
    std::size_t capacity() const { return capacity_; }
    // Wakes every waiting reader once, with or without a new event: a session ended (logout, expiry),
    // so each stream re-checks its own before it sends anything more.
    void wake_readers();
    // Wakes every waiting reader for good (server shutdown).
    void close();
    bool closed() const;

private:
    const std::size_t capacity_;
    mutable std::mutex mutex_;
    std::condition_variable cv_;
    std::deque<HubEvent> ring_;
    std::uint64_t next_ = 1, wakes_ = 0;
    bool closed_ = false;
};

std::int64_t wall_clock_us();

}  // namespace facestation::server
