// Export of one subject to a self-describing folder, and import of such a folder into a catalogue:
//   manifest.json                      format, version, subject, consents, sessions, captures,
//                                      landmarks, displacements, and every file with SHA-256 and size
//   captures/<n>/<role>.<kind>         raw files as captured (PLY scans, PNG images, ...)
//   captures/<n>/mesh_level<L>.ply     corresponded meshes (binary PLY, float32 positions)
//   captures/<n>/landmarks_<k>.json    {"units":"mm","landmarks":[{"name":..,"position":[x,y,z]}]}
//   displacements/<pose>.fsdm          the displacement matrix blob (blob_format.h)
// Import verifies every size and checksum and decodes every record, mesh, landmark file and matrix
// (decode_subject_archive) before it writes anything, and writes in one transaction.
#pragma once

#include <cstddef>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <tuple>
#include <utility>
#include <vector>

#include "facestation/storage/catalogue.h"

namespace facestation::storage {

inline constexpr int kExportFormatVersion = 1;
inline constexpr const char* kExportFormatName = "facestation-subject-export";  // the manifest's "format"

// Limits of the reader, checked on the sizes the folder's files have on disk before any is read: a
// subject's export is 8 poses of a few scans and images, some tens of megabytes.
inline constexpr std::size_t kMaxArchiveManifestBytes = std::size_t{64} << 20;  // 64 MiB
inline constexpr std::size_t kMaxArchiveFileBytes = std::size_t{1} << 30;       // 1 GiB per file
inline constexpr std::size_t kMaxArchiveBytes = std::size_t{4} << 30;           // 4 GiB in all
inline constexpr std::size_t kMaxArchiveFiles = 100'000;

struct ExportReport {
    std::int64_t files = 0;
    std::int64_t bytes = 0;
};

// Writes the folder (created; must not exist or be empty). Throws kNotFound, kInvalidArgument
// (folder not empty), kIo.
ExportReport export_subject(const Catalogue& catalogue, SubjectId subject, const std::filesystem::path& folder);

// An export as read from its manifest, typed and decoded, nothing yet written: what import_subject
// stores. Ids inside (sessions, captures) are not yet known; a matrix names its capture by the
// archive's own key (index of the session, pose, attempt).
struct ArchiveConsent {
    std::vector<std::string> purposes;
    std::string operator_name;
    TimeMs given_ms = 0;
    bool withdrawn = false;
    std::string withdrawn_by;
};
struct ArchiveCapture {
    NewCapture capture;                       // session unset
    std::vector<LandmarkSet> landmarks;       // capture unset, oldest first
    std::vector<std::pair<int, Mesh>> meshes;  // (subdivision level, mesh)
};
struct ArchiveSession {
    NewSession session;  // subject unset
    SessionState state = SessionState::kOpen;
    std::vector<ArchiveCapture> captures;
};
struct ArchiveDisplacements {
    NewDisplacements displacements;  // subject and capture unset
    std::optional<std::tuple<std::size_t, std::string, int>> capture_key;  // (session index, pose, attempt)
};
struct SubjectArchive {
    NewSubject subject;
    std::vector<ArchiveConsent> consents;
    std::vector<ArchiveSession> sessions;
    std::vector<ArchiveDisplacements> displacements;
};

// Decodes a manifest's text against the archive's files (manifest path -> bytes, already checked
// against their sizes and checksums). Touches no file and no catalogue. Throws kCorrupt (malformed
// manifest, a file it names but `files` lacks, a damaged mesh or matrix, an unknown enum name),
// kUnsupported (newer export format), kInvalidArgument (a mesh beyond the mesh reader's limits).
SubjectArchive decode_subject_archive(std::string_view manifest_text, const std::map<std::string, std::string>& files);

// Imports a folder written by export_subject. Throws kNotFound (no manifest), kCorrupt (checksum
// or size mismatch, malformed manifest, a file beyond the limits above), kUnsupported (newer export format), kInvalidArgument (the pseudonym
// is already in the catalogue). Mesh positions come back at the float32 precision of the PLY; the
// times of consent withdrawal and of a session's end become the time of the import.
SubjectId import_subject(Catalogue& catalogue, const std::filesystem::path& folder);

}  // namespace facestation::storage
