// Error reporting and small output helpers for the CLI.
#include "facestation/ui/cli_support.h"

#include <iostream>

#include "facestation/core/error.h"

namespace facestation::ui {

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

void progress(const std::string& what, bool quiet) {
    if (!quiet) std::cerr << "facestation: " << what << std::endl;
}

nlohmann::json to_json(const DistanceStats& stats) {
    return {{"mean", stats.mean}, {"p95", stats.p95}, {"max", stats.max}};
}

}  // namespace facestation::ui
