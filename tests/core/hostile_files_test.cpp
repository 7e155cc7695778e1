// Hostile and damaged files: every size a reader takes from a file is checked (for overflow, against
// the stated limits and against the bytes present) before anything is allocated. The crafted files are
// the ones that once corrupted the heap or allocated gigabytes; each must give one precise Error, and
// the reader's memory peak on a hostile header stays small (measured in a child process).
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>

#include "facestation/core/error.h"
#include "facestation/core/image_io.h"
#include "facestation/core/mesh_io.h"
#include "facestation/core/range_image_io.h"

using namespace facestation;
namespace fs = std::filesystem;

namespace {

class HostileFiles : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() / ("fs_hostile_" + std::to_string(::getpid()));
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }
    fs::path file(const std::string& name, const std::string& bytes) {
        const fs::path p = dir_ / name;
        std::ofstream(p, std::ios::binary) << bytes;
        return p;
    }
    fs::path dir_;
};

// The code and message of what `f` throws; fails the test when it returns or throws anything else.
std::pair<ErrorCode, std::string> error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return {e.code(), e.what()};
    } catch (const std::exception& e) {
        ADD_FAILURE() << "not a facestation::Error: " << e.what();
        return {ErrorCode::kInternal, e.what()};
    }
    ADD_FAILURE() << "accepted";
    return {ErrorCode::kInternal, ""};
}

// A binary PLY header with xyz floats and a triangle list, padded with body bytes to `total` bytes.
std::string ply(const std::string& format, const std::string& vertex_count, std::size_t total, const std::string& face_count = "1") {
    std::string s = "ply\nformat " + format + " 1.0\nelement vertex " + vertex_count +
                    "\nproperty float x\nproperty float y\nproperty float z\nelement face " + face_count +
                    "\nproperty list uchar int vertex_indices\nend_header\n";
    while (s.size() < total) s += format == "ascii" ? "1 " : std::string(1, '\x01');
    if (s.size() > total) s.resize(total);
    return s;
}

// Peak resident memory (MiB) of a child process that runs `f`, and whether `f` threw a facestation::Error.
std::pair<double, bool> peak_mib_in_child(const std::function<void()>& f) {
    const pid_t pid = ::fork();
    if (pid == 0) {
        int status = 2;
        try {
            f();
        } catch (const Error&) {
            status = 0;
        } catch (...) {
            status = 3;
        }
        ::_exit(status);
    }
    int status = 0;
    rusage usage{};
    ::wait4(pid, &status, 0, &usage);
    return {static_cast<double>(usage.ru_maxrss) / 1024.0, WIFEXITED(status) && WEXITSTATUS(status) == 0};
}

}  // namespace

TEST_F(HostileFiles, PlyWhoseVertexCountWrapsWhenTripledIsRefused) {
    // 6148914691236517206 * 3 wraps to 2 in 64 bits: the reader once allocated 2 doubles and wrote past them.
    for (const std::string format : {"binary_little_endian", "ascii"}) {
        const std::string bytes = ply(format, "6148914691236517206", 307);
        ASSERT_EQ(bytes.size(), 307u);
        const auto p = file("wrap.ply", bytes);
        const auto [code, message] = error_of([&] { read_mesh(p); });
        EXPECT_EQ(code, ErrorCode::kInvalidArgument) << message;
        EXPECT_NE(message.find("6148914691236517206 vertices, more than the limit of 20000000"), std::string::npos) << message;
        EXPECT_EQ(message.find('\n'), std::string::npos);
        // Also as the neutral the correspondence refinement reads, and from memory as an archive does.
        EXPECT_EQ(error_of([&] { decode_mesh(bytes, MeshFormat::kPly, "archive wrap.ply"); }).first, ErrorCode::kInvalidArgument);
    }
}

