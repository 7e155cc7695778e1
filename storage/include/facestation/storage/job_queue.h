// The catalogue's processing jobs (catalogue.job_queue()): queued by capture, claimed by one worker
// process at a time, retried after a failure. One facade of the Catalogue's database (catalogue.h
// gives the durability, thread and error rules).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "facestation/storage/records.h"

namespace facestation::storage {

namespace detail {
struct CatalogueImpl;
}  // namespace detail

class JobQueue {
public:
    JobQueue(const JobQueue&) = delete;
    JobQueue& operator=(const JobQueue&) = delete;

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

private:
    friend struct detail::CatalogueImpl;
    explicit JobQueue(detail::CatalogueImpl& impl) : impl_(&impl) {}
    detail::CatalogueImpl* impl_;
};

}  // namespace facestation::storage
