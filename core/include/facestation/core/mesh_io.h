// Reading and writing triangle meshes as PLY (ASCII or binary little-endian) and Wavefront OBJ.
//
// Written by hand rather than through OpenMesh or PCL because the station must reject bad scans with
// a precise reason (truncated body, NaN coordinates, out-of-range indices, non-manifold edges), and
// those readers either drop offending faces silently or report through a global log stream.
// Per-vertex colour (red/green/blue uchar) and texture coordinates (u/v or s/t floats) are kept.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>

#include "facestation/core/mesh.h"

namespace facestation {

struct MeshReadOptions {
    bool allow_non_manifold = false;  // scans must be manifold for projection to mean anything
    bool allow_empty = false;
};

// Limits of the readers. Every count a file declares is checked against these and against the bytes the
// file actually holds before anything is allocated, so a short hostile file cannot make the reader
// allocate more than a few times its own size. The station's scans are about 300,000 vertices.
inline constexpr std::size_t kMaxMeshVertices = 20'000'000;
inline constexpr std::size_t kMaxMeshTriangles = 40'000'000;
inline constexpr std::size_t kMaxMeshFileBytes = std::size_t{1} << 30;  // 1 GiB

enum class MeshFormat { kPly, kObj };

// Reads .ply or .obj (by extension). Polygons with more than three corners are fan-triangulated.
// Throws Error: kNotFound (no such file), kUnsupported (other extension or PLY encoding), kCorrupt
// (malformed or truncated file, NaN/inf coordinates, index out of range, non-manifold edge), or
// kInvalidArgument (empty mesh) with the path and the reason.
// Counts above the limits are Error(kInvalidArgument); counts the body cannot hold are kCorrupt.
Mesh read_mesh(const std::filesystem::path& path, const MeshReadOptions& options = {});

// The same on bytes already in memory (an archive's verified file, a fuzzer's input), named `source_name`.
Mesh decode_mesh(std::string_view bytes, MeshFormat format, const std::string& source_name, const MeshReadOptions& options = {});

// Throws Error(kInvalidArgument) naming `what` (e.g. "--out") unless `path` ends in .ply, the only format
// write_ply writes.
void check_mesh_extension(const std::filesystem::path& path, const std::string& what);

enum class PlyEncoding { kBinary, kAscii };

// Writes a PLY with float positions, optional uchar colours and float u/v, int vertex lists,
// atomically (no partial file on failure). Throws Error(kIo).
// `texture_file`, when given, is named in a "comment TextureFile" line (the image the uv point into,
// relative to the .ply).
void write_ply(const std::filesystem::path& path, const Mesh& mesh, PlyEncoding encoding = PlyEncoding::kBinary,
               const std::string& texture_file = {});

// The validation read_mesh applies, usable on meshes built in memory. Throws Error(kCorrupt/kInvalidArgument)
// with `what` naming the mesh.
void validate_mesh(const Mesh& mesh, const std::string& what, const MeshReadOptions& options = {});

}  // namespace facestation
