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

    // Until every caller goes through the facades: the former methods, forwarding.
    SubjectId add_subject(const NewSubject& subject) { return registry().add_subject(subject); }
    std::optional<Subject> find_subject(SubjectId id) const { return registry().find_subject(id); }
    std::optional<Subject> find_subject(const std::string& pseudonym) const { return registry().find_subject(pseudonym); }
    Subject subject(SubjectId id) const { return registry().subject(id); }
    Subject resolve_subject(const std::string& pseudonym_or_id) const { return registry().resolve_subject(pseudonym_or_id); }
    std::vector<Subject> subjects(const SubjectQuery& query = {}) const { return registry().subjects(query); }
    ConsentId record_consent(SubjectId subject, const std::vector<std::string>& purposes, const std::string& operator_name, std::optional<TimeMs> given_ms = {}) { return registry().record_consent(subject, purposes, operator_name, given_ms); }
    void withdraw_consent(ConsentId consent, const std::string& operator_name) { registry().withdraw_consent(consent, operator_name); }
    std::vector<ConsentRecord> consents(SubjectId subject) const { return registry().consents(subject); }
    bool has_consent(SubjectId subject, const std::string& purpose) const { return registry().has_consent(subject, purpose); }
    SessionId open_session(const NewSession& session) { return records().open_session(session); }
    void set_session_state(SessionId session, SessionState state) { records().set_session_state(session, state); }
    std::vector<Session> sessions(SubjectId subject) const { return records().sessions(subject); }
    CaptureId add_capture(const NewCapture& capture) { return records().add_capture(capture); }
    void keep_capture_ids_above(CaptureId id) { records().keep_capture_ids_above(id); }
    Capture capture(CaptureId id) const { return records().capture(id); }
    std::vector<Capture> captures(SessionId session) const { return records().captures(session); }
    std::vector<Capture> subject_captures(SubjectId subject) const { return records().subject_captures(subject); }
    void set_capture_verdict(CaptureId capture, CaptureVerdict verdict, const std::string& reason) { records().set_capture_verdict(capture, verdict, reason); }
    std::string read_raw_file(const RawFileRef& file) const { return records().read_raw_file(file); }
    LandmarkSetId add_landmarks(const LandmarkSet& set) { return records().add_landmarks(set); }
    std::vector<LandmarkSet> landmarks(CaptureId capture) const { return records().landmarks(capture); }
    void set_landmark_review(LandmarkSetId set, LandmarkReview review) { records().set_landmark_review(set, review); }
    std::vector<CaptureId> captures_needing_landmark_review() const { return records().captures_needing_landmark_review(); }
    void put_mesh(CaptureId capture, int level, const Mesh& mesh) { records().put_mesh(capture, level, mesh); }
    std::optional<Mesh> mesh(CaptureId capture, int level) const { return records().mesh(capture, level); }
    std::vector<int> mesh_levels(CaptureId capture) const { return records().mesh_levels(capture); }
    void put_displacements(const NewDisplacements& displacements) { records().put_displacements(displacements); }
    std::vector<StoredDisplacements> displacements(SubjectId subject) const { return records().displacements(subject); }
    ModelId add_model(const NewModel& model) { return records().add_model(model); }
    std::vector<ModelInfo> models() const { return records().models(); }
    std::string model_blob(ModelId model) const { return records().model_blob(model); }
    JobId enqueue_job(const std::string& kind, std::optional<SubjectId> subject, std::optional<CaptureId> capture) { return job_queue().enqueue_job(kind, subject, capture); }
    std::optional<Job> claim_job() { return job_queue().claim_job(); }
    void finish_job(JobId job, bool succeeded, const std::string& error = {}) { job_queue().finish_job(job, succeeded, error); }
    int requeue_stale_jobs(TimeMs stale_after_ms) { return job_queue().requeue_stale_jobs(stale_after_ms); }
    int requeue_orphaned_jobs() { return job_queue().requeue_orphaned_jobs(); }
    int retry_failed_jobs(int max_attempts) { return job_queue().retry_failed_jobs(max_attempts); }
    std::vector<Job> jobs() const { return job_queue().jobs(); }
    std::vector<AuditEntry> audit_log(int limit = 100) const { return audit().audit_log(limit); }
    void record_action(const std::string& action, const std::string& target_kind, std::int64_t target_id, const std::string& detail_json = "{}") { audit().record_action(action, target_kind, target_id, detail_json); }
    CheckReport check(bool verify_files = true, const std::vector<ExpectedCapture>& expected = {}) const { return maintenance().check(verify_files, expected); }
    void backup(const std::filesystem::path& destination) const { maintenance().backup(destination); }
    GarbageReport collect_garbage(const GarbageOptions& options = {}) { return maintenance().collect_garbage(options); }
    ErasureReport erase_subject(SubjectId subject) { return maintenance().erase_subject(subject); }
    bool finish_erasure() { return maintenance().finish_erasure(); }

private:
    std::unique_ptr<detail::CatalogueImpl> impl_;
};

}  // namespace facestation::storage
