// The console display of station events (events.h): prompts and verdicts as lines, a progress bar on
// long steps (redrawn in place on a terminal, one line per step otherwise), or every event as a JSON
// line for programs. Internal to the ui library.
#pragma once

#include "facestation/capture/events.h"

namespace facestation::ui {

enum class ConsoleStyle { kHuman, kJsonLines, kQuiet };

// A sink printing to stdout (JSON lines) or stderr (human). kQuiet prints only errors.
capture::EventSink console_event_sink(ConsoleStyle style);

}  // namespace facestation::ui
