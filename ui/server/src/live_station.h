// Internal to the server: the one enrolment the station runs at a time (the kiosk's or the operator's),
// on the simulated station, with the console's overrides; the processing worker; the fleet's uploader
// in the background (storage/background_sync.h) when the station has joined a fleet; the camera preview.
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <thread>

#include "facestation/capture/events.h"
#include "facestation/capture/station.h"
#include "facestation/drivers/frame_source.h"
#include "facestation/fleet/background_sync.h"
#include "facestation/server/event_hub.h"
#include "facestation/server/station_server.h"

namespace facestation::sim {
class SimulatedSubject;
}

namespace facestation::server {

// JPEG frames of the camera preview, produced only while someone watches.
class PreviewHub {
public:
    explicit PreviewHub(int fps);
    ~PreviewHub();
    void start();
    void stop();
    // The person in front of the simulated camera (nullptr: nobody; an empty head rest is shown), and
    // the catalogue subject they are (0: nobody). Every frame carries the subject of the scene it was
    // made from (0: the empty head rest); frames still made from the previous person's scene after a
    // change carry -1 (nobody's).
    void set_subject(std::shared_ptr<sim::SimulatedSubject> subject, std::int64_t owner);
    // Waits up to `wait` for a frame newer than `after`; returns its sequence number (0: none) and
    // sets `owner` to the subject it shows.
    std::uint64_t next_frame(std::uint64_t after, std::chrono::milliseconds wait, std::string& jpeg, std::int64_t& owner);
    void watch(int delta);  // a client starts (+1) or stops (-1) watching
    std::uint64_t frames() const;

private:
    void run();
    void refresh_scene();
    int fps_;
    std::atomic<bool> stopping_{false};
    std::atomic<int> watchers_{0};
    mutable std::mutex mutex_;
    std::condition_variable cv_;
    std::string jpeg_;
    std::uint64_t seq_ = 0;
    std::int64_t jpeg_owner_ = 0;                 // the subject jpeg_ shows
    std::shared_ptr<sim::SimulatedSubject> subject_;
    std::int64_t subject_owner_ = 0;
    std::shared_ptr<drivers::ScanImages> scene_;  // the picture the simulated camera sees now
    std::int64_t scene_owner_ = 0;                // whom scene_ shows (-1: someone who has left)
    std::thread thread_, scene_thread_;
};

enum class LiveDecision { kAcceptAnyway, kRetake, kSkip, kAbort };

class LiveStation {
public:
    // Closes the enrolments a previous server left unfinished (it was killed or the machine stopped):
    // their open sessions are marked aborted, the captures taken are kept, their state files go, and
    // status() lists them ("interrupted") for the console.
    LiveStation(const ServerOptions& options, EventHub& hub, PreviewHub& preview);
    ~LiveStation();

    // Starts the enrolment of `subject` (consent for `purposes` recorded by the station). Throws
    // Error(kBusy) while another runs.
    void start(std::int64_t subject, bool kiosk, const std::string& operator_name, const std::vector<std::string>& purposes);
    // An override from the console. Throws Error(kInvalidArgument) when there is nothing to decide
    // (accept anyway / skip need a pose out of attempts; abort needs a running enrolment).
    void decide(LiveDecision decision);
    nlohmann::json status() const;
    bool running() const;
    std::int64_t subject() const;
    // Processing: run queued jobs now.
    void kick_processing();
    // Something was written (a capture, a result, an erasure): the uploader makes a pass soon.
    void wake_fleet_sync();
    bool fleet_sync_active() const { return fleet_sync_.active(); }
    fleet::BackgroundSyncState fleet_sync_state() const { return fleet_sync_.state(); }
    void shutdown();

private:
    void run_enrolment(std::int64_t subject, bool kiosk, std::string operator_name, std::vector<std::string> purposes);
    void close_interrupted_enrolments();
    void processing_loop();
    void on_event(const capture::Event& e, std::int64_t subject);

    const ServerOptions& options_;
    EventHub& hub_;
    PreviewHub& preview_;
    mutable std::mutex mutex_;
    std::condition_variable cv_;
    bool running_ = false, awaiting_ = false, abort_requested_ = false, stopping_ = false;
    std::optional<LiveDecision> decision_;
    std::int64_t subject_ = 0;
    std::uint64_t enrolments_ = 0;
    nlohmann::json state_ = nlohmann::json::object();
    std::deque<nlohmann::json> faults_;
    nlohmann::json interrupted_ = nlohmann::json::array();
    // How long the last processing jobs took (ms), for the kiosk's estimate while a face is built.
    std::deque<std::int64_t> processing_ms_;
    std::map<std::int64_t, std::chrono::steady_clock::time_point> processing_started_;
    std::map<std::string, std::string> devices_;
    std::thread thread_;
    // processing worker
    std::mutex job_mutex_;
    std::condition_variable job_cv_;
    bool kicked_ = false;
    std::thread worker_;
    capture::EventBus processing_events_;
    // Last: constructed after everything it may wake, stopped (final pass) in shutdown().
    fleet::BackgroundSync fleet_sync_;
};

}  // namespace facestation::server