TEST_F(HostileFiles, PlyDeclaringMoreThanItsBodyHoldsIsRefusedBeforeAllocating) {
    // 10 million vertices (within the limit) declared in a 1.4 KB file: once 3.5 GB and 11 s before "truncated".
    for (const std::string format : {"binary_little_endian", "ascii"}) {
        const auto p = file("big.ply", ply(format, "10000000", 1400));
        const auto [code, message] = error_of([&] { read_mesh(p); });
        EXPECT_EQ(code, ErrorCode::kCorrupt) << message;
        EXPECT_NE(message.find("truncated: the header declares at least"), std::string::npos) << message;
        const auto [peak, threw] = peak_mib_in_child([&] { read_mesh(p); });
        EXPECT_TRUE(threw);
        EXPECT_LT(peak, 100.0) << "reading a 1.4 KB hostile header peaked at " << peak << " MiB";
        RecordProperty("peak_mib_" + format, std::to_string(peak));  // the figure (--gtest_output=json)
    }
    // 150 million: above the limit, refused from the header alone.
    const auto p = file("huge.ply", ply("binary_little_endian", "150000000", 1400));
    EXPECT_EQ(error_of([&] { read_mesh(p); }).first, ErrorCode::kInvalidArgument);
    const auto [peak, threw] = peak_mib_in_child([&] { read_mesh(p); });
    EXPECT_TRUE(threw);
    EXPECT_LT(peak, 100.0);
    RecordProperty("peak_mib_above_limit", std::to_string(peak));
    // 10^12 and counts that do not fit 64 bits.
    EXPECT_EQ(error_of([&] { read_mesh(file("tera.ply", ply("ascii", "1000000000000", 300))); }).first, ErrorCode::kInvalidArgument);
    EXPECT_EQ(error_of([&] { read_mesh(file("wide.ply", ply("ascii", "99999999999999999999", 300))); }).first, ErrorCode::kCorrupt);
    EXPECT_EQ(error_of([&] { read_mesh(file("neg.ply", ply("ascii", "-3", 300))); }).first, ErrorCode::kCorrupt);
    // Faces too, and their product with the per-face size.
    EXPECT_EQ(error_of([&] { read_mesh(file("faces.ply", ply("binary_little_endian", "3", 400, "30000000"))); }).first, ErrorCode::kCorrupt);
    EXPECT_EQ(error_of([&] { read_mesh(file("faces2.ply", ply("binary_little_endian", "3", 400, "6148914691236517206"))); }).first,
              ErrorCode::kInvalidArgument);
}

TEST_F(HostileFiles, PlyListLengthsIndicesAndColoursOutOfRangeAreCorrupt) {
    const std::string head =
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
    EXPECT_EQ(read_mesh(file("ok.ply", head + "3 0 1 2\n")).F.rows(), 1);
    // An index beyond int, a negative one, a fractional one: each once cast without a check.
    EXPECT_EQ(error_of([&] { read_mesh(file("i1.ply", head + "3 0 1 4294967295\n")); }).first, ErrorCode::kCorrupt);
    EXPECT_EQ(error_of([&] { read_mesh(file("i2.ply", head + "3 0 1 -1\n")); }).first, ErrorCode::kCorrupt);
    EXPECT_EQ(error_of([&] { read_mesh(file("i3.ply", head + "3 0 1 1.5\n")); }).first, ErrorCode::kCorrupt);
    EXPECT_EQ(error_of([&] { read_mesh(file("i4.ply", head + "3 0 1 1e300\n")); }).first, ErrorCode::kCorrupt);
    // A float list length is not a length.
    const std::string float_list =
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 1\nproperty list float int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
    EXPECT_EQ(error_of([&] { read_mesh(file("fl.ply", float_list)); }).first, ErrorCode::kCorrupt);
    // A colour outside a byte.
    const std::string colour =
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        "property int red\nproperty int green\nproperty int blue\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0 1 2 3\n1 0 0 4 5 6\n0 1 0 7 8 300\n3 0 1 2\n";
    EXPECT_EQ(error_of([&] { read_mesh(file("c.ply", colour)); }).first, ErrorCode::kCorrupt);
    // An element declared twice, and a huge list in an unknown element.
    EXPECT_EQ(error_of([&] {
                  read_mesh(file("twice.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nelement vertex 1\nproperty float x\nend_header\n1\n1\n"));
              }).first,
              ErrorCode::kCorrupt);
    const std::string edge =
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        "element edge 1\nproperty list uint int ends\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n4000000000 1\n3 0 1 2\n";
    EXPECT_EQ(error_of([&] { read_mesh(file("edge.ply", edge)); }).first, ErrorCode::kCorrupt);
}

