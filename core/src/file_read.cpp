// read_whole_file: one binary read, failures reported by kind.
#include "facestation/core/file_read.h"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "facestation/core/error.h"

namespace facestation {

std::string read_whole_file(const std::filesystem::path& path, const std::string& missing_message) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw_error(ErrorCode::kNotFound, missing_message);
    std::ostringstream bytes;
    // An empty file makes `<< rdbuf()` set failbit on the output stream without being an error.
    if (in.peek() != std::ifstream::traits_type::eof()) bytes << in.rdbuf();
    if (in.bad() || bytes.bad()) throw_error(ErrorCode::kIo, "cannot read " + path.string() + ": " + std::strerror(errno));
    return bytes.str();
}

}  // namespace facestation
