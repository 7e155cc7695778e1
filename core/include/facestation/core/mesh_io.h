// Reading and writing triangle meshes as PLY (ASCII or binary little-endian) and Wavefront OBJ.
//
// Written by hand rather than through OpenMesh or PCL because the station must reject bad scans with
// a precise reason (truncated body, NaN coordinates, out-of-range indices, non-manifold edges), and
// those readers either drop offending faces silently or report through a global log stream.
// Per-vertex colour (red/green/blue uchar) and texture coordinates (u/v or s/t floats) are kept.
#pragma once

#include <filesystem>
#include <string>

#include "facestation/core/mesh.h"

namespace facestation {

struct MeshReadOptions {
    bool allow_non_manifold = false;  // scans must be manifold for projection to mean anything
    bool allow_empty = false;
};

// Reads .ply or .obj (by extension). Polygons with more than three corners are fan-triangulated.
// Throws Error: kNotFound (no such file), kUnsupported (other extension or PLY encoding), kCorrupt
// (malformed or truncated file, NaN/inf coordinates, index out of range, non-manifold edge), or
// kInvalidArgument (empty mesh) with the path and the reason.
Mesh read_mesh(const std::filesystem::path& path, const MeshReadOptions& options = {});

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
