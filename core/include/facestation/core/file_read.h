// Reading a whole file into memory, with the two failures told apart: a file that cannot be opened
// (kNotFound, with the caller's words for what was missing) and a read that fails part-way (kIo), which
// a bare `stream << rdbuf()` would pass off as a short file.
#pragma once

#include <filesystem>
#include <string>

namespace facestation {

// The bytes of `path`. Throws Error(kNotFound) with `missing_message` when it cannot be opened, and
// Error(kIo) naming the path when reading it fails.
std::string read_whole_file(const std::filesystem::path& path, const std::string& missing_message);

}  // namespace facestation
