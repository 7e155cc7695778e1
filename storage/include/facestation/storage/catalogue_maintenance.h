// The catalogue's operations (catalogue.maintenance()): the integrity check, online backup, garbage
// collection into a quarantine, and a subject's erasure down to the last byte. One facade of the
// Catalogue's database (catalogue.h gives the durability, thread and error rules).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "facestation/storage/records.h"

namespace facestation::storage {

namespace detail {
struct CatalogueImpl;
}  // namespace detail

// The result of check(). ok() when the database, its foreign keys and every referenced file are
// sound; orphans (files no row references, temporaries from a crash) are garbage, not damage.
struct CheckReport {
    std::vector<std::string> errors;        // integrity_check / foreign_key_check / blob / file problems
    std::vector<std::string> orphan_files;  // content names no row references
    std::vector<std::string> stray_files;   // temporaries and foreign files in the store
    std::int64_t files_verified = 0;
    std::int64_t blobs_verified = 0;
    // Left by an interrupted enrolment, not damage: subjects with neither consent nor a session,
    // sessions still open, and temporary files (".name.tmp*") beside the database in the data folder.
    std::vector<SubjectId> stranded_subjects;
    std::vector<SessionId> open_sessions;
    std::vector<std::string> temporary_files;
    bool ok() const { return errors.empty(); }
};

// A capture someone acknowledged (an enrolment's state file names it) and who did.
struct ExpectedCapture {
    CaptureId id;
    std::string source;  // e.g. "enrolment-3.json (pose joy)"
};

struct GarbageOptions {
    // gc refuses to remove anything while one of these is missing from the catalogue: the database
    // lost acknowledged writes, and its unreferenced files are the only copy of those scans.
    std::vector<ExpectedCapture> expected_captures;
};

// Files gc removes are moved to <data dir>/quarantine/gc-<time ms>/ and deleted by a later gc after
// this long, so that a mistaken collection can still be undone by moving them back.
inline constexpr std::int64_t kQuarantineDays = 7;

struct GarbageReport {
    std::int64_t files_removed = 0;  // moved to the quarantine (or, for an erasure's files, deleted)
    std::int64_t bytes_removed = 0;
    std::int64_t rows_removed = 0;  // raw_files and topologies nothing references
    std::filesystem::path quarantine;       // where this run moved its files; empty when none
    std::int64_t quarantine_purged = 0;     // older quarantine folders deleted
};

struct ErasureReport {
    std::int64_t captures = 0, files = 0, displacements = 0, models_marked_stale = 0;
};

class Maintenance {
public:
    Maintenance(const Maintenance&) = delete;
    Maintenance& operator=(const Maintenance&) = delete;

    // integrity_check, foreign_key_check, every blob's header and checksum, every referenced file's
    // SHA-256 (verify_files), the audit log's count of captures against the rows, every expected
    // capture, and the orphans of the file store; stranded subjects, open sessions, temporary files.
    CheckReport check(bool verify_files = true, const std::vector<ExpectedCapture>& expected = {}) const;
    // Online copy of the database with the SQLite backup API (readers and writers may go on).
    // The file store is not copied: it is append-only and content-addressed, so rsync it after.
    void backup(const std::filesystem::path& destination) const;
    // Removes raw files and topologies no row references, and stray temporaries (files into the
    // quarantine, see kQuarantineDays), then empties the WAL if no reader holds it; this also completes
    // an erasure that a crash interrupted (those files are deleted at once). Refuses with
    // Error(kCorrupt), removing nothing, when the database fails its integrity check, holds fewer
    // captures than its audit log records (added minus erased), or misses an expected capture.
    GarbageReport collect_garbage(const GarbageOptions& options = {});
    // Erases a subject: its rows, its files, then secure_delete + checkpoint(TRUNCATE) + VACUUM so
    // that no byte of it remains in the database or its WAL. Models trained on it are marked stale.
    // The audit log records the erasure with ids and counts only. Throws kNotFound, kBusy (other
    // connections kept the WAL from being emptied; the rows are gone, run erase again for the rest).
    ErasureReport erase_subject(SubjectId subject);
    // Finishes an erasure that a crash or a busy checkpoint left unfinished (its files removed, the
    // database rebuilt and its WAL emptied). Returns false when none was pending. Throws kBusy as
    // erase_subject does.
    bool finish_erasure();

private:
    friend struct detail::CatalogueImpl;
    explicit Maintenance(detail::CatalogueImpl& impl) : impl_(&impl) {}
    std::int64_t remove_erased_files(const std::vector<std::string>& candidates);
    void finish_erasure_checkpoint(std::int64_t subject_id);
    detail::CatalogueImpl* impl_;
};

}  // namespace facestation::storage
