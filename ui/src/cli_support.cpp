// Error reporting and small output helpers for the CLI.
#include "facestation/ui/cli_support.h"

#include <filesystem>
#include <iostream>
#include <vector>

#include "facestation/core/error.h"
#include "facestation/processing/pipeline.h"
#include "facestation/storage/data_dir.h"

namespace facestation::ui {

namespace {
std::vector<CommandAdder>& registry() {
    static std::vector<CommandAdder> adders;
    return adders;
}
}  // namespace

bool register_command(CommandAdder adder) {
    registry().push_back(std::move(adder));
    return true;
}

void add_registered_commands(CLI::App& app, int& exit_status) {
    for (const auto& add : registry()) add(app, exit_status);
}

int run_reporting_errors(bool json, const std::function<void()>& body) {
    std::string code, message;
    int status = 0;
    try {
        body();
        return 0;
    } catch (const Error& e) {
        code = std::string(error_code_name(e.code()));
        message = e.what();
        status = exit_status(e.code());
    } catch (const std::filesystem::filesystem_error& e) {
        // A folder that cannot be made or written (read-only, full, missing): the user's to fix, not ours.
        code = std::string(error_code_name(ErrorCode::kIo));
        message = e.what();
        status = exit_status(ErrorCode::kIo);
    } catch (const std::exception& e) {
        code = "internal";
        message = e.what();
        status = 1;
    }
    if (json) {
        std::cout << nlohmann::json{{"error", {{"code", code}, {"message", message}}}}.dump() << std::endl;
    } else {
        std::cerr << "facestation: " << code << ": " << message << std::endl;
    }
    return status;
}

void on_run(CLI::App& command, bool& json, const std::string& json_help, int& exit_status, std::function<void()> body) {
    command.add_flag("--json", json, json_help);
    command.callback([&json, &exit_status, body = std::move(body)] { exit_status = run_reporting_errors(json, body); });
}

CLI::Option* add_data_option(CLI::App& command, std::string& data) {
    return command.add_option("--data", data, "data directory (default: $FACESTATION_DATA, else the XDG data folder)");
}

std::filesystem::path data_dir_or_default(const std::string& data) {
    return data.empty() ? storage::default_data_dir() : std::filesystem::path(data);
}

void progress(const std::string& what, bool quiet) {
    if (!quiet) std::cerr << "facestation: " << what << std::endl;
}

nlohmann::json to_json(const DistanceStats& stats) {
    return {{"mean", stats.mean}, {"p95", stats.p95}, {"max", stats.max}};
}

processing::RefineMethod parse_refine_option(const std::string& text) {
    if (text.empty()) return processing::PipelineOptions{}.refine;
    const auto method = processing::parse_refine_method(text);
    if (!method) throw_error(ErrorCode::kInvalidArgument, "--refine takes none, nicp, flow or both, not \"" + text + "\"");
    return *method;
}

}  // namespace facestation::ui
