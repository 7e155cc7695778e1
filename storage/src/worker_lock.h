// Which processes run which jobs of a data folder, outside the database so that the catalogue's
// schema (shared with the fleet's centre) stays as it is: each job-running process holds an exclusive
// lock on <data dir>/workers/<pid>.lock for as long as it lives (the kernel drops it when the process
// dies, however it dies) and lists in that file, one a line, the jobs it is running. Every change to
// a list and every read that acts on one happens inside a write transaction of the catalogue, which
// orders them against each other across processes.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>

namespace facestation::storage::detail {

// Adds a job to this process's list, taking its lock first (once). Throws Error(kIo).
void register_job(const std::filesystem::path& data_dir, std::int64_t job);
// Removes a job from this process's list (nothing when it is not there).
void unregister_job(const std::filesystem::path& data_dir, std::int64_t job);

// Job id -> pid of the process whose list names it, over every worker file of data_dir.
std::map<std::int64_t, std::int64_t> job_owners(const std::filesystem::path& data_dir);

// True while process `pid` holds its worker lock for data_dir (this process: whether it took it). A
// file nobody holds is removed, so that a new process given the same pid starts a fresh one.
bool worker_alive(const std::filesystem::path& data_dir, std::int64_t pid);

}  // namespace facestation::storage::detail
