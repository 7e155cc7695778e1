// The JSON form of a station event (capture/events.h), where events are written: the terminal's JSON
// lines (`enrol --json`) and the web server's event stream. One form for both, so that a program
// reading either sees the same fields.
#pragma once

#include <nlohmann/json.hpp>

#include "facestation/capture/events.h"

namespace facestation::ui {

// {"event": kind, "pose", "attempt", "step", "fraction" (kProgress), "seconds" (kCountdown),
//  "passed" (kQuality), "message", "detail": the typed detail's fields}; empty fields are left out.
nlohmann::json event_json(const capture::Event& event);

}  // namespace facestation::ui
