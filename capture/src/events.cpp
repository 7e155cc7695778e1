// EventBus and the names of event kinds (events.h).
#include "facestation/capture/events.h"

#include <cstdio>
#include <exception>

namespace facestation::capture {

std::string_view event_kind_name(EventKind kind) {
    switch (kind) {
        case EventKind::kState: return "state";
        case EventKind::kPrompt: return "prompt";
        case EventKind::kCountdown: return "countdown";
        case EventKind::kProgress: return "progress";
        case EventKind::kQuality: return "quality";
        case EventKind::kOperator: return "operator";
        case EventKind::kError: return "error";
        case EventKind::kProcessing: return "processing";
        case EventKind::kLandmarkReview: return "landmark_review";
    }
    return "?";
}

void EventBus::subscribe(EventSink sink) {
    std::lock_guard lock(mutex_);
    sinks_.push_back(std::move(sink));
}

void EventBus::emit(const Event& event) const {
    std::vector<EventSink> sinks;
    {
        std::lock_guard lock(mutex_);
        sinks = sinks_;
    }
    for (const auto& sink : sinks) {
        try {
            sink(event);
        } catch (const std::exception& e) {
            std::fprintf(stderr, "facestation: an event display failed: %s\n", e.what());
        }
    }
}

}  // namespace facestation::capture
