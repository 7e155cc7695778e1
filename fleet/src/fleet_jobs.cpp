// The processing pool's queue at the centre (fleet_jobs.h) over libpqxx 6.4, as central_catalogue.cpp
// uses it; its exceptions become facestation::Error (one line) here.
#include "facestation/fleet/fleet_jobs.h"

#include <algorithm>
#include <array>
#include <cstdlib>
#include <map>
#include <pqxx/pqxx>
#include <random>
#include <set>

#include "central_connection.h"
#include "facestation/core/error.h"
#include "facestation/fleet/central_catalogue.h"
#include "facestation/fleet/object_store.h"

namespace facestation::fleet {

using storage::Capture;
using storage::CaptureId;
using storage::CaptureVerdict;
using storage::LandmarkSet;
using storage::LandmarkSetId;
using storage::SessionId;
using storage::SubjectId;

namespace {

using detail::one_line;
using detail::rethrow_pq;

// The database server's clock in ms: every lease and backoff is measured against it.
constexpr const char* kNow = "(extract(epoch from clock_timestamp()) * 1000)::bigint";
constexpr const char* kJobColumns =
    "id, station, subject_id, kind, options, inputs_sha256, state, attempts, max_attempts, not_before_ms, "
    "coalesce(lease_owner, ''), coalesce(lease_token, ''), lease_expires_ms, heartbeat_ms, finished_ms, applied_ms, "
    "last_error, created_ms, updated_ms";
constexpr std::int64_t kMaxBackoffMs = 60000;
// A result blob's advisory lock (fleet_jobs.h): the two-key form, in a class of its own ("FSB1"), on
// the first 32 bits of the blob's SHA-256 ($1). Two blobs sharing those bits only make a removal
// skip or a completion wait: never wrong.
constexpr const char* kBlobLock = "1179861553, ('x' || substr($1, 1, 8))::bit(32)::int";

FleetJobState parse_state(const std::string& s) {
    if (s == "queued") return FleetJobState::kQueued;
    if (s == "leased") return FleetJobState::kLeased;
    if (s == "done") return FleetJobState::kDone;
    if (s == "failed") return FleetJobState::kFailed;
    return FleetJobState::kDead;
}

std::optional<std::int64_t> opt(const pqxx::field& f) {
    return f.is_null() ? std::nullopt : std::optional<std::int64_t>(f.as<std::int64_t>());
}

FleetJob job_of(const pqxx::row& r) {
    FleetJob j;
    j.id = r[0].as<std::int64_t>();
    j.station = r[1].as<std::string>();
    j.subject_id = r[2].as<std::int64_t>();
    j.kind = r[3].as<std::string>();
    j.options_json = r[4].as<std::string>();
    j.inputs_sha256 = r[5].as<std::string>();
    j.state = parse_state(r[6].as<std::string>());
    j.attempts = r[7].as<int>();
    j.max_attempts = r[8].as<int>();
    j.not_before_ms = r[9].as<std::int64_t>();
    j.lease_owner = r[10].as<std::string>();
    j.lease_token = r[11].as<std::string>();
    j.lease_expires_ms = opt(r[12]);
    j.heartbeat_ms = opt(r[13]);
    j.finished_ms = opt(r[14]);
    j.applied_ms = opt(r[15]);
    j.last_error = r[16].as<std::string>();
    j.created_ms = r[17].as<std::int64_t>();
    j.updated_ms = r[18].as<std::int64_t>();
    return j;
}

// 128 random bits: a lease's identity, so that a worker whose lease was taken over cannot commit.
std::string new_token() {
    std::random_device rd;
    static const char* kHex = "0123456789abcdef";
    std::string t;
    for (int i = 0; i < 4; ++i) {
        const auto v = rd();
        for (int k = 0; k < 8; ++k) t += kHex[(v >> (4 * k)) & 0xF];
    }
    return t;
}

// A field's text parsed as a double: PostgreSQL 15 prints the shortest text that reads back exactly.
double real(const pqxx::field& f) { return std::strtod(f.c_str(), nullptr); }

struct Receiver final : pqxx::notification_receiver {
    Receiver(pqxx::connection_base& c, const std::string& channel) : pqxx::notification_receiver(c, channel) {}
    void operator()(const std::string&, int) override { ++arrived; }
    int arrived = 0;
};

}  // namespace

std::string_view to_string(FleetJobState state) {
    switch (state) {
        case FleetJobState::kQueued: return "queued";
        case FleetJobState::kLeased: return "leased";
        case FleetJobState::kDone: return "done";
        case FleetJobState::kFailed: return "failed";
        case FleetJobState::kDead: return "dead";
    }
    return "dead";
}

struct FleetJobQueue::Impl {
    explicit Impl(const std::string& conninfo) : connection(conninfo) {}
    pqxx::connection connection;
    std::unique_ptr<Receiver> receiver;
};

FleetJobQueue::FleetJobQueue(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
FleetJobQueue::FleetJobQueue(FleetJobQueue&&) noexcept = default;
FleetJobQueue& FleetJobQueue::operator=(FleetJobQueue&&) noexcept = default;
FleetJobQueue::~FleetJobQueue() = default;

FleetJobQueue FleetJobQueue::open(const std::string& url, const std::string& actor) {
    CentralOptions options;
    options.actor = actor;
    try {
        CentralCatalogue::open(url, options);  // checks the URL, migrates to this build's schema
    } catch (const Error& e) {
        throw Error(e.code(), one_line(e.what()));  // libpq's messages run over several lines
    }
    try {
        return FleetJobQueue(std::make_unique<Impl>(detail::central_conninfo(url, 10)));
    } catch (...) {
        rethrow_pq("cannot connect to the central catalogue");
    }
}

SubmitOutcome FleetJobQueue::submit(const FleetJobSubmit& s) {
    if (s.max_attempts < 1) throw_error(ErrorCode::kInvalidArgument, "a job needs at least one attempt");
    try {
        // Two rounds at most: the equal job found may finish between the insert and the look-up.
        for (int round = 0; round < 3; ++round) {
            pqxx::work tx(impl_->connection);
            const auto inserted = tx.exec_params(
                std::string("INSERT INTO fleet_jobs(station, subject_id, kind, options, inputs_sha256, max_attempts, "
                            "created_ms, updated_ms) VALUES ($1, $2, $3, $4, $5, $6, ") +
                    kNow + ", " + kNow +
                    ") ON CONFLICT (station, subject_id, inputs_sha256) WHERE state IN ('queued','leased','failed') "
                    "DO NOTHING RETURNING id",
                s.station, s.subject_id, s.kind, s.options_json, s.inputs_sha256, s.max_attempts);
            if (!inserted.empty()) {
                const auto id = inserted[0][0].as<std::int64_t>();
                tx.exec_params("SELECT pg_notify('fleet_jobs', $1)", std::to_string(id));
                tx.commit();
                return {id, true};
            }
            const auto existing = tx.exec_params(
                "SELECT id FROM fleet_jobs WHERE station = $1 AND subject_id = $2 AND inputs_sha256 = $3 AND state IN "
                "('queued','leased','failed')",
                s.station, s.subject_id, s.inputs_sha256);
            tx.commit();
            if (!existing.empty()) return {existing[0][0].as<std::int64_t>(), false};
        }
        throw_error(ErrorCode::kBusy, "cannot submit the job: the equal job kept changing state");
    } catch (...) {
        rethrow_pq("cannot submit a job to the central catalogue");
    }
}

std::optional<FleetJob> FleetJobQueue::claim(const std::string& owner, std::int64_t lease_ms) {
    try {
        // Bounded: each round either claims, finds nothing, or buries one expired job for good.
        for (int round = 0; round < 64; ++round) {
            pqxx::work tx(impl_->connection);
            const auto r = tx.exec(std::string("SELECT id, state, attempts, max_attempts, coalesce(lease_owner, '') FROM fleet_jobs "
                                               "WHERE (state IN ('queued','failed') AND not_before_ms <= ") +
                                   kNow + ") OR (state = 'leased' AND lease_expires_ms < " + kNow +
                                   ") ORDER BY id LIMIT 1 FOR UPDATE SKIP LOCKED");
            if (r.empty()) {
                tx.commit();
                return std::nullopt;
            }
            const auto id = r[0][0].as<std::int64_t>();
            const auto state = r[0][1].as<std::string>();
            const auto attempts = r[0][2].as<int>();
            if (state == "leased" && attempts >= r[0][3].as<int>()) {
                tx.exec_params(std::string("UPDATE fleet_jobs SET state = 'dead', last_error = $2, lease_expires_ms = NULL, "
                                           "finished_ms = ") + kNow + ", updated_ms = " + kNow + " WHERE id = $1",
                               id, "lease expired after attempt " + std::to_string(attempts) + " (worker " +
                                       r[0][4].as<std::string>() + " lost)");
                tx.commit();
                continue;
            }
            const auto claimed = tx.exec_params(
                std::string("UPDATE fleet_jobs SET state = 'leased', attempts = attempts + 1, lease_owner = $2, lease_token = $3, "
                            "lease_expires_ms = ") + kNow + " + $4, heartbeat_ms = " + kNow + ", updated_ms = " + kNow +
                    " WHERE id = $1 RETURNING " + kJobColumns,
                id, owner, new_token(), lease_ms);
            tx.commit();
            return job_of(claimed[0]);
        }
        return std::nullopt;
    } catch (...) {
        rethrow_pq("cannot claim a job");
    }
}

bool FleetJobQueue::heartbeat(std::int64_t job, const std::string& token, std::int64_t lease_ms) {
    try {
        pqxx::work tx(impl_->connection);
        const auto r = tx.exec_params(std::string("UPDATE fleet_jobs SET lease_expires_ms = ") + kNow +
                                          " + $3, heartbeat_ms = " + kNow +
                                          " WHERE id = $1 AND lease_token = $2 AND state = 'leased' RETURNING id",
                                      job, token, lease_ms);
        tx.commit();
        return !r.empty();
    } catch (...) {
        rethrow_pq("cannot extend the lease of job " + std::to_string(job));
    }
}

bool FleetJobQueue::complete(std::int64_t job, const std::string& token, const std::vector<FleetJobResult>& results,
                             const std::function<void(const FleetJobResult&)>& store_blobs) {
    try {
        pqxx::work tx(impl_->connection);
        // The row lock serialises this with a claim that would take the lease over, and with an
        // erasure (send_tombstone locks the subject's jobs before it reads their results).
        const auto r = tx.exec_params("SELECT state, coalesce(lease_token, '') FROM fleet_jobs WHERE id = $1 FOR UPDATE", job);
        if (r.empty() || r[0][0].as<std::string>() != "leased" || r[0][1].as<std::string>() != token) return false;
        std::int64_t seq = 0;
        for (const auto& res : results) {
            if (store_blobs) {
                // Held until the commit: a removal of these keys skips them meanwhile (and one under
                // way makes this wait, after which the blob is stored again).
                for (const auto* key : {&res.object_key, &res.topology_key})
                    if (!key->empty()) tx.exec_params(std::string("SELECT pg_advisory_xact_lock_shared(") + kBlobLock + ")", *key);
                store_blobs(res);
            }
            tx.exec_params(
                "INSERT INTO fleet_job_results(job_id, seq, pose, kind, capture_id, level, object_key, topology_key, "
                "provenance) VALUES ($1, $2, $3, $4, NULLIF($5, 0), $6, $7, NULLIF($8, ''), $9)",
                job, ++seq, res.pose, res.kind, res.capture_id.value_or(0), res.level, res.object_key, res.topology_key,
                res.provenance_json);
        }
        tx.exec_params(std::string("UPDATE fleet_jobs SET state = 'done', last_error = '', lease_expires_ms = NULL, finished_ms = ") +
                           kNow + ", updated_ms = " + kNow + " WHERE id = $1",
                       job);
        tx.commit();
        return true;
    } catch (...) {
        rethrow_pq("cannot complete job " + std::to_string(job));
    }
}

FailOutcome FleetJobQueue::fail(std::int64_t job, const std::string& token, const std::string& error, std::int64_t backoff_ms) {
    try {
        pqxx::work tx(impl_->connection);
        const auto r = tx.exec_params(
            "SELECT state, coalesce(lease_token, ''), attempts, max_attempts FROM fleet_jobs WHERE id = $1 FOR UPDATE", job);
        if (r.empty() || r[0][0].as<std::string>() != "leased" || r[0][1].as<std::string>() != token) return {};
        const auto attempts = r[0][2].as<std::int64_t>();
        FailOutcome out;
        out.applied = true;
        const std::string message = one_line(error);
        if (attempts >= r[0][3].as<std::int64_t>()) {
            out.dead = true;
            tx.exec_params(std::string("UPDATE fleet_jobs SET state = 'dead', last_error = $2, lease_expires_ms = NULL, finished_ms = ") +
                               kNow + ", updated_ms = " + kNow + " WHERE id = $1",
                           job, message);
        } else {
            std::int64_t delay = std::max<std::int64_t>(0, backoff_ms);
            for (std::int64_t i = 1; i < attempts && delay < kMaxBackoffMs; ++i) delay *= 2;
            delay = std::min(delay, kMaxBackoffMs);
            const auto u = tx.exec_params(std::string("UPDATE fleet_jobs SET state = 'failed', last_error = $2, lease_expires_ms = NULL, "
                                                      "not_before_ms = ") + kNow + " + $3, updated_ms = " + kNow +
                                              " WHERE id = $1 RETURNING not_before_ms",
                                          job, message, delay);
            out.retry_at_ms = u[0][0].as<std::int64_t>();
        }
        tx.commit();
        return out;
    } catch (...) {
        rethrow_pq("cannot record the failure of job " + std::to_string(job));
    }
}

bool FleetJobQueue::release(std::int64_t job, const std::string& token) {
    try {
        pqxx::work tx(impl_->connection);
        const auto r = tx.exec_params(
            std::string("UPDATE fleet_jobs SET state = 'queued', attempts = greatest(attempts - 1, 0), lease_expires_ms = NULL, "
                        "updated_ms = ") + kNow + " WHERE id = $1 AND lease_token = $2 AND state = 'leased' RETURNING id",
            job, token);
        if (!r.empty()) tx.exec_params("SELECT pg_notify('fleet_jobs', $1)", std::to_string(job));
        tx.commit();
        return !r.empty();
    } catch (...) {
        rethrow_pq("cannot release job " + std::to_string(job));
    }
}

bool FleetJobQueue::wait_for_work(std::int64_t timeout_ms) {
    try {
        if (!impl_->receiver) impl_->receiver = std::make_unique<Receiver>(impl_->connection, "fleet_jobs");
        impl_->receiver->arrived = 0;
        impl_->connection.get_notifs();
        if (impl_->receiver->arrived > 0) return true;
        const auto t = std::max<std::int64_t>(0, timeout_ms);
        impl_->connection.await_notification(static_cast<long>(t / 1000), static_cast<long>((t % 1000) * 1000));
        return impl_->receiver->arrived > 0;
    } catch (...) {
        rethrow_pq("cannot wait for jobs");
    }
}

std::optional<std::int64_t> FleetJobQueue::next_claimable_ms() {
    try {
        pqxx::read_transaction tx(impl_->connection);
        const auto r = tx.exec(
            "SELECT min(CASE WHEN state = 'leased' THEN lease_expires_ms ELSE not_before_ms END) FROM fleet_jobs "
            "WHERE state IN ('queued','failed','leased')");
        return opt(r[0][0]);
    } catch (...) {
        rethrow_pq("cannot read the job queue");
    }
}

std::int64_t FleetJobQueue::pending_jobs() {
    try {
        pqxx::read_transaction tx(impl_->connection);
        return tx.exec1("SELECT count(*) FROM fleet_jobs WHERE state IN ('queued','failed','leased')")[0].as<std::int64_t>();
    } catch (...) {
        rethrow_pq("cannot read the job queue");
    }
}

std::int64_t FleetJobQueue::now_ms() {
    try {
        pqxx::read_transaction tx(impl_->connection);
        return tx.exec1(std::string("SELECT ") + kNow)[0].as<std::int64_t>();
    } catch (...) {
        rethrow_pq("cannot read the centre's clock");
    }
}

FleetJob FleetJobQueue::job(std::int64_t id) {
    try {
        pqxx::read_transaction tx(impl_->connection);
        const auto r = tx.exec_params(std::string("SELECT ") + kJobColumns + " FROM fleet_jobs WHERE id = $1", id);
        if (r.empty()) throw_error(ErrorCode::kNotFound, "no job " + std::to_string(id) + " at the centre");
        return job_of(r[0]);
    } catch (...) {
        rethrow_pq("cannot read job " + std::to_string(id));
    }
}

std::vector<FleetJob> FleetJobQueue::jobs(const std::string& station) {
    try {
        pqxx::read_transaction tx(impl_->connection);
        const auto r = tx.exec_params(std::string("SELECT ") + kJobColumns +
                                          ", (SELECT count(*) FROM fleet_job_results x WHERE x.job_id = j.id) FROM fleet_jobs j "
                                          "WHERE $1 = '' OR station = $1 ORDER BY id DESC",
                                      station);
        std::vector<FleetJob> out;
        for (const auto& row : r) {
            out.push_back(job_of(row));
            out.back().results = row[19].as<std::int64_t>();
        }
        return out;
    } catch (...) {
        rethrow_pq("cannot list the jobs");
    }
}

std::vector<FleetJobResult> FleetJobQueue::results(std::int64_t job) {
    try {
        pqxx::read_transaction tx(impl_->connection);
        const auto r = tx.exec_params(
            "SELECT seq, pose, kind, capture_id, coalesce(level, 0), object_key, coalesce(topology_key, ''), provenance "
            "FROM fleet_job_results WHERE job_id = $1 ORDER BY seq",
            job);
        std::vector<FleetJobResult> out;
        for (const auto& row : r)
            out.push_back({row[0].as<std::int64_t>(), row[1].as<std::string>(), row[2].as<std::string>(), opt(row[3]),
                           row[4].as<int>(), row[5].as<std::string>(), row[6].as<std::string>(), row[7].as<std::string>()});
        return out;
    } catch (...) {
        rethrow_pq("cannot read the results of job " + std::to_string(job));
    }
}

std::vector<FleetJob> FleetJobQueue::unapplied(const std::string& station) {
    try {
        pqxx::read_transaction tx(impl_->connection);
        const auto r = tx.exec_params(std::string("SELECT ") + kJobColumns +
                                          " FROM fleet_jobs WHERE station = $1 AND state = 'done' AND applied_ms IS NULL ORDER BY id",
                                      station);
        std::vector<FleetJob> out;
        for (const auto& row : r) out.push_back(job_of(row));
        return out;
    } catch (...) {
        rethrow_pq("cannot list the finished jobs");
    }
}

void FleetJobQueue::mark_applied(std::int64_t job) {
    try {
        pqxx::work tx(impl_->connection);
        tx.exec_params(std::string("UPDATE fleet_jobs SET applied_ms = ") + kNow + " WHERE id = $1", job);
        tx.commit();
    } catch (...) {
        rethrow_pq("cannot mark job " + std::to_string(job) + " applied");
    }
}

int FleetJobQueue::remove_unreferenced_blobs(const ObjectStore& store, const std::vector<std::string>& keys) {
    int removed = 0;
    for (const auto& key : std::set<std::string>(keys.begin(), keys.end())) {
        if (key.empty()) continue;
        try {
            pqxx::work tx(impl_->connection);
            // Not waiting: a completion holding the key is about to name it.
            if (!tx.exec_params1(std::string("SELECT pg_try_advisory_xact_lock(") + kBlobLock + ")", key)[0].as<bool>()) continue;
            if (!tx.exec_params("SELECT 1 FROM fleet_job_results WHERE object_key = $1 OR topology_key = $1 LIMIT 1", key).empty())
                continue;
            // Still under the lock: a completion naming the key meanwhile waits, then stores it again.
            store.remove(key);
            tx.commit();
            ++removed;
        } catch (...) {
            rethrow_pq("cannot remove the result blob " + key);
        }
    }
    return removed;
}

CentralSubjectRecords FleetJobQueue::subject_records(const std::string& station, std::int64_t subject_id) {
    try {
        // One snapshot: a station's sync replaces the subject's tree in one transaction.
        pqxx::work tx(impl_->connection);
        tx.exec("SET TRANSACTION ISOLATION LEVEL REPEATABLE READ READ ONLY");
        if (tx.exec_params("SELECT 1 FROM subjects WHERE station = $1 AND id = $2", station, subject_id).empty())
            throw_error(ErrorCode::kNotFound, "no subject " + station + "/" + std::to_string(subject_id) + " at the centre");
        CentralSubjectRecords out;
        std::map<std::int64_t, std::size_t> capture_index;
        for (const auto& row : tx.exec_params(
                 "SELECT c.id, c.session_id, c.pose, c.attempt, c.captured_ms, c.verdict FROM captures c JOIN sessions s ON "
                 "s.station = c.station AND s.id = c.session_id WHERE c.station = $1 AND s.subject_id = $2 ORDER BY c.id",
                 station, subject_id)) {
            Capture c;
            c.id = CaptureId(row[0].as<std::int64_t>());
            c.session = SessionId(row[1].as<std::int64_t>());
            c.subject = SubjectId(subject_id);
            c.pose = row[2].as<std::string>();
            c.attempt = row[3].as<int>();
            c.captured_ms = row[4].as<std::int64_t>();
            const auto verdict = row[5].as<std::string>();
            c.verdict = verdict == "accepted" ? CaptureVerdict::kAccepted
                        : verdict == "rejected" ? CaptureVerdict::kRejected
                                                : CaptureVerdict::kPending;
            capture_index[c.id.value] = out.captures.size();
            out.captures.push_back(std::move(c));
        }
        for (const auto& row : tx.exec_params(
                 "SELECT cf.capture_id, cf.role, r.kind, cf.sha256, r.size FROM capture_files cf JOIN raw_files r ON r.sha256 = "
                 "cf.sha256 JOIN captures c ON c.station = cf.station AND c.id = cf.capture_id JOIN sessions s ON s.station = "
                 "c.station AND s.id = c.session_id WHERE cf.station = $1 AND s.subject_id = $2 ORDER BY cf.capture_id, cf.role",
                 station, subject_id)) {
            const auto it = capture_index.find(row[0].as<std::int64_t>());
            if (it == capture_index.end()) continue;
            out.captures[it->second].files.push_back(
                {row[1].as<std::string>(), row[2].as<std::string>(), row[3].as<std::string>(), row[4].as<std::int64_t>()});
        }
        std::map<std::int64_t, std::size_t> set_index;
        for (const auto& row : tx.exec_params(
                 "SELECT ls.id, ls.capture_id, ls.author, ls.created_ms FROM landmark_sets ls JOIN captures c ON c.station = "
                 "ls.station AND c.id = ls.capture_id JOIN sessions s ON s.station = c.station AND s.id = c.session_id "
                 "WHERE ls.station = $1 AND s.subject_id = $2 ORDER BY ls.id",
                 station, subject_id)) {
            LandmarkSet set;
            set.id = LandmarkSetId(row[0].as<std::int64_t>());
            set.capture = CaptureId(row[1].as<std::int64_t>());
            set.author = row[2].as<std::string>();
            set.created_ms = row[3].as<std::int64_t>();
            set_index[set.id.value] = out.landmark_sets.size();
            out.landmark_sets.push_back(std::move(set));
        }
        std::map<std::int64_t, std::vector<std::array<double, 3>>> points;
        for (const auto& row : tx.exec_params(
                 "SELECT l.set_id, l.name, l.x::text, l.y::text, l.z::text FROM landmarks l JOIN landmark_sets ls ON ls.station = "
                 "l.station AND ls.id = l.set_id JOIN captures c ON c.station = ls.station AND c.id = ls.capture_id JOIN sessions s "
                 "ON s.station = c.station AND s.id = c.session_id WHERE l.station = $1 AND s.subject_id = $2 ORDER BY l.set_id, l.idx",
                 station, subject_id)) {
            const auto it = set_index.find(row[0].as<std::int64_t>());
            if (it == set_index.end()) continue;
            out.landmark_sets[it->second].names.push_back(row[1].as<std::string>());
            points[row[0].as<std::int64_t>()].push_back({real(row[2]), real(row[3]), real(row[4])});
        }
        for (auto& set : out.landmark_sets) {
            const auto& p = points[set.id.value];
            set.positions.resize(static_cast<Eigen::Index>(p.size()), 3);
            for (std::size_t i = 0; i < p.size(); ++i)
                for (int k = 0; k < 3; ++k) set.positions(static_cast<Eigen::Index>(i), k) = p[i][static_cast<std::size_t>(k)];
        }
        tx.commit();
        return out;
    } catch (...) {
        rethrow_pq("cannot read subject " + station + "/" + std::to_string(subject_id) + " at the centre");
    }
}

void FleetJobQueue::ping() {
    try {
        pqxx::nontransaction tx(impl_->connection);
        tx.exec("SELECT 1");
    } catch (...) {
        rethrow_pq("cannot reach the central catalogue");
    }
}

}  // namespace facestation::fleet
