// PLY/OBJ reading and writing: round trips, and precise errors for every kind of bad file.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "facestation/core/error.h"
#include "facestation/core/mesh_io.h"

using namespace facestation;
namespace fs = std::filesystem;

namespace {

Mesh two_triangles() {
    Mesh m;
    m.V.resize(4, 3);
    m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0.5;
    m.F.resize(2, 3);
    m.F << 0, 1, 2, 1, 3, 2;
    m.colours.resize(4, 3);
    m.colours << 255, 0, 0, 0, 255, 0, 0, 0, 255, 10, 20, 30;
    m.uv.resize(4, 2);
    m.uv << 0, 0, 1, 0, 0, 1, 1, 1;
    return m;
}

class MeshIo : public ::testing::Test {
protected:
    void SetUp() override { dir_ = fs::temp_directory_path() / ("fs_meshio_" + std::to_string(::getpid())); fs::create_directories(dir_); }
    void TearDown() override { fs::remove_all(dir_); }
    fs::path file(const std::string& name, const std::string& text) {
        const fs::path p = dir_ / name;
        std::ofstream(p, std::ios::binary) << text;
        return p;
    }
    ErrorCode code_of(const fs::path& p) {
        try {
            read_mesh(p);
        } catch (const Error& e) {
            return e.code();
        }
        ADD_FAILURE() << p << " was accepted";
        return ErrorCode::kInternal;
    }
    fs::path dir_;
};

const char* kHeader =
    "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
    "element face 1\nproperty list uchar int vertex_indices\nend_header\n";

}  // namespace

TEST_F(MeshIo, BinaryAndAsciiPlyRoundTrip) {
    const Mesh m = two_triangles();
    for (const auto enc : {PlyEncoding::kBinary, PlyEncoding::kAscii}) {
        const fs::path p = dir_ / "m.ply";
        write_ply(p, m, enc);
        const Mesh r = read_mesh(p);
        EXPECT_TRUE(r.V.isApprox(m.V));
        EXPECT_EQ(r.F, m.F);
        EXPECT_EQ(r.colours, m.colours);
        EXPECT_TRUE(r.uv.isApprox(m.uv));
    }
}

TEST_F(MeshIo, ReadsObjWithQuadsAndNegativeIndices) {
    const Mesh r = read_mesh(file("q.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1/1 2/2 3/3 4/4\nv 2 0 0\nf -4 -1 -3\n"));
    EXPECT_EQ(r.V.rows(), 5);
    EXPECT_EQ(r.F.rows(), 3);
    EXPECT_EQ(r.F.row(2), Eigen::RowVector3i(1, 4, 2));
}

TEST_F(MeshIo, RejectsBadFilesWithTheRightCode) {
    EXPECT_EQ(code_of(dir_ / "missing.ply"), ErrorCode::kNotFound);
    EXPECT_EQ(code_of(file("x.stl", "solid")), ErrorCode::kUnsupported);
    EXPECT_EQ(code_of(file("empty.ply", "")), ErrorCode::kCorrupt);
    EXPECT_EQ(code_of(file("noend.ply", "ply\nformat ascii 1.0\n")), ErrorCode::kCorrupt);
    EXPECT_EQ(code_of(file("short.ply", std::string(kHeader) + "0 0 0\n1 0 0\n")), ErrorCode::kCorrupt);
    EXPECT_EQ(code_of(file("nan.ply", std::string(kHeader) + "0 0 0\n1 0 nan\n0 1 0\n3 0 1 2\n")), ErrorCode::kCorrupt);
    EXPECT_EQ(code_of(file("range.ply", std::string(kHeader) + "0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n")), ErrorCode::kCorrupt);
    EXPECT_EQ(code_of(file("big.ply", "ply\nformat binary_big_endian 1.0\nend_header\n")), ErrorCode::kUnsupported);
    EXPECT_EQ(code_of(file("novert.ply", "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
                                         "property float z\nend_header\n")), ErrorCode::kInvalidArgument);
}

TEST_F(MeshIo, RejectsEmptyAndNonManifoldMeshes) {
    Mesh m = two_triangles();
    m.F.resize(0, 3);
    EXPECT_THROW(validate_mesh(m, "m"), Error);
    Mesh nm = two_triangles();
    nm.V.conservativeResize(5, 3);
    nm.V.row(4) << 0.5, -1, 0;
    nm.F.conservativeResize(3, 3);
    nm.F.row(2) << 1, 0, 4;  // edge (0, 1) now in three triangles
    nm.F.conservativeResize(4, 3);
    nm.F.row(3) << 0, 1, 3;
    try {
        validate_mesh(nm, "nm");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("non-manifold"), std::string::npos);
    }
}

TEST_F(MeshIo, WriteLeavesNoPartialFileWhenTheFolderIsMissing) {
    EXPECT_THROW(write_ply(dir_ / "no" / "such" / "dir.ply", two_triangles()), Error);
    EXPECT_FALSE(fs::exists(dir_ / "no"));
}
