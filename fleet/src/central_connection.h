// Internal to fleet/: the one way a libpqxx client of the central catalogue connects (a URL with
// no password, libpq's connect timeout appended) and turns libpqxx's exceptions into
// facestation::Error, shared by central_catalogue.cpp and central_fetch.cpp.
#pragma once

#include <string>

namespace facestation::fleet::detail {

// The libpq connection string for `url` (postgresql://... or key=value) with connect_timeout set.
// Throws Error(kInvalidArgument) when the URL carries a password.
std::string central_conninfo(const std::string& url, int connect_timeout_s);

// Inside a catch block: rethrows the current exception as Error, prefixed by `what`, on one line
// (kDisconnected for a lost or refused connection, kIo for any other failure).
[[noreturn]] void rethrow_pq(const std::string& what);

// `message` on one line: libpq's messages run over several (newlines and tabs become single spaces).
std::string one_line(std::string message);

}  // namespace facestation::fleet::detail
