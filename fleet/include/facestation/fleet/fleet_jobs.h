// The fleet's processing pool: a job queue in the central PostgreSQL (central schema step 4, tables
// fleet_jobs and fleet_job_results), and what a worker reads of a subject at the centre.
//
// A job belongs to a station's subject. Workers claim one with SELECT ... FOR UPDATE SKIP LOCKED (any
// number of workers, no two on one job) and hold it by a lease: a random token and an expiry that a
// heartbeat thread extends. A worker that dies stops heartbeating; once the lease expires, the job is
// claimable again (that claim counts as an attempt). Completing writes the result rows and marks the
// job done in one transaction, guarded by the token, so a worker whose lease was taken over cannot
// commit: a job's results exist once, even when two workers ran it. A failure puts the job back with
// an exponential backoff (state failed, claimable after not_before_ms) until max_attempts, then it is
// dead with its last error (the dead letters). Submitting is idempotent: a job of the same subject and
// inputs (inputs_sha256) that is still queued, leased or failed is returned instead of a new one.
// Every time is the database server's clock, so machines never compare their own clocks.
//
// Result blobs live in the object store under their SHA-256. complete() stores them (through the
// caller's callback) inside its transaction, after the lease check, so a worker whose lease was lost
// or whose job was erased meanwhile uploads nothing; and it holds each blob's key (a shared
// transaction-level advisory lock) from before the blob is stored until its row commits.
// remove_unreferenced_blobs() takes that lock exclusively, without waiting, before it removes a
// blob no row names, so it never removes one a completing job is about to name (the same bytes may
// come from another job: content addressing), and a complete() that waited for it stores the blob
// again. Erasure and a failed attempt that had stored some blobs call it, so no blob stays that
// nothing references.
//
// Waiting: submit() notifies channel fleet_jobs; wait_for_work() LISTENs on it, so an idle worker
// wakes within one round trip instead of a polling period.
//
// Threads: one FleetJobQueue is one connection, used by one thread at a time; a heartbeat thread opens
// its own. Errors (facestation::Error): kInvalidArgument (a password in the URL), kDisconnected (no
// server, or the connection was lost), kIo (any other failure of a statement).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "facestation/storage/records.h"

namespace facestation::fleet {

class ObjectStore;

inline constexpr const char* kFleetProcessJob = "process_subject";

enum class FleetJobState { kQueued, kLeased, kDone, kFailed, kDead };
std::string_view to_string(FleetJobState state);

struct FleetJob {
    std::int64_t id = 0;
    std::string station;
    std::int64_t subject_id = 0;
    std::string kind;
    std::string options_json;  // e.g. {"refine":"nicp"}
    std::string inputs_sha256;
    FleetJobState state = FleetJobState::kQueued;
    int attempts = 0, max_attempts = 3;
    std::int64_t not_before_ms = 0;
    std::string lease_owner, lease_token;
    std::optional<std::int64_t> lease_expires_ms, heartbeat_ms, finished_ms, applied_ms;
    std::string last_error;
    std::int64_t created_ms = 0, updated_ms = 0;
    std::int64_t results = 0;  // result rows (set by jobs())
};

struct FleetJobSubmit {
    std::string station;
    std::int64_t subject_id = 0;
    std::string kind = kFleetProcessJob;
    std::string options_json = "{}";
    std::string inputs_sha256;
    int max_attempts = 3;
};
struct SubmitOutcome {
    std::int64_t job = 0;
    bool created = false;  // false: an equal job was already queued, leased or failed
};

// One result row: a blob in the object store (object_key = its SHA-256), for meshes with the
// topology's key too.
struct FleetJobResult {
    std::int64_t seq = 0;
    std::string pose;
    std::string kind;  // "mesh" or "matrix"
    std::optional<std::int64_t> capture_id;
    int level = 0;
    std::string object_key, topology_key;
    std::string provenance_json = "{}";
};

// What a failure did to the job.
struct FailOutcome {
    bool applied = false;  // false: the lease was no longer ours (nothing changed)
    bool dead = false;
    std::int64_t retry_at_ms = 0;
};

// A subject's inputs as the centre holds them: its captures (with their files) and landmark sets.
struct CentralSubjectRecords {
    std::vector<storage::Capture> captures;
    std::vector<storage::LandmarkSet> landmark_sets;  // of those captures, oldest (lowest id) first
};

class FleetJobQueue {
public:
    // Opens the centre (migrating it as CentralCatalogue::open does) and connects.
    static FleetJobQueue open(const std::string& url, const std::string& actor = "worker");
    FleetJobQueue(FleetJobQueue&&) noexcept;
    FleetJobQueue& operator=(FleetJobQueue&&) noexcept;
    ~FleetJobQueue();

    SubmitOutcome submit(const FleetJobSubmit& job);

    // Claims the oldest claimable job (queued, or failed and past its backoff, or leased with an expired
    // lease) for `owner` with a lease of lease_ms; nullopt when none. A job whose lease expired after its
    // last allowed attempt becomes dead instead ("lease expired ...").
    std::optional<FleetJob> claim(const std::string& owner, std::int64_t lease_ms);
    // Extends the lease; false when it is no longer ours (taken over, finished, released).
    bool heartbeat(std::int64_t job, const std::string& token, std::int64_t lease_ms);
    // Writes the results and marks the job done in one transaction, if the lease is still ours
    // (it may have expired as long as nobody took it over). False, and nothing written, otherwise.
    // `store_blobs`, when given, is called for each result once the lease is known to be ours and the
    // result's keys are held, before its row is written: it stores the result's blobs (objects first).
    // An exception from it rolls everything back and propagates.
    bool complete(std::int64_t job, const std::string& token, const std::vector<FleetJobResult>& results,
                  const std::function<void(const FleetJobResult&)>& store_blobs = {});
    // Records a failed attempt: back to the queue after backoff_ms * 2^(attempts-1) (at most 60 s), or
    // dead after max_attempts.
    FailOutcome fail(std::int64_t job, const std::string& token, const std::string& error, std::int64_t backoff_ms);
    // Gives the job back without counting the attempt (a worker asked to stop before it began work).
    bool release(std::int64_t job, const std::string& token);

    // Waits up to timeout_ms for a submit's notification (returns at once when one arrived since the
    // last call); true when one did.
    bool wait_for_work(std::int64_t timeout_ms);
    // When the next job becomes claimable (backoff, lease expiry), in server ms; nullopt: none pending.
    std::optional<std::int64_t> next_claimable_ms();
    // Jobs that are queued, failed or leased (the work left), for --once.
    std::int64_t pending_jobs();
    std::int64_t now_ms();

    FleetJob job(std::int64_t id);  // kNotFound
    // A station's jobs (all stations when empty), newest first, with their result counts.
    std::vector<FleetJob> jobs(const std::string& station = {});
    std::vector<FleetJobResult> results(std::int64_t job);
    // A station's done jobs whose results it has not applied yet, oldest first.
    std::vector<FleetJob> unapplied(const std::string& station);
    void mark_applied(std::int64_t job);

    // Removes from `store` each of `keys` (result blobs' SHA-256) that no result row names and no
    // complete() holds; returns how many it removed.
    int remove_unreferenced_blobs(const ObjectStore& store, const std::vector<std::string>& keys);

    // The subject's rows a worker needs. Throws kNotFound when the centre has no such subject.
    CentralSubjectRecords subject_records(const std::string& station, std::int64_t subject_id);

    // The round trip of `SELECT 1` (the benchmarks' baseline).
    void ping();

private:
    struct Impl;
    explicit FleetJobQueue(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

}  // namespace facestation::fleet
