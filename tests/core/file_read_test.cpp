// read_whole_file: the bytes exactly (binary, empty), a missing file as kNotFound with the caller's
// message, and a read that fails (a directory opens but cannot be read) as kIo, not as an empty file.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "facestation/core/error.h"
#include "facestation/core/file_read.h"

namespace facestation {
namespace {

namespace fs = std::filesystem;

ErrorCode code_of(const fs::path& path, std::string* message = nullptr) {
    try {
        read_whole_file(path, "no such thing here");
    } catch (const Error& e) {
        if (message) *message = e.what();
        return e.code();
    }
    ADD_FAILURE() << path << " was read";
    return ErrorCode::kInternal;
}

TEST(FileRead, ReturnsTheBytesAndTellsMissingFromUnreadable) {
    const fs::path dir = fs::temp_directory_path() / ("facestation-file-read-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    std::string bytes("a\0b\r\n\xff", 6);
    std::ofstream(dir / "binary", std::ios::binary) << bytes;
    std::ofstream(dir / "empty", std::ios::binary).close();
    EXPECT_EQ(read_whole_file(dir / "binary", "x"), bytes);
    EXPECT_EQ(read_whole_file(dir / "empty", "x"), "");

    std::string message;
    EXPECT_EQ(code_of(dir / "missing", &message), ErrorCode::kNotFound);
    EXPECT_NE(message.find("no such thing here"), std::string::npos) << message;
    EXPECT_EQ(code_of(dir, &message), ErrorCode::kIo);
    EXPECT_NE(message.find(dir.string()), std::string::npos) << message;
    fs::remove_all(dir);
}

}  // namespace
}  // namespace facestation
