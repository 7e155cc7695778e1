// What every `facestation` subcommand shares: one-line errors or a JSON error object, exit statuses
// from the error code (STYLE.md section 10), progress lines on stderr.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "facestation/core/stats.h"

namespace facestation::ui {

// Runs `body`; on facestation::Error (or any std::exception) prints
//   facestation: <code>: <message>            (stderr), or
//   {"error":{"code":"...","message":"..."}}  (stdout, with json)
// and returns the exit status for the code. Returns 0 when body returns normally.
int run_reporting_errors(bool json, const std::function<void()>& body);

// Prints one progress line on stderr ("facestation: <what>") unless quiet.
void progress(const std::string& what, bool quiet = false);

nlohmann::json to_json(const DistanceStats& stats);

// The registry of subcommands: each adds itself to the app and sets the exit status when it runs.
void add_correspond_command(CLI::App& app, int& exit_status);

}  // namespace facestation::ui
