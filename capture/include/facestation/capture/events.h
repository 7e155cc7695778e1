// What the station tells the people in front of it: structured events (a prompt, a countdown tick,
// progress of a long step, a quality verdict, an operator decision, an error, landmarks that need
// review) emitted to any number of sinks. The console (`facestation enrol`) prints them, the web UI
// streams them, the simulated person listens to the prompts, and tests record them. An event's detail
// is typed (EventDetail); its JSON form is made where events are written (ui's event_json.h).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "facestation/capture/enrolment.h"
#include "facestation/processing/capture_quality.h"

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

// kProgress "landmarks" at the start of an enrolment: who places the landmarks.
struct LandmarkPlacement {
    bool automatic = false;
    std::int64_t model = 0;     // automatic: the landmarks model's id, name and training subjects
    std::string name;
    std::size_t subjects = 0;
};

// kError "resume": the acknowledged poses the catalogue lost, taken again.
struct LostPoses {
    std::vector<std::string> poses;
};

// kLandmarkReview: an automatic fit that is unsure (or failed: `fallback`) and who reviews it.
struct LandmarkReviewRequest {
    std::string reviewer;              // "operator" (now) or "later"
    bool fallback = false;             // the fit failed (no face found): the operator places the landmarks
    std::vector<std::string> reasons;
    // Not for a fallback:
    double overall_confidence = 0.0;   // [0, 1]
    std::vector<double> confidence;    // per landmark, [0, 1]
    std::int64_t model = 0;            // the landmarks model that made the fit
    Prompt prompt;                     // what the screen asks (English, Portuguese)
};

// kQuality: the capture stored and every check's result.
struct QualityVerdict {
    std::int64_t capture = 0;
    std::vector<processing::QualityCheck> checks;
};

// kProcessing: the job and its subject; when it ended, how long the pipeline took.
struct JobProgress {
    std::int64_t job = 0;
    std::int64_t subject = 0;
    std::optional<double> total_ms;
};

// What an event carries beyond its common fields; which one goes with which kind is said above each
// type (kPrompt: the Prompt).
using EventDetail = std::variant<std::monostate, Prompt, LandmarkPlacement, LostPoses, LandmarkReviewRequest, QualityVerdict, JobProgress>;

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
    EventDetail detail;    // the rest (prompt texts, quality figures, ...)
};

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
