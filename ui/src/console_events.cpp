// console_event_sink(): how the terminal shows a station at work.
#include "console_events.h"

#include <unistd.h>

#include <cstdio>
#include <iostream>
#include <memory>
#include <mutex>

#include "facestation/ui/event_json.h"

namespace facestation::ui {

capture::EventSink console_event_sink(ConsoleStyle style) {
    struct State {
        std::mutex mutex;
        bool bar_open = false;
        bool tty = isatty(STDERR_FILENO) != 0;
    };
    auto state = std::make_shared<State>();
    return [style, state](const capture::Event& e) {
        using capture::EventKind;
        std::lock_guard lock(state->mutex);
        if (style == ConsoleStyle::kJsonLines) {
            std::cout << event_json(e).dump() << std::endl;
            return;
        }
        auto close_bar = [&] {
            if (state->bar_open) std::fputc('\n', stderr);
            state->bar_open = false;
        };
        if (style == ConsoleStyle::kQuiet) {
            if (e.kind == EventKind::kError) std::fprintf(stderr, "facestation: %s\n", e.message.c_str());
            return;
        }
        switch (e.kind) {
            case EventKind::kProgress: {
                if (e.step != "sweep") {
                    close_bar();
                    std::fprintf(stderr, "  %s\n", e.message.c_str());
                    break;
                }
                const int filled = static_cast<int>(e.fraction * 30.0 + 0.5);
                if (state->tty) {
                    std::fprintf(stderr, "\r  scanning %-11s [%-30s] %3d%%", e.pose.c_str(), std::string(static_cast<std::size_t>(filled), '#').c_str(),
                                 static_cast<int>(e.fraction * 100.0 + 0.5));
                    state->bar_open = true;
                } else if (e.fraction >= 1.0) {
                    std::fprintf(stderr, "  scanning %s [%s] 100%%\n", e.pose.c_str(), std::string(30, '#').c_str());
                }
                break;
            }
            case EventKind::kCountdown:
                close_bar();
                std::fprintf(stderr, "  %d...\n", e.seconds);
                break;
            case EventKind::kPrompt: {
                close_bar();
                const auto* prompt = std::get_if<capture::Prompt>(&e.detail);
                std::fprintf(stderr, "%s (attempt %d): %s / %s\n", e.pose.c_str(), e.attempt, prompt ? prompt->english.c_str() : "",
                             prompt ? prompt->portuguese.c_str() : "");
                break;
            }
            case EventKind::kQuality:
                close_bar();
                std::fprintf(stderr, "  %s %s\n", e.passed ? "[ok]" : "[retake]", e.message.c_str());
                break;
            case EventKind::kState:
                close_bar();
                if (e.step != "pose") std::fprintf(stderr, "-- %s\n", e.message.c_str());
                break;
            default:
                close_bar();
                std::fprintf(stderr, "%s\n", e.message.c_str());
        }
    };
}

}  // namespace facestation::ui
