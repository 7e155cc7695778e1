// Processing pool benchmarks against a running cluster (tests/fleet/cluster up BUILD):
//  - dispatch latency: a job submitted (commit) until an idle worker's claim returns it, p50/p95, for
//    a worker woken by LISTEN/NOTIFY and for one polling every 50 ms; baseline: a bare `SELECT 1`
//    round trip on the same server in the same run. Target p95 <= 50 ms.
//  - throughput: N jobs of one simulated subject (enrolled once by the built CLI, sent to the centre
//    by `fleet sync`), finished by one worker and by two (threads of this process, each with its own
//    connections, as separate machines would have). Target: two workers >= 1.8x the rate of one.
// Without FACESTATION_FLEET_ENV every benchmark is skipped with a message.
//   bash tests/fleet/cluster up build
//   FACESTATION_FLEET_ENV=build/fleet-cluster.env build/bench/storage/fleet_pool_bench
//   bash tests/fleet/cluster down build
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <pqxx/pqxx>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "facestation/capture/fleet_worker.h"
#include "facestation/capture/processing_jobs.h"
#include "facestation/core/stats.h"
#include "facestation/storage/catalogue.h"
#include "facestation/storage/fleet_jobs.h"
#include "facestation/storage/fleet_sync.h"

namespace {

namespace st = facestation::storage;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

std::map<std::string, std::string> read_env_file(const std::string& path) {
    std::map<std::string, std::string> values;
    std::ifstream in(path);
    std::string line;
    while (std::getline(in, line)) {
        const auto eq = line.find('=');
        if (eq != std::string::npos && !line.empty() && line[0] != '#') values[line.substr(0, eq)] = line.substr(eq + 1);
    }
    return values;
}

// The cluster's settings and a throw-away database for this run (dropped at exit).
struct Cluster {
    std::string pg_env, s3_env, s3_url, admin_url, url;
    std::string db;
    ~Cluster() {
        if (db.empty()) return;
        try {
            pqxx::connection admin(admin_url);
            pqxx::nontransaction tx(admin);
            tx.exec("DROP DATABASE IF EXISTS " + db + " WITH (FORCE)");
        } catch (...) {
        }
    }
};

Cluster* cluster() {
    static std::unique_ptr<Cluster> c = []() -> std::unique_ptr<Cluster> {
        const char* env = std::getenv("FACESTATION_FLEET_ENV");
        if (!env) return nullptr;
        auto c = std::make_unique<Cluster>();
        const auto values = read_env_file(env);
        if (!values.count("FACESTATION_PG_ENV")) return nullptr;
        c->pg_env = values.at("FACESTATION_PG_ENV");
        c->s3_env = values.at("FACESTATION_S3_ENV");
        const auto pg = read_env_file(c->pg_env);
        setenv("PGPASSFILE", pg.at("PGPASSFILE").c_str(), 1);
        st::apply_fleet_secrets({c->s3_env});  // once, before any thread starts
        c->s3_url = read_env_file(c->s3_env).at("FACESTATION_S3_URL");
        c->admin_url = pg.at("FACESTATION_PG_URL");
        c->db = "fleet_bench_" + std::to_string(getpid());
        pqxx::connection admin(c->admin_url);
        pqxx::nontransaction tx(admin);
        tx.exec("DROP DATABASE IF EXISTS " + c->db);
        tx.exec("CREATE DATABASE " + c->db);
        c->url = c->admin_url.substr(0, c->admin_url.rfind('/')) + "/" + c->db;
        return c;
    }();
    return c.get();
}

constexpr const char* kNoCluster = "no cluster: set FACESTATION_FLEET_ENV (bash tests/fleet/cluster up BUILD)";

// Nearest-rank percentiles (core/stats.h's summarise gives p95 and max but no median).
void report_latencies(benchmark::State& state, std::vector<double> ms) {
    if (ms.empty()) return;
    std::sort(ms.begin(), ms.end());
    const auto rank = [&](double p) { return ms[std::min(ms.size() - 1, static_cast<std::size_t>(std::ceil(p * ms.size())) - 1)]; };
    state.counters["p50_ms"] = rank(0.50);
    state.counters["p95_ms"] = facestation::summarise(ms).p95;
    state.counters["max_ms"] = ms.back();
}

// Baseline: the round trip of `SELECT 1` on an open connection.
void BM_SelectRoundTrip(benchmark::State& state) {
    auto* c = cluster();
    if (!c) {
        state.SkipWithError(kNoCluster);
        return;
    }
    auto queue = st::FleetJobQueue::open(c->url, "bench");
    std::vector<double> ms;
    for (auto _ : state) {
        const auto t0 = Clock::now();
        queue.ping();
        ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    }
    report_latencies(state, ms);
}
BENCHMARK(BM_SelectRoundTrip)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(200);

// Second baseline: one committed INSERT (a WAL flush), what a submit and a claim each cost at least.
void BM_CommitRoundTrip(benchmark::State& state) {
    auto* c = cluster();
    if (!c) {
        state.SkipWithError(kNoCluster);
        return;
    }
    pqxx::connection conn(c->url);
    pqxx::nontransaction(conn).exec("CREATE TABLE IF NOT EXISTS bench_commit(x bigint)");
    std::vector<double> ms;
    std::int64_t i = 0;
    for (auto _ : state) {
        const auto t0 = Clock::now();
        pqxx::work tx(conn);
        tx.exec_params("INSERT INTO bench_commit VALUES ($1)", ++i);
        tx.commit();
        ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    }
    report_latencies(state, ms);
}
BENCHMARK(BM_CommitRoundTrip)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(200);

// Submit -> claimed by an idle worker thread. listen: woken by NOTIFY; otherwise polling every 50 ms.
void dispatch(benchmark::State& state, bool listen) {
    auto* c = cluster();
    if (!c) {
        state.SkipWithError(kNoCluster);
        return;
    }
    auto submitter = st::FleetJobQueue::open(c->url, "bench");
    std::mutex m;
    std::condition_variable cv;
    std::int64_t claimed_job = 0;
    Clock::time_point claimed_at;
    std::atomic<bool> stop{false};
    std::thread worker([&] {
        auto queue = st::FleetJobQueue::open(c->url, "bench-worker");
        while (!stop) {
            auto job = queue.claim("bench-worker", 30000);
            if (!job) {
                if (listen) queue.wait_for_work(200);
                else std::this_thread::sleep_for(std::chrono::milliseconds(50));
                continue;
            }
            {
                std::lock_guard lock(m);
                claimed_job = job->id;
                claimed_at = Clock::now();
            }
            cv.notify_all();
            queue.complete(job->id, job->lease_token, {});
        }
    });
    std::mt19937 rng(7);
    std::vector<double> ms;
    std::int64_t n = 0;
    for (auto _ : state) {
        // The worker goes idle (waiting) between jobs, as a pool does between enrolments.
        std::this_thread::sleep_for(std::chrono::milliseconds(20 + rng() % 40));
        st::FleetJobSubmit s;
        s.station = "bench";
        s.subject_id = ++n;
        s.inputs_sha256 = std::string(listen ? "l" : "p") + std::to_string(n) + "-" + std::to_string(getpid());
        const auto t0 = Clock::now();
        const auto id = submitter.submit(s).job;
        std::unique_lock lock(m);
        cv.wait_for(lock, std::chrono::seconds(5), [&] { return claimed_job == id; });
        ms.push_back(std::chrono::duration<double, std::milli>(claimed_at - t0).count());
    }
    stop = true;
    worker.join();
    report_latencies(state, ms);
}
void BM_DispatchLatency_ListenNotify(benchmark::State& state) { dispatch(state, true); }
void BM_DispatchLatency_Poll50ms(benchmark::State& state) { dispatch(state, false); }
BENCHMARK(BM_DispatchLatency_ListenNotify)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(100);
BENCHMARK(BM_DispatchLatency_Poll50ms)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(100);

// One simulated subject, enrolled by the CLI and sent to the centre, for the throughput runs.
struct Subject {
    fs::path dir;
    std::int64_t id = 0;
    std::string error;
};
const Subject& subject() {
    static const Subject s = [] {
        Subject s;
        auto* c = cluster();
        s.dir = fs::temp_directory_path() / ("facestation-pool-bench-" + std::to_string(getpid()));
        fs::remove_all(s.dir);
        fs::create_directories(s.dir);
        const std::string cli = FACESTATION_CLI_PATH;
        const std::string data = (s.dir / "station").string();
        const std::string quiet = " >" + (s.dir / "log.txt").string() + " 2>&1";
        if (std::system((cli + " enrol --sim --poses neutral,joy --no-process --behaviour still --subject-seed 9 --data " +
                         data + quiet).c_str()) != 0 ||
            std::system((cli + " fleet join --data " + data + " --central " + c->url + " --store " + c->s3_url +
                         " --bucket pool-bench --station bench --secrets " + c->pg_env + " --secrets " + c->s3_env + quiet).c_str()) != 0 ||
            std::system((cli + " fleet sync --once --data " + data + quiet).c_str()) != 0) {
            s.error = "cannot enrol and sync the benchmark's subject (see " + (s.dir / "log.txt").string() + ")";
            return s;
        }
        s.id = st::Catalogue(s.dir / "station").subjects().at(0).id.value;
        return s;
    }();
    return s;
}

// N jobs (arg 1) of the subject, finished by `workers` (arg 0) worker threads.
void BM_PoolThroughput(benchmark::State& state) {
    auto* c = cluster();
    if (!c) {
        state.SkipWithError(kNoCluster);
        return;
    }
    const auto& s = subject();
    if (!s.error.empty()) {
        state.SkipWithError(s.error.c_str());
        return;
    }
    const int workers = static_cast<int>(state.range(0));
    const int jobs = static_cast<int>(state.range(1));
    static int round = 0;
    auto queue = st::FleetJobQueue::open(c->url, "bench");
    const st::Catalogue cat(s.dir / "station");
    const auto inputs = facestation::capture::select_subject_inputs(cat, st::SubjectId(s.id));
    double total_s = 0.0, cpu_s = 0.0;
    int done = 0;
    // This process's CPU time (every worker thread): cores_used = CPU / wall says whether the machine
    // gave the workers the cores, on a machine shared with other work.
    const auto process_cpu_s = [] {
        rusage u{};
        getrusage(RUSAGE_SELF, &u);
        return u.ru_utime.tv_sec + u.ru_stime.tv_sec + (u.ru_utime.tv_usec + u.ru_stime.tv_usec) / 1e6;
    };
    for (auto _ : state) {
        state.PauseTiming();
        ++round;
        for (int i = 0; i < jobs; ++i) {
            st::FleetJobSubmit j;
            j.station = "bench";
            j.subject_id = s.id;
            j.options_json = "{\"refine\":\"none\",\"round\":" + std::to_string(round) + ",\"i\":" + std::to_string(i) + "}";
            j.inputs_sha256 = facestation::capture::subject_inputs_digest(inputs, j.options_json);
            queue.submit(j);
        }
        state.ResumeTiming();
        const auto t0 = Clock::now();
        const double cpu0 = process_cpu_s();
        std::vector<std::thread> threads;
        std::atomic<int> finished{0};
        for (int w = 0; w < workers; ++w)
            threads.emplace_back([&, w] {
                facestation::capture::FleetWorkerOptions o;
                o.central = c->url;
                o.store = c->s3_url;
                o.bucket = "pool-bench";
                o.name = "bench-" + std::to_string(w);
                o.once = true;
                finished += facestation::capture::run_fleet_worker(o).count("done");
            });
        for (auto& t : threads) t.join();
        total_s += std::chrono::duration<double>(Clock::now() - t0).count();
        cpu_s += process_cpu_s() - cpu0;
        done += finished;
    }
    state.counters["jobs_per_s"] = done / total_s;
    state.counters["jobs_done"] = done;
    state.counters["cores_used"] = cpu_s / total_s;
}
BENCHMARK(BM_PoolThroughput)->Args({1, 6})->Args({2, 6})->Unit(benchmark::kSecond)->UseRealTime()->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
