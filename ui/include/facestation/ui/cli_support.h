// What every `facestation` subcommand shares: one-line errors or a JSON error object, exit statuses
// from the error code (STYLE.md section 10), progress lines on stderr.
#pragma once

#include <CLI/CLI.hpp>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "facestation/core/stats.h"
#include "facestation/processing/nonrigid_refinement.h"

namespace facestation::ui {

// Runs `body`; on facestation::Error (or any std::exception) prints
//   facestation: <code>: <message>            (stderr), or
//   {"error":{"code":"...","message":"..."}}  (stdout, with json)
// and returns the exit status for the code. Returns 0 when body returns normally.
int run_reporting_errors(bool json, const std::function<void()>& body);

// Adds --json (described by `json_help`) to `command` and makes its callback run `body` through
// run_reporting_errors, storing the exit status: the ending every subcommand shares.
void on_run(CLI::App& command, bool& json, const std::string& json_help, int& exit_status, std::function<void()> body);

// Adds --data with the help every command gives it (see data_dir_or_default).
CLI::Option* add_data_option(CLI::App& command, std::string& data);

// Prints one progress line on stderr ("facestation: <what>") unless quiet.
void progress(const std::string& what, bool quiet = false);

nlohmann::json to_json(const DistanceStats& stats);

// --data as given, else storage::default_data_dir() ($FACESTATION_DATA, else the XDG data folder).
std::filesystem::path data_dir_or_default(const std::string& data);

// A --refine value: none, nicp, flow or both; empty is the pipeline's default (PipelineOptions::refine),
// so that every command that processes (process, enrol, serve, fleet submit) defaults alike. Throws
// Error(kInvalidArgument) naming the bad value.
processing::RefineMethod parse_refine_option(const std::string& text);

// The registry of subcommands. A command file registers a function that adds its subcommand to the
// app and, when the subcommand runs, stores its exit status:
//   static const bool kRegistered = register_command([](CLI::App& app, int& status) { ... });
using CommandAdder = std::function<void(CLI::App& app, int& exit_status)>;
bool register_command(CommandAdder adder);
// Adds every registered subcommand (in registration order within a file; files in link order).
void add_registered_commands(CLI::App& app, int& exit_status);

}  // namespace facestation::ui
