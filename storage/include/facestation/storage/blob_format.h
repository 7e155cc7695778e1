// The binary formats of the blobs the catalogue keeps in SQLite: displacement matrices, mesh vertex
// data and mesh topologies. Every blob starts with the same 20-byte little-endian header
//   magic[4]  version:u16  flags:u16  rows:u32  reserved:u32(0)  crc32:u32 (of the payload)
// so that a loader can refuse, by name, a blob written by a newer build (a version it does not know)
// and tell a damaged blob (bad magic, wrong length, checksum mismatch) from a valid one.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <string_view>

#include "facestation/core/mesh.h"

namespace facestation::storage {

// A displacement matrix: one row per vertex of the correspondence mesh (row i = vertex i), columns
// x, y, z of the vertex's displacement from the base face, millimetres, face frame. #V x 3 float32.
using Displacements = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;

// Versions this build writes and reads.
inline constexpr std::uint16_t kDisplacementBlobVersion = 1;  // magic "FSDM", payload #V x 3 float32
inline constexpr std::uint16_t kVertexBlobVersion = 1;        // magic "FSMV", #V x 3 float64 (+ colours, uv)
inline constexpr std::uint16_t kTopologyBlobVersion = 1;      // magic "FSTP", #F x 3 int32
inline constexpr std::size_t kBlobHeaderSize = 20;

std::string encode_displacements(const Displacements& D);
// Throws Error(kUnsupported) for a version other than kDisplacementBlobVersion ("displacement matrix
// blob version 7 is not supported (this build reads 1)"), Error(kCorrupt) for anything malformed.
// `what` names the blob in messages ("subject 3 pose front").
Displacements decode_displacements(std::string_view blob, const std::string& what);

// Mesh vertex data: V (#V x 3 float64, kept at full precision), optional colours (#V x 3 uint8) and
// uv (#V x 2 float64). Topology goes separately so that meshes in correspondence share one copy.
std::string encode_vertices(const Mesh& mesh);
void decode_vertices(std::string_view blob, const std::string& what, Mesh& mesh);  // fills V, colours, uv
std::string encode_topology(const Triangles& F);
Triangles decode_topology(std::string_view blob, const std::string& what);

// The version field of any blob (after checking the header is present), for diagnostics.
std::uint16_t blob_version(std::string_view blob);

// CRC-32 (IEEE 802.3) as used in the header.
std::uint32_t crc32(std::string_view bytes);

}  // namespace facestation::storage
