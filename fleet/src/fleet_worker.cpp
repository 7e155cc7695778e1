// The processing pool's worker (fleet_worker.h): the queue's lease protocol around the processing
// code that local processing runs.
#include "facestation/fleet/fleet_worker.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <thread>

#include "facestation/capture/processing_jobs.h"
#include "facestation/core/error.h"
#include "facestation/fleet/central_catalogue.h"
#include "facestation/fleet/fleet_jobs.h"
#include "facestation/fleet/fleet_sync.h"
#include "facestation/fleet/object_store.h"
#include "facestation/storage/processing_results.h"
#include "facestation/storage/sha256.h"

namespace facestation::fleet {
namespace {

namespace st = facestation::storage;

constexpr int kMaxConnectionFailures = 10;

bool stopping(const FleetWorkerOptions& o) { return o.stop && o.stop->load(); }

// Extends the lease every lease_ms / 3 on a connection of its own until stopped; remembers a refusal
// (the lease is no longer ours) so the worker does not commit. A heartbeat that cannot reach the
// centre is retried at the next beat: the lease has two more beats of slack.
class Heartbeat {
public:
    // `queue` is the worker's heartbeat connection, kept from job to job (opening one checks the
    // centre's migrations); only this thread uses it while the job runs.
    Heartbeat(const std::string& central, std::optional<FleetJobQueue>& queue, std::int64_t job, std::string token,
              std::int64_t lease_ms)
        : thread_([this, central, &queue, job, token = std::move(token), lease_ms] {
              const auto period = std::chrono::milliseconds(std::max<std::int64_t>(50, lease_ms / 3));
              std::unique_lock lock(mutex_);
              while (!done_) {
                  if (cv_.wait_for(lock, period, [this] { return done_; })) break;
                  lock.unlock();
                  try {
                      if (!queue) queue.emplace(FleetJobQueue::open(central, "worker"));
                      if (!queue->heartbeat(job, token, lease_ms)) lost_ = true;
                  } catch (const std::exception&) {
                      queue.reset();
                  }
                  lock.lock();
                  if (lost_) break;
              }
          }) {}
    ~Heartbeat() {
        {
            std::lock_guard lock(mutex_);
            done_ = true;
        }
        cv_.notify_all();
        thread_.join();
    }
    bool lost() const { return lost_; }

private:
    std::mutex mutex_;
    std::condition_variable cv_;
    bool done_ = false;
    std::atomic<bool> lost_{false};
    std::thread thread_;
};

std::string default_name() {
    char host[256] = {};
    if (gethostname(host, sizeof host - 1) != 0) host[0] = '\0';
    return std::string(host[0] ? host : "worker") + ":" + std::to_string(getpid());
}

struct Released {};  // a stop request arrived before the pipeline started

// The job's raw files, fetched from the store before the computation starts, kFetchStreams GETs at a
// time: one stream of the gateway gives about half of what several do (README, capacity model), and
// the computation reads every file before it starts anyway. Each get() verifies its SHA-256.
constexpr std::size_t kFetchStreams = 4;
std::map<std::string, std::string> fetch_all(const ObjectStore& store, const std::vector<st::RawFileRef>& files) {
    std::vector<std::string> keys;
    for (const auto& f : files)
        if (std::find(keys.begin(), keys.end(), f.sha256) == keys.end()) keys.push_back(f.sha256);
    std::vector<std::string> bytes(keys.size());
    std::vector<std::exception_ptr> errors(kFetchStreams);
    std::vector<std::thread> streams;
    for (std::size_t s = 0; s < std::min(kFetchStreams, keys.size()); ++s)
        streams.emplace_back([&, s] {
            try {
                for (std::size_t i = s; i < keys.size(); i += kFetchStreams) bytes[i] = store.get(keys[i]);
            } catch (...) {
                errors[s] = std::current_exception();
            }
        });
    for (auto& t : streams) t.join();
    for (const auto& e : errors)
        if (e) std::rethrow_exception(e);
    std::map<std::string, std::string> by_key;
    for (std::size_t i = 0; i < keys.size(); ++i) by_key.emplace(keys[i], std::move(bytes[i]));
    return by_key;
}

}  // namespace

int FleetWorkerReport::count(const std::string& outcome) const {
    int n = 0;
    for (const auto& j : jobs) n += j.outcome == outcome ? 1 : 0;
    return n;
}

FleetWorkerReport run_fleet_worker(const FleetWorkerOptions& o, const std::function<void(const FleetWorkerJob&)>& on_job) {
    if (o.lease_ms < 300) throw_error(ErrorCode::kInvalidArgument, "--lease-ms must be at least 300");
    if (o.max_jobs < 0) throw_error(ErrorCode::kInvalidArgument, "--max-jobs must not be negative");
    if (o.store.rfind("http://", 0) != 0 && o.store.rfind("https://", 0) != 0)
        throw_error(ErrorCode::kInvalidArgument, "--store must be an http:// or https:// URL");
    reject_password_in_url(o.central);
    apply_fleet_secrets(o.secrets);
    const auto say = [&](const std::string& line) {
        if (o.progress) o.progress(line);
    };
    const std::string name = o.name.empty() ? default_name() : o.name;
    ObjectStoreConfig sc;
    sc.endpoint = o.store;
    sc.bucket = o.bucket;
    sc.credentials = s3_credentials_from();
    const ObjectStore store(sc);

    FleetWorkerReport report;
    report.name = name;
    std::optional<FleetJobQueue> queue, heartbeat_queue;
    int connection_failures = 0;
    bool connected = false;
    int claims = 0;
    while (!stopping(o) && (o.max_jobs == 0 || claims < o.max_jobs)) {
        try {
            if (!queue) queue.emplace(FleetJobQueue::open(o.central, name));
            connected = true;
            auto job = queue->claim(name, o.lease_ms);
            connection_failures = 0;
            if (!job) {
                if (o.once && queue->pending_jobs() == 0) break;
                // Idle: a submit wakes us at once; backoffs and lease expiries are looked at again
                // after at most idle_wait_ms.
                std::int64_t wait = o.idle_wait_ms;
                if (const auto next = queue->next_claimable_ms()) wait = std::clamp<std::int64_t>(*next - queue->now_ms() + 5, 0, wait);
                if (wait > 0) queue->wait_for_work(wait);
                continue;
            }
            ++claims;
            FleetWorkerJob seen;
            seen.job = job->id;
            seen.station = job->station;
            seen.subject = job->subject_id;
            seen.attempt = job->attempts;
            seen.claimed_ms = job->updated_ms;
            say("job " + std::to_string(job->id) + ": subject " + job->station + "/" + std::to_string(job->subject_id) +
                ", attempt " + std::to_string(job->attempts) + " of " + std::to_string(job->max_attempts));
            std::string error;
            std::vector<std::string> stored;  // result blobs this attempt put in the store
            {
                Heartbeat heartbeat(o.central, heartbeat_queue, job->id, job->lease_token, o.lease_ms);
                try {
                    if (job->kind != kFleetProcessJob) throw_error(ErrorCode::kUnsupported, "unknown job kind " + job->kind);
                    const auto pipeline = capture::pipeline_options_from_json(job->options_json);
                    const auto records = queue->subject_records(job->station, job->subject_id);
                    std::map<std::int64_t, std::vector<st::LandmarkSet>> sets;
                    for (const auto& s : records.landmark_sets) sets[s.capture.value].push_back(s);
                    const auto inputs = select_subject_inputs(st::SubjectId(job->subject_id), records.captures,
                                                              [&](st::CaptureId c) { return sets[c.value]; });
                    if (subject_inputs_digest(inputs, job->options_json) != job->inputs_sha256)
                        throw_error(ErrorCode::kInvalidArgument,
                                    "the subject's captures or landmarks at the centre changed since the job was submitted");
                    if (stopping(o)) throw Released{};
                    const auto t0 = std::chrono::steady_clock::now();
                    auto fetched = fetch_all(store, capture::raw_files_read(inputs, pipeline));
                    const auto computation = capture::compute_subject_results(
                        inputs,
                        [&](const st::RawFileRef& f) {
                            const auto it = fetched.find(f.sha256);
                            if (it == fetched.end()) return store.get(f.sha256);  // read twice: fetched again
                            std::string bytes = std::move(it->second);
                            fetched.erase(it);
                            return bytes;
                        },
                        pipeline);
                    seen.pipeline_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
                    std::vector<FleetJobResult> rows;
                    std::map<std::string, std::string> blobs;  // by SHA-256
                    for (auto& b : st::encode_processing_results(computation.results)) {
                        FleetJobResult r;
                        r.kind = st::result_kind_name(b.kind);
                        r.pose = b.pose;
                        if (b.capture) r.capture_id = b.capture->value;
                        r.level = b.level;
                        r.object_key = st::sha256_hex(b.blob);
                        blobs.emplace(r.object_key, std::move(b.blob));
                        if (!b.topology.empty()) {
                            r.topology_key = st::sha256_hex(b.topology);
                            blobs.emplace(r.topology_key, std::move(b.topology));
                        }
                        r.provenance_json = b.provenance_json;
                        rows.push_back(std::move(r));
                    }
                    // Objects first, inside complete(): each result row at the centre has its blob, and a
                    // worker whose lease was lost or whose job was erased meanwhile stores nothing.
                    const auto store_blobs = [&](const FleetJobResult& r) {
                        for (const auto* key : {&r.object_key, &r.topology_key}) {
                            if (key->empty()) continue;
                            stored.push_back(*key);  // before the PUT: a failed one may leave an object
                            store.put(blobs.at(*key));
                        }
                    };
                    if (heartbeat.lost() || !queue->complete(job->id, job->lease_token, rows, store_blobs)) {
                        seen.outcome = "lost";
                    } else {
                        seen.outcome = "done";
                    }
                } catch (const Released&) {
                    queue->release(job->id, job->lease_token);
                    seen.outcome = "released";
                } catch (const Error& e) {
                    // The centre went away: reconnect; the lease expires and the job is claimed again.
                    if (e.code() == ErrorCode::kDisconnected) throw;
                    error = e.what();
                } catch (const std::exception& e) {
                    error = e.what();
                }
            }
            if (!error.empty()) {
                seen.error = error;
                const auto f = queue->fail(job->id, job->lease_token, error, o.backoff_ms);
                seen.outcome = !f.applied ? "lost" : f.dead ? "dead" : "failed";
            }
            // An attempt that stored blobs and committed no row naming them (its upload or commit
            // failed) removes those nothing else names, so none stays unreferenced.
            if (seen.outcome != "done" && !stored.empty()) {
                try {
                    const int removed = queue->remove_unreferenced_blobs(store, stored);
                    if (removed > 0)
                        say("job " + std::to_string(job->id) + ": " + std::to_string(removed) +
                            " result blob(s) no row names removed from the store");
                } catch (const Error& e) {
                    if (e.code() == ErrorCode::kDisconnected) throw;
                    say("job " + std::to_string(job->id) + ": result blobs left in the store: " + e.what());
                }
            }
            seen.finished_ms = queue->now_ms();
            say("job " + std::to_string(job->id) + ": " + seen.outcome + (seen.error.empty() ? "" : ": " + seen.error));
            if (on_job) on_job(seen);
            report.jobs.push_back(std::move(seen));
        } catch (const Error& e) {
            // Never connected: a wrong URL or a centre that is not there, said at once.
            if (e.code() != ErrorCode::kDisconnected || !connected || ++connection_failures >= kMaxConnectionFailures) throw;
            // The centre went away: reconnect after a pause that grows with each failure in a row.
            say(std::string("centre unreachable, retrying: ") + e.what());
            queue.reset();
            std::this_thread::sleep_for(std::chrono::milliseconds(std::min(5000, 200 << connection_failures)));
        }
    }
    return report;
}

}  // namespace facestation::fleet
