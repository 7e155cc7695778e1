// The one exception family of FaceStation (STYLE.md section 5): every failure the caller does not
// control is a facestation::Error with a stable code, a message that says what and which, and whether
// a retry can cure it. CLI exit statuses and --json error objects are derived from code().
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

namespace facestation {

enum class ErrorCode {
    kNotFound,
    kInvalidArgument,
    kCorrupt,
    kIo,
    kTimeout,
    kDisconnected,
    kProtocol,
    kDevice,
    kBusy,
    kUnsupported,
    kCancelled,
    kInternal,
};

// Stable snake_case name of a code ("not_found", ...), as printed by the CLI and in JSON.
std::string_view error_code_name(ErrorCode code);

// Process exit status for a code: 2 for invalid_argument, 3 not_found, ... (README lists them).
int exit_status(ErrorCode code);

class Error : public std::runtime_error {
public:
    Error(ErrorCode code, const std::string& message);

    ErrorCode code() const noexcept { return code_; }
    // True for failures a retry may cure (timeouts, busy, a device that went away).
    bool recoverable() const noexcept;

private:
    ErrorCode code_;
};

// Convenience constructors so that throw sites read as sentences.
[[noreturn]] void throw_error(ErrorCode code, const std::string& message);

}  // namespace facestation
