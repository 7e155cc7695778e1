// The catalogue: the station's record of subjects, consent, sessions, captures, landmarks, meshes,
// displacement matrices, models, processing jobs and the audit log, in one SQLite database
// (<data dir>/catalogue.db, WAL) beside the content-addressed file store (<data dir>/files). This is
// the repository API that capture, processing and ui use; outside storage/ only the fleet's sync
// speaks SQL to it, on a handle's own connection (database()).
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

#include "facestation/storage/file_store.h"
#include "facestation/storage/records.h"

namespace facestation::storage {

namespace detail {
class Database;  // sqlite_db.h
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

struct NewSession {
    SubjectId subject;
    std::string station;
    std::string operator_name;
    SessionMode mode = SessionMode::kOperator;
    std::optional<TimeMs> started_ms;  // default: now
};

struct SubjectQuery {
    std::string text;  // substring of the pseudonym or display name; empty: all
    int limit = -1;    // -1: no limit
    int offset = 0;
};

struct CatalogueInfo {
    std::filesystem::path data_dir;
    int schema_version = 0;
    std::int64_t subjects = 0, sessions = 0, captures = 0, landmark_sets = 0, meshes = 0, displacements = 0, models = 0,
                 jobs_queued = 0, raw_files = 0, audit_entries = 0;
    std::int64_t database_bytes = 0;  // catalogue.db + WAL
    std::int64_t file_store_bytes = 0;
};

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
    // (nested batches join the outer one). Rethrows what body throws, after rolling back.
    void write_batch(const std::function<void()>& body);
    // The same as one read transaction: what `body` reads is one snapshot.
    void read_batch(const std::function<void()>& body);

    // This handle's connection (sqlite_db.h), for the fleet's sync (fleet/), which reads the tables
    // generically through its schema concepts and keeps its outbox and state rows on it: the same
    // wrapper, busy timeout and error mapping as every method here.
    detail::Database& database();

    // --- subjects and consent
    SubjectId add_subject(const NewSubject& subject);
    std::optional<Subject> find_subject(SubjectId id) const;
    std::optional<Subject> find_subject(const std::string& pseudonym) const;
    Subject subject(SubjectId id) const;  // throws kNotFound
    // Pseudonym or numeric id, as typed on the command line. Throws kNotFound.
    Subject resolve_subject(const std::string& pseudonym_or_id) const;
    std::vector<Subject> subjects(const SubjectQuery& query = {}) const;

    ConsentId record_consent(SubjectId subject, const std::vector<std::string>& purposes,
                             const std::string& operator_name, std::optional<TimeMs> given_ms = {});
    void withdraw_consent(ConsentId consent, const std::string& operator_name);
    std::vector<ConsentRecord> consents(SubjectId subject) const;
    // True when an unwithdrawn consent record names `purpose`.
    bool has_consent(SubjectId subject, const std::string& purpose) const;

    // --- sessions and captures
    SessionId open_session(const NewSession& session);
    void set_session_state(SessionId session, SessionState state);
    std::vector<Session> sessions(SubjectId subject) const;

    // Stores the files, then the capture, in one transaction. Throws kNotFound (unknown session),
    // kInvalidArgument ("duplicate capture: ..." for a (session, pose, attempt) already present).
    CaptureId add_capture(const NewCapture& capture);
    // No capture id up to `id` is given again (schema 6 on): for a resume that found acknowledged
    // captures missing, whose loss took the id counter with it.
    void keep_capture_ids_above(CaptureId id);
    Capture capture(CaptureId id) const;  // throws kNotFound
    std::vector<Capture> captures(SessionId session) const;
    std::vector<Capture> subject_captures(SubjectId subject) const;
    void set_capture_verdict(CaptureId capture, CaptureVerdict verdict, const std::string& reason);
    // The verified bytes of a capture's raw file (kNotFound, kCorrupt).
    std::string read_raw_file(const RawFileRef& file) const;

    // --- landmarks, meshes, displacement matrices
    // Throws Error(kInvalidArgument) for names, positions and confidences that disagree in count, a
    // confidence outside [0, 1], or a model/confidence/review on a catalogue older than version 4;
    // kNotFound for an unknown capture or model.
    LandmarkSetId add_landmarks(const LandmarkSet& set);
    std::vector<LandmarkSet> landmarks(CaptureId capture) const;  // oldest first
    // An operator confirmed a set as it is (kReviewed), or asks for a review (kNeeded). kNotFound.
    void set_landmark_review(LandmarkSetId set, LandmarkReview review);
    // Captures whose newest landmark set waits for an operator's review, oldest first.
    std::vector<CaptureId> captures_needing_landmark_review() const;

    // The mesh of a capture at a subdivision level (replacing one stored before).
    void put_mesh(CaptureId capture, int level, const Mesh& mesh);
    std::optional<Mesh> mesh(CaptureId capture, int level) const;
    std::vector<int> mesh_levels(CaptureId capture) const;

    // One matrix per (subject, pose); a new one replaces the old.
    void put_displacements(const NewDisplacements& displacements);
    std::vector<StoredDisplacements> displacements(SubjectId subject) const;  // by pose

    // --- models, jobs, audit
    ModelId add_model(const NewModel& model);
    std::vector<ModelInfo> models() const;
    std::string model_blob(ModelId model) const;

    JobId enqueue_job(const std::string& kind, std::optional<SubjectId> subject, std::optional<CaptureId> capture);
    // Atomically moves the oldest queued job to running (attempts + 1); nullopt when none is queued.
    std::optional<Job> claim_job();
    void finish_job(JobId job, bool succeeded, const std::string& error = {});
    // Jobs left running by a worker that died: those not updated for stale_after_ms go back to the
    // queue (0: every running job, when no other worker can be alive). Returns how many.
    int requeue_stale_jobs(TimeMs stale_after_ms);
    // Jobs whose worker process is gone go back to the queue: claim_job lists the job in the claiming
    // process's worker file (<data dir>/workers/<pid>.lock), which that process holds locked while it
    // lives, so a job another live process runs is left alone whatever its age. A running job no file
    // lists counts as orphaned. Returns how many were requeued.
    int requeue_orphaned_jobs();
    // Failed jobs tried fewer than max_attempts times go back to the queue (a full disk, a device
    // that came back); the attempt count goes on from where it was. Returns how many.
    int retry_failed_jobs(int max_attempts);
    std::vector<Job> jobs() const;

    std::vector<AuditEntry> audit_log(int limit = 100) const;  // newest first
    // An action the catalogue does not see itself (an operator's login, override, export, ...), in the
    // audit log under this handle's actor. detail_json: ids and counts only, never a secret.
    void record_action(const std::string& action, const std::string& target_kind, std::int64_t target_id,
                       const std::string& detail_json = "{}");

    // --- operations (catalogue_maintenance.cpp)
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

    struct Impl;

private:
    std::int64_t remove_erased_files(const std::vector<std::string>& candidates);
    void finish_erasure_checkpoint(std::int64_t subject_id);
    std::unique_ptr<Impl> impl_;
};

}  // namespace facestation::storage
