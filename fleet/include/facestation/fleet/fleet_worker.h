// A worker of the fleet's processing pool (`facestation worker`): claims jobs from the central queue
// (fleet_jobs.h), reads the subject's inputs from the centre (capture and landmark rows) and
// its raw scans from the object store (verified by their SHA-256), runs the same code as local
// processing (processing_jobs.h: select_subject_inputs, compute_subject_results), uploads the result
// blobs content-addressed, and commits the result rows with the job's done state in one transaction
// under its lease. A heartbeat thread (its own connection) extends the lease while the pipeline runs;
// a worker that loses its lease (it stalled past the expiry and another worker took the job) commits
// nothing. Failures go back to the queue with backoff, then dead after the job's max_attempts.
//
// Stopping: when *stop becomes true the worker claims nothing more; a job whose inputs are still being
// read is released (its attempt not counted), a job in the pipeline is finished and committed.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace facestation::fleet {

struct FleetWorkerOptions {
    std::string central;  // PostgreSQL URL, no password
    std::string store;    // S3 endpoint
    std::string bucket = "facestation";
    std::vector<std::string> secrets;  // KEY=VALUE files (fleet_sync.h)
    std::string name;                  // lease owner; empty: HOST:PID
    bool once = false;                 // return when no job is left (queued, leased or waiting to retry)
    std::int64_t lease_ms = 30000;     // heartbeats every lease_ms / 3
    int max_jobs = 0;                  // return after this many claims (0: no limit)
    std::int64_t backoff_ms = 2000;    // first retry pause, doubled per attempt (at most 60 s)
    std::int64_t idle_wait_ms = 1000;  // longest wait for a notification before looking again
    const std::atomic<bool>* stop = nullptr;
    std::function<void(const std::string&)> progress;
};

// One claimed job as this worker saw it. Times are the centre's clock (ms since the epoch).
struct FleetWorkerJob {
    std::int64_t job = 0;
    std::string station;
    std::int64_t subject = 0;
    int attempt = 0;
    std::string outcome;  // "done", "failed", "dead", "lost" (lease taken over), "released"
    std::string error;
    std::int64_t claimed_ms = 0, finished_ms = 0;
    double pipeline_ms = 0.0;
};

struct FleetWorkerReport {
    std::string name;  // the lease owner it used
    std::vector<FleetWorkerJob> jobs;
    int count(const std::string& outcome) const;
};

// Runs until stopped, until max_jobs claims, or (once) until the queue is empty. Throws
// Error(kDisconnected) when the first connection fails, or after a centre it reached stayed
// unreachable for ten attempts in a row (with growing pauses); kInvalidArgument
// for bad settings, kNotFound for a missing secrets file or S3 keys. on_job is told of each job.
FleetWorkerReport run_fleet_worker(const FleetWorkerOptions& options,
                                   const std::function<void(const FleetWorkerJob&)>& on_job = {});

}  // namespace facestation::fleet
