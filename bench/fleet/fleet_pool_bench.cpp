// Processing pool benchmarks against a running cluster (tests/fleet/cluster up BUILD):
//  - dispatch latency: a job submitted (commit) until an idle worker's claim returns it, p50/p95, for
//    a worker woken by LISTEN/NOTIFY and for one polling every 50 ms; baseline: a bare `SELECT 1`
//    round trip on the same server in the same run. Target p95 <= 50 ms.
//  - scaling: one job for each of N simulated subjects (8 FINE scans each, enrolled once by the
//    built CLI, sent to the centre by `fleet sync`, queued by `fleet submit`), finished by one
//    `facestation worker` process and by two, in alternating rounds. Target: two workers >= 1.8x the
//    rate of one.
// Without FACESTATION_FLEET_ENV every benchmark is skipped with a message.
//   bash tests/fleet/cluster up build
//   FACESTATION_FLEET_ENV=build/fleet-cluster.env build/bench/fleet/fleet_pool_bench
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
#include <numeric>
#include <pqxx/pqxx>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "facestation/core/error.h"
#include "facestation/core/stats.h"
#include "facestation/fleet/fleet_jobs.h"
#include "facestation/fleet/fleet_sync.h"
#include "facestation/storage/catalogue.h"

namespace {

namespace st = facestation::storage;
namespace fleet = facestation::fleet;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// The cluster's KEY=VALUE settings; none when the file cannot be read (the benchmark then says why).
std::map<std::string, std::string> read_env_file(const std::string& path) {
    try {
        return fleet::read_key_value_file(path);
    } catch (const facestation::Error&) {
        return {};
    }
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
        fleet::apply_fleet_secrets({c->s3_env});  // once, before any thread starts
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
    auto queue = fleet::FleetJobQueue::open(c->url, "bench");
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
    auto submitter = fleet::FleetJobQueue::open(c->url, "bench");
    std::mutex m;
    std::condition_variable cv;
    std::int64_t claimed_job = 0;
    Clock::time_point claimed_at;
    std::atomic<bool> stop{false};
    std::thread worker([&] {
        auto queue = fleet::FleetJobQueue::open(c->url, "bench-worker");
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
        fleet::FleetJobSubmit s;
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

// The throughput runs' subjects: kSubjects simulated people (neutral, six expressions and eyes
// closed, 8 FINE scans each), enrolled by the CLI without processing and sent to the centre once.
constexpr int kSubjects = 4;
struct Subjects {
    fs::path dir;
    std::vector<std::string> codes;
    std::string error;
};
const Subjects& subjects() {
    static const Subjects s = [] {
        Subjects s;
        auto* c = cluster();
        s.dir = fs::temp_directory_path() / ("facestation-pool-bench-" + std::to_string(getpid()));
        fs::remove_all(s.dir);
        fs::create_directories(s.dir);
        const std::string cli = FACESTATION_CLI_PATH;
        const std::string data = (s.dir / "station").string();
        const std::string quiet = " >>" + (s.dir / "log.txt").string() + " 2>&1";
        const auto run = [&](const std::string& args) { return std::system((cli + " " + args + quiet).c_str()) == 0; };
        bool ok = true;
        for (int i = 0; ok && i < kSubjects; ++i) {
            std::fprintf(stderr, "fleet_pool_bench: enrolling subject %d of %d\n", i + 1, kSubjects);
            ok = run("enrol --sim --no-process --behaviour still --subject-seed " + std::to_string(20 + i) + " --data " + data);
        }
        ok = ok && run("fleet join --data " + data + " --central " + c->url + " --store " + c->s3_url +
                       " --bucket pool-bench --station bench --secrets " + c->pg_env + " --secrets " + c->s3_env) &&
             run("fleet sync --once --data " + data);
        if (!ok) {
            s.error = "cannot enrol and sync the benchmark's subjects (see " + (s.dir / "log.txt").string() + ")";
            return s;
        }
        for (const auto& subject : st::Catalogue(s.dir / "station").registry().subjects()) s.codes.push_back(subject.pseudonym);
        return s;
    }();
    // Removed at exit; kept when the set-up failed, for its log.
    static const struct Cleanup {
        fs::path dir;
        ~Cleanup() {
            std::error_code ec;
            if (!dir.empty()) fs::remove_all(dir, ec);
        }
    } cleanup{s.error.empty() ? s.dir : fs::path()};
    return s;
}

// Busy CPU seconds of the whole machine (every core, /proc/stat), for cores_used_machine: it says
// whether the machine had the cores to give, and how much the gateway and PostgreSQL took.
double machine_busy_s() {
    std::ifstream in("/proc/stat");
    std::string cpu;
    double user = 0, nice = 0, system = 0, idle = 0, iowait = 0, irq = 0, softirq = 0;
    in >> cpu >> user >> nice >> system >> idle >> iowait >> irq >> softirq;
    return (user + nice + system + irq + softirq) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

double children_cpu_s() {
    rusage u{};
    getrusage(RUSAGE_CHILDREN, &u);
    return u.ru_utime.tv_sec + u.ru_stime.tv_sec + (u.ru_utime.tv_usec + u.ru_stime.tv_usec) / 1e6;
}

// One round: one job per subject (the subject's whole processing, as `fleet submit` queues it: the
// pipeline's default refinement), finished by `workers` `facestation worker --once` processes:
// separate processes, as separate machines would be, each with its own connections and no shared memory.
struct Round {
    double wall_s = 0, worker_cores = 0, machine_cores = 0;
    int done = 0;
    std::string error;
};
Round pool_round(const Cluster& c, const Subjects& s, int workers) {
    Round round;
    const std::string cli = FACESTATION_CLI_PATH;
    const std::string log = (s.dir / "log.txt").string();
    std::string codes;
    for (const auto& code : s.codes) codes += " " + code;
    // A subject whose last job is done gets a new one: the queue only merges jobs still open.
    if (std::system((cli + " fleet submit --data " + (s.dir / "station").string() + codes + " >>" + log + " 2>&1").c_str()) != 0) {
        round.error = "fleet submit failed (see " + log + ")";
        return round;
    }
    const auto t0 = Clock::now();
    const double cpu0 = children_cpu_s(), busy0 = machine_busy_s();
    std::vector<fs::path> reports;
    for (int w = 0; w < workers; ++w) reports.push_back(s.dir / ("worker-" + std::to_string(w) + ".json"));
    std::atomic<int> failures{0};
    std::vector<std::thread> threads;
    for (int w = 0; w < workers; ++w)
        threads.emplace_back([&, w] {
            const std::string cmd = cli + " worker --once --json --central " + c.url + " --store " + c.s3_url +
                                    " --bucket pool-bench --secrets " + c.pg_env + " --secrets " + c.s3_env + " --name bench-" +
                                    std::to_string(w) + " >" + reports[w].string() + " 2>>" + log;
            if (std::system(cmd.c_str()) != 0) ++failures;
        });
    for (auto& t : threads) t.join();
    round.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
    round.worker_cores = (children_cpu_s() - cpu0) / round.wall_s;
    round.machine_cores = (machine_busy_s() - busy0) / round.wall_s;
    if (failures > 0) round.error = "a worker failed (see " + log + ")";
    for (const auto& r : reports) {
        std::ifstream in(r);
        const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        const auto at = text.find("\"done\":");  // the report's count of jobs done
        if (at != std::string::npos) round.done += std::atoi(text.c_str() + at + 7);
    }
    return round;
}

// Two workers against one: kPairs pairs of rounds, one worker then two, so a drift of the machine's
// speed over the run (seen here: rounds of the same work 37-48 s apart) falls on both sides of each
// pair's ratio. The baseline is the one-worker round of the same pair.
constexpr int kPairs = 3;
void BM_PoolScaling_TwoWorkersOverOne(benchmark::State& state) {
    auto* c = cluster();
    if (!c) {
        state.SkipWithError(kNoCluster);
        return;
    }
    const auto& s = subjects();
    if (!s.error.empty()) {
        state.SkipWithError(s.error.c_str());
        return;
    }
    std::vector<double> ratios, one_rate, two_rate, one_cores, two_cores, machine_two;
    int done = 0;
    for (auto _ : state) {
        for (int pair = 0; pair < kPairs; ++pair) {
            const Round one = pool_round(*c, s, 1);
            const Round two = one.error.empty() ? pool_round(*c, s, 2) : Round{};
            for (const auto* r : {&one, &two})
                if (!r->error.empty()) {
                    state.SkipWithError(r->error.c_str());
                    return;
                }
            one_rate.push_back(60.0 * one.done / one.wall_s);
            two_rate.push_back(60.0 * two.done / two.wall_s);
            ratios.push_back(two_rate.back() / one_rate.back());
            one_cores.push_back(one.worker_cores);
            two_cores.push_back(two.worker_cores);
            machine_two.push_back(two.machine_cores);
            done += one.done + two.done;
            std::fprintf(stderr, "fleet_pool_bench: pair %d: one worker %.2f subjects/min (%.2f cores), two %.2f (%.2f cores): %.2fx\n",
                         pair + 1, one_rate.back(), one.worker_cores, two_rate.back(), two.worker_cores, ratios.back());
        }
    }
    const auto mean = [](const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0) / v.size(); };
    state.counters["ratio_mean"] = mean(ratios);
    state.counters["ratio_min"] = *std::min_element(ratios.begin(), ratios.end());
    state.counters["ratio_max"] = *std::max_element(ratios.begin(), ratios.end());
    state.counters["one_subjects_per_min"] = mean(one_rate);
    state.counters["two_subjects_per_min"] = mean(two_rate);
    state.counters["one_cores"] = mean(one_cores);
    state.counters["two_cores"] = mean(two_cores);
    state.counters["machine_cores_two"] = mean(machine_two);
    state.counters["jobs_done"] = done;
}
BENCHMARK(BM_PoolScaling_TwoWorkersOverOne)->Unit(benchmark::kSecond)->UseRealTime()->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
