// `facestation worker`: one worker of the fleet's processing pool (fleet/fleet_worker.h) on any
// machine that reaches the centre and the object store. Thin: parse, run, print. SIGTERM and SIGINT
// stop it gracefully (no new claim; a job in the pipeline is finished, one still loading released).
#include <csignal>
#include <iostream>

#include "facestation/core/error.h"
#include "facestation/fleet/fleet_worker.h"
#include "facestation/ui/cli_support.h"

namespace facestation::ui {
namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_stop_signal(int) { g_stop.store(true); }

struct WorkerArgs {
    fleet::FleetWorkerOptions options;
    bool json = false;
};

void run(WorkerArgs& a) {
    if (a.options.central.empty()) throw_error(ErrorCode::kInvalidArgument, "--central is required");
    if (a.options.store.empty()) throw_error(ErrorCode::kInvalidArgument, "--store is required");
    for (auto& s : a.options.secrets) s = std::filesystem::absolute(s).string();
    struct sigaction sa = {};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGTERM, &sa, nullptr);
    sigaction(SIGINT, &sa, nullptr);
    a.options.stop = &g_stop;
    a.options.progress = [&](const std::string& line) { progress(line, a.json); };
    nlohmann::json jobs = nlohmann::json::array();
    const auto report = fleet::run_fleet_worker(a.options, [&](const fleet::FleetWorkerJob& j) {
        jobs.push_back({{"job", j.job},
                        {"station", j.station},
                        {"subject", j.subject},
                        {"attempt", j.attempt},
                        {"outcome", j.outcome},
                        {"error", j.error},
                        {"claimed_ms", j.claimed_ms},
                        {"finished_ms", j.finished_ms},
                        {"pipeline_ms", j.pipeline_ms}});
    });
    if (a.json)
        std::cout << nlohmann::json{{"worker", report.name}, {"jobs", jobs}, {"done", report.count("done")},
                                    {"failed", report.count("failed") + report.count("dead")}, {"stopped", g_stop.load()}}
                         .dump()
                  << std::endl;
    else
        std::printf("%zu jobs claimed: %d done, %d failed, %d dead, %d lost, %d released\n", report.jobs.size(),
                    report.count("done"), report.count("failed"), report.count("dead"), report.count("lost"),
                    report.count("released"));
}

void add_worker_command(CLI::App& app, int& exit_status) {
    auto args = std::make_shared<WorkerArgs>();
    auto* cmd = app.add_subcommand("worker", "Process jobs of the fleet's central queue (the processing pool)");
    auto& o = args->options;
    cmd->add_option("--central", o.central, "PostgreSQL URL without a password (PGPASSFILE/PGPASSWORD)");
    cmd->add_option("--store", o.store, "S3 endpoint, http://HOST:PORT");
    cmd->add_option("--bucket", o.bucket, "S3 bucket (default facestation)");
    cmd->add_option("--secrets", o.secrets, "KEY=VALUE file with FACESTATION_S3_ACCESS_KEY/SECRET_KEY, PGPASSFILE or PGPASSWORD (repeatable)");
    cmd->add_option("--name", o.name, "this worker's name in the leases (default HOST:PID)");
    cmd->add_flag("--once", o.once, "exit when no job is left (queued, leased or waiting to retry)");
    cmd->add_option("--lease-ms", o.lease_ms, "lease length; heartbeats every third of it (default 30000)");
    cmd->add_option("--max-jobs", o.max_jobs, "exit after claiming this many jobs (default: no limit)");
    cmd->add_option("--backoff-ms", o.backoff_ms, "pause before a failed job's first retry, doubled per attempt (default 2000)");
    on_run(*cmd, args->json, "one JSON object with the jobs run", exit_status, [args] { run(*args); });
}
const bool kRegistered = register_command(add_worker_command);

}  // namespace
}  // namespace facestation::ui
