// A station in a fleet: its configuration (DATA/fleet.json), its outbox and the uploader that sends
// its subjects to the central catalogue (PostgreSQL) and the object store (S3), and the erasure
// tombstones it sends and applies.
//
// The outbox is station-local (catalogue schema step 4, tables fleet_*): SQLite triggers enqueue a
// subject in the same transaction as any write to its rows, and erasing one leaves a tombstone, so
// nothing the catalogue acknowledged can be missed. One pass of the uploader, per pending subject:
// the subject's rows are read in one SQLite read transaction (a snapshot), its raw files go to the
// object store (content-addressed: a put of an object already there is one HEAD), then its rows are
// replaced at the centre in one PostgreSQL transaction (delete the subject's tree, insert it again:
// idempotent, and it carries updates and replacements too), then the outbox is marked with the
// generation that was read. A crash or a cut link anywhere leaves the subject pending; the next pass
// sends it again and ends in the same state. After the subjects, the station-level tables (models with
// their training sets, jobs, the audit log with people's names stripped) go whole when their
// fingerprint changed, the audit log from a high-water mark.
//
// Secrets never live in fleet.json or on a command line: the configuration names files (KEY=VALUE:
// FACESTATION_S3_ACCESS_KEY, FACESTATION_S3_SECRET_KEY, PGPASSFILE, PGPASSWORD), and the environment
// wins over them. No message carries a secret.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace facestation::fleet {

struct FleetConfig {
    std::string central;  // PostgreSQL URL, no password
    std::string store;    // S3 endpoint, http://HOST:PORT
    std::string bucket = "facestation";
    std::string station;
    std::vector<std::string> secrets;  // paths of KEY=VALUE files
};

// Applies KEY=VALUE secrets files to the environment (FACESTATION_S3_ACCESS_KEY, ..._SECRET_KEY,
// PGPASSFILE, PGPASSWORD), the environment winning; no value is ever printed. Throws kNotFound for an
// unreadable file. sync_once() applies them itself on whichever thread runs it; a program that runs it
// on a background thread calls this first, before that thread starts, so that the background's later
// setenv()s find every key present and change nothing while other threads read the environment
// (setenv and getenv are not safe against each other).
void apply_fleet_secrets(const std::vector<std::string>& files);

// The KEY=VALUE lines of a file (the secrets files; the test cluster's settings files): lines without
// '=' and '#' comments skipped. Throws Error(kNotFound) "cannot read the WHAT PATH" when it cannot be read.
std::map<std::string, std::string> read_key_value_file(const std::string& path, const std::string& what = "file");

std::filesystem::path fleet_config_path(const std::filesystem::path& data_dir);
// Throws kNotFound when the station has not joined a fleet.
FleetConfig load_fleet_config(const std::filesystem::path& data_dir);

// Checks both ends (the centre reachable and migrated, the bucket there or created), then writes
// DATA/fleet.json atomically. Throws kInvalidArgument (bad URL, a password in it, no station name),
// kDisconnected / kTimeout (an end unreachable), kNotFound (no S3 keys).
void join_fleet(const std::filesystem::path& data_dir, const FleetConfig& config);

struct FleetStatus {
    bool joined = false;
    FleetConfig config;
    std::int64_t backlog_subjects = 0;
    std::int64_t backlog_bytes = 0;  // raw files of the pending subjects (rows not counted)
    std::int64_t backlog_tombstones = 0;
    std::int64_t backlog_audit_rows = 0;  // the station's audit entries not yet at the centre
    std::optional<std::int64_t> lag_ms;  // age of the oldest unsent change
    std::optional<std::int64_t> last_success_ms;
    std::string last_error;
    std::optional<std::int64_t> last_error_ms;
};
FleetStatus fleet_status(const std::filesystem::path& data_dir);

struct SyncReport {
    int subjects_sent = 0, objects_sent = 0, tombstones_sent = 0, tombstones_applied = 0;
    int results_applied = 0;  // finished pool jobs of this station whose results were stored here
    std::int64_t bytes_sent = 0;  // object bytes actually uploaded (not those already there)
    // Station-level tables (models, their training sets, jobs, the audit log): rows the centre gained,
    // changed or lost this pass. Each is sent when its fingerprint changed since the last pass (the
    // audit log from a high-water mark), so an idle pass sends none.
    int models_sent = 0, training_rows_sent = 0, jobs_sent = 0, audit_sent = 0;
};
struct SyncOptions {
    // Called with a line of progress (a subject sent, ...).
    std::function<void(const std::string&)> progress;
};

// One pass: tombstones out (with the subject's pool jobs and their result blobs), the results of this
// station's finished pool jobs in (fleet_jobs.h; each job's meshes and matrices stored in one
// transaction through store_processing_results, then marked applied at the centre), pending subjects
// out (so a subject's new results reach the centre in the same pass), tombstones of other stations in. On failure records
// the error in the outbox state (fleet status shows it) and rethrows; what was done stays done.
SyncReport sync_once(const std::filesystem::path& data_dir, const SyncOptions& options = {});

// Fleet-wide queries on the centre (secrets files applied as for a station).
struct CentralSubject {
    std::string station;
    std::int64_t id = 0;
    std::string pseudonym, kind;
    std::int64_t created_ms = 0;
    std::int64_t sessions = 0, captures = 0, accepted = 0, displacements = 0;
};
std::vector<CentralSubject> central_subjects(const std::string& central, const std::vector<std::string>& secrets);
// "STATION/ID" or a pseudonym (unique per station; the first match when several stations share it).
// Throws kNotFound.
CentralSubject central_subject(const std::string& central, const std::vector<std::string>& secrets,
                               const std::string& key);

}  // namespace facestation::fleet
