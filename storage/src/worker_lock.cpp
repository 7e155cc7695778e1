// Worker liveness and job lists by lock files (worker_lock.h).
#include "worker_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <mutex>
#include <set>
#include <sstream>
#include <string>

#include "facestation/core/error.h"

namespace facestation::storage::detail {

namespace fs = std::filesystem;

namespace {

fs::path workers_dir(const fs::path& data_dir) { return data_dir / "workers"; }
fs::path lock_path(const fs::path& data_dir, std::int64_t pid) { return workers_dir(data_dir) / (std::to_string(pid) + ".lock"); }

// This process's lock per canonical data folder: the descriptor stays open (the lock held) until the
// process exits, shared by every Catalogue handle of the process; and the jobs its file lists.
struct Held {
    int fd = -1;
    std::set<std::int64_t> jobs;
};
std::mutex& held_mutex() {
    static std::mutex m;
    return m;
}
std::map<std::string, Held>& held() {
    static std::map<std::string, Held> h;
    return h;
}

std::string key_of(const fs::path& data_dir) {
    std::error_code ec;
    const auto c = fs::weakly_canonical(data_dir, ec);
    return (ec ? data_dir : c).string();
}

// Held's descriptor for data_dir, opening and locking the file the first time. Caller holds held_mutex.
Held& take(const fs::path& data_dir) {
    Held& h = held()[key_of(data_dir)];
    if (h.fd >= 0) return h;
    std::error_code ec;
    fs::create_directories(workers_dir(data_dir), ec);
    if (ec) throw_error(ErrorCode::kIo, "cannot create " + workers_dir(data_dir).string() + ": " + ec.message());
    const fs::path path = lock_path(data_dir, ::getpid());
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) throw_error(ErrorCode::kIo, "cannot open " + path.string() + ": " + std::strerror(errno));
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
        ::close(fd);
        throw_error(ErrorCode::kIo, "cannot lock " + path.string() + ": " + std::strerror(errno));
    }
    h.fd = fd;
    return h;
}

// Rewrites the list in place: a rename would give the path a new file, which nobody holds locked.
void write_list(const Held& h) {
    std::string text;
    for (const auto j : h.jobs) text += std::to_string(j) + "\n";
    if (::ftruncate(h.fd, 0) != 0 || ::pwrite(h.fd, text.data(), text.size(), 0) != static_cast<ssize_t>(text.size()))
        throw_error(ErrorCode::kIo, std::string("cannot write the worker's job list: ") + std::strerror(errno));
}

}  // namespace

void register_job(const fs::path& data_dir, std::int64_t job) {
    std::lock_guard lock(held_mutex());
    Held& h = take(data_dir);
    h.jobs.insert(job);
    write_list(h);
}

void unregister_job(const fs::path& data_dir, std::int64_t job) {
    std::lock_guard lock(held_mutex());
    auto it = held().find(key_of(data_dir));
    if (it == held().end() || it->second.fd < 0 || !it->second.jobs.erase(job)) return;
    write_list(it->second);
}

std::map<std::int64_t, std::int64_t> job_owners(const fs::path& data_dir) {
    std::map<std::int64_t, std::int64_t> out;
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(workers_dir(data_dir), ec)) {
        const std::string name = entry.path().filename().string();
        if (entry.path().extension() != ".lock") continue;
        const std::string stem = entry.path().stem().string();
        if (stem.empty() || stem.size() > 18 || stem.find_first_not_of("0123456789") != std::string::npos) continue;
        const std::int64_t pid = std::stoll(stem);
        std::ifstream in(entry.path());
        std::string line;
        while (std::getline(in, line))
            if (!line.empty() && line.size() <= 18 && line.find_first_not_of("0123456789") == std::string::npos) out[std::stoll(line)] = pid;
    }
    return out;
}

bool worker_alive(const fs::path& data_dir, std::int64_t pid) {
    if (pid == ::getpid()) {
        std::lock_guard lock(held_mutex());
        auto it = held().find(key_of(data_dir));
        return it != held().end() && it->second.fd >= 0;
    }
    const fs::path path = lock_path(data_dir, pid);
    const int fd = ::open(path.c_str(), O_RDWR | O_CLOEXEC);
    if (fd < 0) return false;  // no lock file: that worker is long gone
    const bool free = ::flock(fd, LOCK_EX | LOCK_NB) == 0;
    if (free) {
        std::error_code ec;
        fs::remove(path, ec);  // while holding its lock: nobody can be relying on it
    }
    ::close(fd);
    return !free;
}

}  // namespace facestation::storage::detail