TEST_F(HostileFiles, ObjIndicesBeyondIntAndBeforeTheFirstVertexAreCorrupt) {
    const std::string v = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    EXPECT_EQ(read_mesh(file("ok.obj", v + "f 1 2 3\n")).F.rows(), 1);
    EXPECT_EQ(error_of([&] { read_mesh(file("a.obj", v + "f 1 2 99999999999999999999\n")); }).first, ErrorCode::kCorrupt);
    EXPECT_EQ(error_of([&] { read_mesh(file("b.obj", v + "f 1 2 4294967297\n")); }).first, ErrorCode::kCorrupt);
    EXPECT_EQ(error_of([&] { read_mesh(file("c.obj", v + "f -1 -2 -9\n")); }).first, ErrorCode::kCorrupt);
    EXPECT_EQ(error_of([&] { read_mesh(file("d.obj", v + "f 1 2 4\n")); }).first, ErrorCode::kCorrupt);
}

TEST_F(HostileFiles, RangeImageSizeIsCheckedAgainstTheBody) {
    RangeImage im;
    im.width = 2;
    im.height = 1;
    im.xyz = {0, 0, 1, 0, 0, 2};
    im.valid = {1, 1};
    const std::string good = encode_range_image(im);
    EXPECT_EQ(decode_range_image(good, "good").width, 2);
    // 65536 x 65536 declared (its product once overflowed 32 bits); the largest side with a short body.
    std::string huge = good;
    const std::uint32_t big = 65536, side = 16384;
    std::memcpy(huge.data() + 8, &big, 4);
    std::memcpy(huge.data() + 12, &big, 4);
    EXPECT_EQ(error_of([&] { decode_range_image(huge, "huge"); }).first, ErrorCode::kCorrupt);
    std::string wide = good;
    std::memcpy(wide.data() + 8, &side, 4);
    std::memcpy(wide.data() + 12, &side, 4);
    const auto [code, message] = error_of([&] { decode_range_image(wide, "wide"); });
    EXPECT_EQ(code, ErrorCode::kCorrupt);
    EXPECT_NE(message.find("needs 3489660944 bytes, the file holds 42"), std::string::npos) << message;
    EXPECT_EQ(error_of([&] { decode_range_image(good.substr(0, 20), "short"); }).first, ErrorCode::kCorrupt);
    EXPECT_EQ(error_of([&] { decode_range_image(std::string(10, 'x'), "tiny"); }).first, ErrorCode::kCorrupt);
}

TEST_F(HostileFiles, ImageDimensionsAreCheckedBeforeDecoding) {
    ColourImage small;
    small.width = 4;
    small.height = 3;
    small.rgb.assign(4 * 3 * 3, 128);
    std::string png = encode_png(small);
    EXPECT_EQ(decode_png(png, "small").width, 4);
    // The same PNG claiming 30000 x 30000 in its IHDR: OpenCV would allocate 2.7 GB before finding
    // that the data is missing.
    std::string huge = png;
    const unsigned char dims[8] = {0, 0, 0x75, 0x30, 0, 0, 0x75, 0x30};
    std::memcpy(huge.data() + 16, dims, 8);
    const auto [code, message] = error_of([&] { decode_png(huge, "huge.png"); });
    EXPECT_EQ(code, ErrorCode::kInvalidArgument) << message;
    EXPECT_NE(message.find("30000 x 30000"), std::string::npos) << message;
    const auto [peak, threw] = peak_mib_in_child([&] { decode_png(huge, "huge.png"); });
    EXPECT_TRUE(threw);
    EXPECT_LT(peak, 100.0);
    RecordProperty("peak_mib_png", std::to_string(peak));
    // 10000 x 10000 (within a side, above the pixel limit), a zero side, a file that is no image.
    const unsigned char mid[8] = {0, 0, 0x27, 0x10, 0, 0, 0x27, 0x10};
    std::memcpy(huge.data() + 16, mid, 8);
    EXPECT_EQ(error_of([&] { decode_png(huge, "mid.png"); }).first, ErrorCode::kInvalidArgument);
    const unsigned char zero[8] = {0, 0, 0, 0, 0, 0, 0, 4};
    std::memcpy(huge.data() + 16, zero, 8);
    EXPECT_EQ(error_of([&] { decode_png(huge, "zero.png"); }).first, ErrorCode::kCorrupt);
    EXPECT_EQ(error_of([&] { decode_png("GIF89a....", "x.gif"); }).first, ErrorCode::kCorrupt);
    EXPECT_EQ(error_of([&] { read_png(file("cut.png", png.substr(0, 30))); }).first, ErrorCode::kCorrupt);
}
