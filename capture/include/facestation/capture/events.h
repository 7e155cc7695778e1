// What the station tells the people in front of it: structured events (a prompt, a
// countdown tick, progress of a long step, a quality verdict, an operator decision, an error, landmarks
// that need review) emitted
// to any number of sinks. The console (`facestation enrol`) prints them, the web UI streams them, the
// simulated person listens to the prompts, and tests record them.
#pragma once

#include <functional>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace facestation::capture {

enum class EventKind {
    kState,       // the enrolment moved to another step
    kPrompt,      // what the person is asked to do (pose, English, Portuguese, example image)
    kCountdown,   // seconds left before the scan
    kProgress,    // a long step: `fraction` 0..1 of `step` ("sweep", "transfer", "processing")
    kQuality,     // a capture's verdict and the reasons of a rejection
    kOperator,    // the operator's decision (accept anyway, skip, abort, redo)
    kError,       // something failed; `message` says what and what to do
    kProcessing,  // a processing job started or finished
    kLandmarkReview,  // an automatic landmark fit is unsure: reasons, confidences, who reviews (operator or later)
};
std::string_view event_kind_name(EventKind kind);  // "state", "prompt", ...

struct Event {
    explicit Event(EventKind k = EventKind::kState) : kind(k) {}

    EventKind kind;
    std::string pose;      // the pose concerned, if any
    int attempt = 0;       // the attempt concerned, if any
    std::string step;      // kProgress: which step; kState: the step entered
    double fraction = 0.0; // kProgress
    int seconds = 0;       // kCountdown
    bool passed = false;   // kQuality
    std::string message;   // human-readable, one line
    nlohmann::json detail = nlohmann::json::object();  // the rest (prompt texts, quality figures, ...)
};

nlohmann::json to_json(const Event& event);

using EventSink = std::function<void(const Event&)>;

// Fan-out to the subscribed sinks, in subscription order. Thread-safe; a sink that throws is reported
// on stderr and does not stop the others (a broken display must not stop a capture).
class EventBus {
public:
    void subscribe(EventSink sink);
    void emit(const Event& event) const;

private:
    mutable std::mutex mutex_;
    std::vector<EventSink> sinks_;
};

}  // namespace facestation::capture
