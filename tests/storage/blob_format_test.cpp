// Blob formats: lossless round trips, and refusal by name of unknown versions and damaged blobs.
#include "facestation/storage/blob_format.h"

#include <cstring>

#include "test_support.h"

namespace facestation::storage {
namespace {

using testing::grid_mesh;
using testing::random_displacements;

TEST(BlobDisplacements, RoundTripsExactly) {
    const Displacements D = random_displacements(1);
    const std::string blob = encode_displacements(D);
    EXPECT_EQ(blob.size(), kBlobHeaderSize + static_cast<std::size_t>(D.size()) * sizeof(float));
    EXPECT_EQ(blob.substr(0, 4), "FSDM");
    EXPECT_EQ(blob_version(blob), kDisplacementBlobVersion);
    const Displacements back = decode_displacements(blob, "test");
    EXPECT_TRUE(back == D);
}

TEST(BlobDisplacements, RefusesUnknownVersionByName) {
    std::string blob = encode_displacements(random_displacements(2, 10));
    const std::uint16_t future = 7;
    std::memcpy(blob.data() + 4, &future, 2);
    try {
        decode_displacements(blob, "subject 3 pose front");
        FAIL() << "a version-7 blob was accepted";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::kUnsupported) << e.what();
        EXPECT_NE(std::string(e.what()).find("displacement matrix blob version 7"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("subject 3 pose front"), std::string::npos) << e.what();
    }
}

TEST(BlobDisplacements, RefusesFlippedPayloadByte) {
    std::string blob = encode_displacements(random_displacements(3, 10));
    blob[kBlobHeaderSize + 5] ^= 0x10;
    EXPECT_ERROR_CODE(decode_displacements(blob, "test"), ErrorCode::kCorrupt);
}

TEST(BlobDisplacements, RefusesTruncatedAndForeignBlobs) {
    const std::string blob = encode_displacements(random_displacements(4, 10));
    EXPECT_ERROR_CODE(decode_displacements(blob.substr(0, 10), "test"), ErrorCode::kCorrupt);
    EXPECT_ERROR_CODE(decode_displacements(blob.substr(0, blob.size() - 4), "test"), ErrorCode::kCorrupt);
    EXPECT_ERROR_CODE(decode_displacements(encode_topology(grid_mesh(1).F), "test"), ErrorCode::kCorrupt);
}

TEST(BlobMesh, RoundTripVerticesColoursUvAndTopology) {
    Mesh m = grid_mesh(5, 6);
    m.colours = Colours::Constant(m.V.rows(), 3, 200);
    m.uv = TexCoords::Random(m.V.rows(), 2);
    Mesh back;
    decode_vertices(encode_vertices(m), "test", back);
    back.F = decode_topology(encode_topology(m.F), "test");
    EXPECT_TRUE(back.V == m.V);  // float64 kept: storage never rounds positions
    EXPECT_TRUE(back.colours == m.colours);
    EXPECT_TRUE(back.uv == m.uv);
    EXPECT_TRUE(back.F == m.F);
}

TEST(BlobMesh, RefuseUnknownVertexVersion) {
    std::string blob = encode_vertices(grid_mesh(6, 4));
    blob[4] = 9;
    Mesh m;
    EXPECT_ERROR_CODE(decode_vertices(blob, "test", m), ErrorCode::kUnsupported);
}

TEST(BlobCrc32, MatchesTheStandardCheckValue) { EXPECT_EQ(crc32("123456789"), 0xCBF43926u); }

}  // namespace
}  // namespace facestation::storage
