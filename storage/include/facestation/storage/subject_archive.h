// Export of one subject to a self-describing folder, and import of such a folder into a catalogue:
//   manifest.json                      format, version, subject, consents, sessions, captures,
//                                      landmarks, displacements, and every file with SHA-256 and size
//   captures/<n>/<role>.<kind>         raw files as captured (PLY scans, PNG images, ...)
//   captures/<n>/mesh_level<L>.ply     corresponded meshes (binary PLY, float32 positions)
//   captures/<n>/landmarks_<k>.json    {"units":"mm","landmarks":[{"name":..,"position":[x,y,z]}]}
//   displacements/<pose>.fsdm          the displacement matrix blob (blob_format.h)
// Import verifies every checksum before it writes anything, and writes in one transaction.
#pragma once

#include <filesystem>

#include "facestation/storage/catalogue.h"

namespace facestation::storage {

inline constexpr int kExportFormatVersion = 1;

struct ExportReport {
    std::int64_t files = 0;
    std::int64_t bytes = 0;
};

// Writes the folder (created; must not exist or be empty). Throws kNotFound, kInvalidArgument
// (folder not empty), kIo.
ExportReport export_subject(const Catalogue& catalogue, SubjectId subject, const std::filesystem::path& folder);

// Imports a folder written by export_subject. Throws kNotFound (no manifest), kCorrupt (checksum
// mismatch, malformed manifest), kUnsupported (newer export format), kInvalidArgument (the pseudonym
// is already in the catalogue). Mesh positions come back at the float32 precision of the PLY; the
// times of consent withdrawal and of a session's end become the time of the import.
SubjectId import_subject(Catalogue& catalogue, const std::filesystem::path& folder);

}  // namespace facestation::storage
