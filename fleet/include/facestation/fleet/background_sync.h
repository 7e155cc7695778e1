// The uploader in the background of a station at work: a thread that calls
// sync_once() (fleet_sync.h) whenever it is woken (after each accepted capture or enrolment) and every
// `idle_poll` besides, with bounded exponential backoff after a failure, so the station keeps
// capturing whatever the link does. sync_once() records its errors in the outbox state, which
// `fleet status` and the web UI show; they never stop the station.
//
// stop() ends it cleanly: a final pass when something is pending, waited for at most
// `final_pass_budget`. A pass still running then is left to finish or to die with the process: every
// pass is crash-safe (an interrupted subject stays pending and is sent again), so that loses nothing.
//
// A station that has not joined a fleet (no DATA/fleet.json) starts no thread.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>

namespace facestation::fleet {

struct BackgroundSyncOptions {
    bool enabled = true;  // false: no thread even on a joined station (--no-fleet-sync)
    std::chrono::milliseconds first_backoff{500};  // after the first failure, doubling each time
    std::chrono::milliseconds max_backoff{30000};  // the cap
    std::chrono::milliseconds idle_poll{15000};    // a pass this often even when nobody wakes it (erasures from elsewhere)
    std::chrono::milliseconds debounce{300};       // wake-ups this close together make one pass
    std::chrono::milliseconds final_pass_budget{20000};
    std::function<void(const std::string&)> log;   // one line per failure and per recovery (no secrets)
};

// What the thread knows beyond fleet_status(): for the UI.
struct BackgroundSyncState {
    bool running = false;  // a thread exists (joined, not turned off)
    bool in_pass = false;
    std::int64_t passes = 0, failures = 0;
    int consecutive_failures = 0;
    std::int64_t subjects_sent = 0;
    std::int64_t next_retry_ms = 0;  // wall clock of the next attempt after a failure (0: none scheduled)
    std::string last_error;          // of the last pass, empty after a success
};

class BackgroundSync {
public:
    // Starts the thread when `data_dir` has joined a fleet and options.enabled; otherwise does nothing.
    BackgroundSync(std::filesystem::path data_dir, BackgroundSyncOptions options = {});
    ~BackgroundSync();  // stop()
    BackgroundSync(const BackgroundSync&) = delete;
    BackgroundSync& operator=(const BackgroundSync&) = delete;

    bool active() const;
    // Something was written: make a pass soon (a failure's backoff still applies). Never blocks.
    void wake();
    // The final pass (bounded), then the thread ends. Idempotent.
    void stop();
    BackgroundSyncState state() const;

private:
    struct Shared;
    std::shared_ptr<Shared> shared_;
};

}  // namespace facestation::fleet
