// The catalogue: the station's record of subjects, consent, sessions, captures, landmarks, meshes,
// displacement matrices, models, processing jobs and the audit log, in one SQLite database
// (<data dir>/catalogue.db, WAL) beside the content-addressed file store (<data dir>/files). This is
// the repository API that capture, processing and ui use; outside storage/ only the fleet's sync
// speaks SQL to it, on a handle's own connection (database()).
//
// A Catalogue owns the connection and hands out its facades, one per concern, all on that connection:
//   registry()     subjects and consent                                   subject_registry.h
//   records()      sessions, captures, landmarks, meshes, matrices, models capture_records.h
//   job_queue()    processing jobs                                        job_queue.h
//   audit()        the audit log                                          audit_log.h
//   maintenance()  check, backup, garbage collection, erasure             catalogue_maintenance.h
// e.g. catalogue.records().add_capture(c). A facade lives as long as its Catalogue.
//
// Durability: every write method is one transaction (or joins the caller's write_batch) and, with
// synchronous=FULL, is on disk when it returns: a returned CaptureId is an acknowledged capture.
// Raw files are written to the file store before the rows that reference them, so a crash can leave
// an unreferenced file (collected by collect_garbage) but never a row without its file.
//
// Threads: a Catalogue is one SQLite connection and is used by one thread at a time. Open one per
// thread (or process); any number may be open on the same data directory. Writers serialise on the
// database's write lock (BEGIN IMMEDIATE) and wait up to busy_timeout_ms; readers never wait for a
// writer (WAL). One writer and several readers is the intended load.
//
// Errors (facestation::Error): kNotFound (unknown subject, capture, ...; or no catalogue in the
// folder), kInvalidArgument (duplicate capture, duplicate pseudonym, bad value), kIo (I/O failure;
// "disk full" when the disk is), kCorrupt (damaged database or blob), kUnsupported (blob or schema
// version from a newer build), kBusy (the lock could not be taken within busy_timeout_ms).
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "facestation/storage/audit_log.h"
#include "facestation/storage/capture_records.h"
#include "facestation/storage/catalogue_maintenance.h"
#include "facestation/storage/file_store.h"
#include "facestation/storage/job_queue.h"
#include "facestation/storage/records.h"
#include "facestation/storage/subject_registry.h"

namespace facestation::storage {

namespace detail {
class Database;  // sqlite_db.h
struct CatalogueImpl;
}  // namespace detail

inline constexpr int kSchemaVersion = 6;

// The database file operations fault injection can fail (database, WAL and journals alike).
enum class DatabaseStep { kWrite, kSync, kTruncate };
// Called before each such operation with the file's path: 0 lets it run, ENOSPC fails it as a full
// disk (SQLITE_FULL), any other errno as an I/O error. Called on the connection's thread.
using DatabaseFaultHook = std::function<int(DatabaseStep step, const std::string& file)>;

struct CatalogueOptions {
    bool create = false;               // create the folder and an empty catalogue when missing
    bool read_only = false;            // open without write access (no migration either)
    int busy_timeout_ms = 10000;       // how long a writer waits for the write lock
    std::string actor = "station";     // who the audit log names for writes through this handle
    FileStoreOptions file_store;       // fault injection for the file store
    DatabaseFaultHook database_fault;  // fault injection for SQLite's files (tests); empty: none
    // Migrate only up to this version; for the migration tests, which build an old catalogue.
    int schema_version = kSchemaVersion;
};

struct CatalogueInfo {
    std::filesystem::path data_dir;
    int schema_version = 0;
    std::int64_t subjects = 0, sessions = 0, captures = 0, landmark_sets = 0, meshes = 0, displacements = 0, models = 0,
                 jobs_queued = 0, raw_files = 0, audit_entries = 0;
    std::int64_t database_bytes = 0;  // catalogue.db + WAL
    std::int64_t file_store_bytes = 0;
};

class Catalogue {
public:
    // Opens (and with options.create, creates) the catalogue in `data_dir`, migrating an older
    // schema. Throws kNotFound when there is none and !create; kUnsupported for a newer schema.
    explicit Catalogue(const std::filesystem::path& data_dir, const CatalogueOptions& options = {});
    ~Catalogue();
    Catalogue(Catalogue&&) noexcept;
    Catalogue& operator=(Catalogue&&) noexcept;

    const std::filesystem::path& data_dir() const;
    const FileStore& files() const;
    int schema_version() const;
    CatalogueInfo info() const;

    // Runs `body` in one write transaction: every write inside commits together or not at all
    // (nested batches join the outer one), whichever facades it goes through. Rethrows what body
    // throws, after rolling back.
    void write_batch(const std::function<void()>& body);
    // The same as one read transaction: what `body` reads is one snapshot.
    void read_batch(const std::function<void()>& body);

    // This handle's connection (sqlite_db.h), for the fleet's sync (fleet/), which reads the tables
    // generically through its schema concepts and keeps its outbox and state rows on it: the same
    // wrapper, busy timeout and error mapping as every method here.
    detail::Database& database();

    SubjectRegistry& registry();
    const SubjectRegistry& registry() const;
    CaptureRecords& records();
    const CaptureRecords& records() const;
    JobQueue& job_queue();
    const JobQueue& job_queue() const;
    AuditLog& audit();
    const AuditLog& audit() const;
    Maintenance& maintenance();
    const Maintenance& maintenance() const;

private:
    std::unique_ptr<detail::CatalogueImpl> impl_;
};

}  // namespace facestation::storage
