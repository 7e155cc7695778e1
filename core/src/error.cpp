// Names, exit statuses and recoverability of the error codes.
#include "facestation/core/error.h"

namespace facestation {

std::string_view error_code_name(ErrorCode code) {
    switch (code) {
        case ErrorCode::kNotFound: return "not_found";
        case ErrorCode::kInvalidArgument: return "invalid_argument";
        case ErrorCode::kCorrupt: return "corrupt";
        case ErrorCode::kIo: return "io";
        case ErrorCode::kTimeout: return "timeout";
        case ErrorCode::kDisconnected: return "disconnected";
        case ErrorCode::kProtocol: return "protocol";
        case ErrorCode::kDevice: return "device";
        case ErrorCode::kBusy: return "busy";
        case ErrorCode::kUnsupported: return "unsupported";
        case ErrorCode::kCancelled: return "cancelled";
        case ErrorCode::kInternal: return "internal";
    }
    return "internal";
}

int exit_status(ErrorCode code) {
    // 1 stays free for "unexpected failure"; CLI11 usage errors also exit with 2 like invalid_argument.
    switch (code) {
        case ErrorCode::kInvalidArgument: return 2;
        case ErrorCode::kNotFound: return 3;
        case ErrorCode::kCorrupt: return 4;
        case ErrorCode::kIo: return 5;
        case ErrorCode::kTimeout: return 6;
        case ErrorCode::kDisconnected: return 7;
        case ErrorCode::kProtocol: return 8;
        case ErrorCode::kDevice: return 9;
        case ErrorCode::kBusy: return 10;
        case ErrorCode::kUnsupported: return 11;
        case ErrorCode::kCancelled: return 12;
        case ErrorCode::kInternal: return 13;
    }
    return 13;
}

Error::Error(ErrorCode code, const std::string& message) : std::runtime_error(message), code_(code) {}

bool Error::recoverable() const noexcept {
    return code_ == ErrorCode::kTimeout || code_ == ErrorCode::kBusy || code_ == ErrorCode::kDisconnected;
}

void throw_error(ErrorCode code, const std::string& message) { throw Error(code, message); }

}  // namespace facestation
