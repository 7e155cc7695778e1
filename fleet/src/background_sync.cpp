// BackgroundSync (background_sync.h): one thread around sync_once(), its schedule and its state.
// The thread holds the shared state by shared_ptr, so a pass still running when stop()'s budget is
// spent can be detached safely.
#include "facestation/fleet/background_sync.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "facestation/core/error.h"
#include "facestation/fleet/fleet_sync.h"

namespace facestation::fleet {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {
std::int64_t wall_ms() {
    return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}
}  // namespace

struct BackgroundSync::Shared {
    fs::path data_dir;
    BackgroundSyncOptions options;
    mutable std::mutex mutex;
    std::condition_variable cv;
    bool woken = false, stopping = false, done = false, stopped = false;
    BackgroundSyncState state;
    std::thread thread;

    void log(const std::string& line) const {
        if (options.log) options.log(line);
    }

    void run() {
        // Below the station's own threads (Linux nice is per thread): hashing and uploading a subject must
        // not starve a scan in progress, whose device link gives up when the host goes quiet.
        (void)setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)), 10);
        // A pass at once: whatever an earlier run left in the outbox goes first.
        Clock::time_point due = Clock::now();
        std::chrono::milliseconds backoff = options.first_backoff;
        for (;;) {
            bool final_pass = false;
            {
                std::unique_lock lock(mutex);
                for (;;) {
                    if (stopping) break;
                    const auto now = Clock::now();
                    if (woken) {
                        woken = false;
                        // After a failure the backoff stands: a station capturing fast must not hammer a centre that is down.
                        if (state.consecutive_failures == 0) due = std::min(due, now + options.debounce);
                    }
                    if (now >= due) break;
                    cv.wait_until(lock, due);
                }
                final_pass = stopping;
                state.in_pass = true;
            }
            std::string error;
            SyncReport report;
            try {
                report = sync_once(data_dir);
            } catch (const std::exception& e) {
                error = e.what();
            }
            std::lock_guard lock(mutex);
            state.in_pass = false;
            ++state.passes;
            state.subjects_sent += report.subjects_sent;
            if (error.empty()) {
                if (state.consecutive_failures > 0) log("fleet sync: the centre answers again; the backlog is moving");
                state.consecutive_failures = 0;
                state.last_error.clear();
                state.next_retry_ms = 0;
                backoff = options.first_backoff;
                due = Clock::now() + options.idle_poll;
            } else {
                ++state.failures;
                ++state.consecutive_failures;
                if (error != state.last_error)
                    log("fleet sync failed (retrying in " + std::to_string(backoff.count()) + " ms, at most every " +
                        std::to_string(options.max_backoff.count() / 1000) + " s): " + error);
                state.last_error = error;
                due = Clock::now() + backoff;
                state.next_retry_ms = wall_ms() + backoff.count();
                backoff = std::min(backoff * 2, options.max_backoff);
            }
            if (final_pass) {
                done = true;
                cv.notify_all();
                return;
            }
        }
    }
};

BackgroundSync::BackgroundSync(fs::path data_dir, BackgroundSyncOptions options) {
    std::error_code ec;
    if (!options.enabled || !fs::exists(fleet_config_path(data_dir), ec)) return;
    // Here, before the thread exists: its passes then find every secret set and leave the environment alone.
    try {
        apply_fleet_secrets(load_fleet_config(data_dir).secrets);
    } catch (const Error&) {
        // A broken fleet.json or a missing secrets file: the first pass records the error for fleet status.
    }
    shared_ = std::make_shared<Shared>();
    shared_->data_dir = std::move(data_dir);
    shared_->options = std::move(options);
    shared_->state.running = true;
    auto shared = shared_;
    shared_->thread = std::thread([shared] { shared->run(); });
}

BackgroundSync::~BackgroundSync() { stop(); }

bool BackgroundSync::active() const { return shared_ != nullptr; }

void BackgroundSync::wake() {
    if (!shared_) return;
    std::lock_guard lock(shared_->mutex);
    shared_->woken = true;
    shared_->cv.notify_all();
}

void BackgroundSync::stop() {
    if (!shared_) return;
    std::unique_lock lock(shared_->mutex);
    if (shared_->stopped) return;
    shared_->stopped = true;
    shared_->stopping = true;
    shared_->cv.notify_all();
    const bool finished = shared_->cv.wait_for(lock, shared_->options.final_pass_budget, [&] { return shared_->done; });
    shared_->state.running = false;
    lock.unlock();
    if (finished) {
        shared_->thread.join();
    } else {
        shared_->log("fleet sync: the final pass did not end within " +
                     std::to_string(shared_->options.final_pass_budget.count() / 1000) +
                     " s; what it had not sent stays in the outbox for the next run");
        shared_->thread.detach();
    }
}

BackgroundSyncState BackgroundSync::state() const {
    if (!shared_) return {};
    std::lock_guard lock(shared_->mutex);
    return shared_->state;
}

}  // namespace facestation::fleet
