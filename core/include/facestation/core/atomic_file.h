// Writing a file so that it is either complete or absent: the bytes go to a temporary file beside
// the target, are flushed to disk, and the temporary is renamed over the target (then the folder is
// synced). A failure or a crash mid-write leaves no partial output behind.
#pragma once

#include <filesystem>
#include <string_view>

namespace facestation {

// Writes `bytes` to `path` atomically. Throws Error(kIo) naming the path on any failure.
void write_file_atomically(const std::filesystem::path& path, std::string_view bytes);

}  // namespace facestation
