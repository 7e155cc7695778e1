// `facestation fleet join|sync|status|subjects|show|submit`: a station joins a fleet (configuration
// only), sends its outbox to the centre with bounded exponential backoff (and takes its pool jobs'
// results back), shows its backlog and its jobs at the centre, queries the centre's subjects from every
// station, and submits subjects to the processing pool. Thin: parse, call fleet/fleet_sync.h,
// fleet/fleet_jobs.h and capture/processing_jobs.h, print. Secrets come from --secrets FILE or the environment, never argv.
#include <algorithm>
#include <chrono>
#include <iostream>
#include <map>
#include <memory>
#include <thread>

#include <unistd.h>

#include "facestation/capture/processing_jobs.h"
#include "facestation/core/error.h"
#include "facestation/fleet/fleet_jobs.h"
#include "facestation/fleet/fleet_sync.h"
#include "facestation/storage/catalogue.h"
#include "facestation/storage/data_dir.h"
#include "facestation/ui/cli_support.h"

namespace facestation::ui {

namespace {

using nlohmann::json;
namespace st = facestation::storage;

struct FleetArgs {
    std::string data, central, store, station, bucket = "facestation", subject, refine;  // refine: empty is the pipeline's default
    std::vector<std::string> secrets, codes;
    bool json = false, once = false;
    int retries = 6, max_attempts = 3;
    double backoff_s = 0.5, max_backoff_s = 30;
};

std::filesystem::path data_dir(const FleetArgs& a) {
    return a.data.empty() ? st::default_data_dir() : std::filesystem::path(a.data);
}

int run_join(const FleetArgs& a) {
    fleet::FleetConfig c;
    c.central = a.central;
    c.store = a.store;
    c.bucket = a.bucket;
    c.station = a.station;
    if (c.station.empty()) {
        char host[256] = {};
        if (gethostname(host, sizeof host - 1) == 0) c.station = host;
    }
    for (const auto& s : a.secrets) c.secrets.push_back(std::filesystem::absolute(s).string());
    progress("checking the centre and the object store", a.json);
    fleet::join_fleet(data_dir(a), c);
    if (a.json)
        std::cout << json{{"joined", true}, {"station", c.station}, {"central", c.central}, {"store", c.store}}.dump()
                  << "\n";
    else
        std::cout << "station " << c.station << " joined the fleet (" << fleet::fleet_config_path(data_dir(a)).string()
                  << ")\n";
    return 0;
}

int run_sync(const FleetArgs& a) {
    fleet::SyncOptions options;
    options.progress = [&](const std::string& line) { progress(line, a.json); };
    fleet::SyncReport total;
    double backoff = a.backoff_s;
    // Bounded: one pass with --once, else up to `retries` failed passes in a row, each followed by an
    // exponentially longer pause; a pass that succeeds ends the command.
    for (int attempt = 0;; ++attempt) {
        try {
            const auto r = fleet::sync_once(data_dir(a), options);
            total = r;
            break;
        } catch (const Error& e) {
            const bool transient = e.code() == ErrorCode::kDisconnected || e.code() == ErrorCode::kTimeout ||
                                   e.code() == ErrorCode::kIo || e.code() == ErrorCode::kBusy;
            if (a.once || !transient || attempt >= a.retries) throw;
            progress(std::string("sync failed, retrying in ") + std::to_string(backoff).substr(0, 4) + " s: " + e.what(),
                     a.json);
            std::this_thread::sleep_for(std::chrono::duration<double>(backoff));
            backoff = std::min(backoff * 2, a.max_backoff_s);
        }
    }
    if (a.json)
        std::cout << json{{"subjects", total.subjects_sent},
                          {"objects", total.objects_sent},
                          {"bytes", total.bytes_sent},
                          {"tombstones_sent", total.tombstones_sent},
                          {"tombstones_applied", total.tombstones_applied},
                          {"results_applied", total.results_applied},
                          {"models", total.models_sent},
                          {"training_rows", total.training_rows_sent},
                          {"jobs", total.jobs_sent},
                          {"audit", total.audit_sent}}
                         .dump()
                  << "\n";
    else
        std::cout << "sent " << total.subjects_sent << " subjects, " << total.objects_sent << " objects ("
                  << total.bytes_sent << " B), " << total.tombstones_sent << " erasures; applied "
                  << total.tombstones_applied << " erasures and the results of " << total.results_applied << " pool jobs; "
                  << total.models_sent << " model, " << total.training_rows_sent << " training-set, " << total.jobs_sent
                  << " job and " << total.audit_sent << " audit rows\n";
    return 0;
}

json job_json(const fleet::FleetJob& j) {
    const auto opt = [](const std::optional<std::int64_t>& v) { return v ? json(*v) : json(nullptr); };
    return {{"job", j.id},
            {"station", j.station},
            {"subject", j.subject_id},
            {"kind", j.kind},
            {"options", json::parse(j.options_json, nullptr, false)},
            {"state", fleet::to_string(j.state)},
            {"attempts", j.attempts},
            {"max_attempts", j.max_attempts},
            {"lease_owner", j.lease_owner},
            {"lease_expires_ms", opt(j.lease_expires_ms)},
            {"last_error", j.last_error},
            {"created_ms", j.created_ms},
            {"finished_ms", opt(j.finished_ms)},
            {"applied_ms", opt(j.applied_ms)},
            {"results", j.results}};
}

// The station's jobs at the centre; an unreachable centre is reported, not fatal (status is local).
json central_jobs(const fleet::FleetConfig& config, std::string& error) {
    json list = json::array();
    try {
        fleet::apply_fleet_secrets(config.secrets);
        auto queue = fleet::FleetJobQueue::open(config.central, config.station);
        for (const auto& j : queue.jobs(config.station)) list.push_back(job_json(j));
    } catch (const Error& e) {
        error = e.what();
    }
    return list;
}

int run_submit(const FleetArgs& a) {
    // The same default as local `process`, so that a pooled job's results equal the local ones.
    const auto refine = parse_refine_option(a.refine);
    if (a.max_attempts < 1 || a.max_attempts > 100) throw_error(ErrorCode::kInvalidArgument, "--max-attempts must be between 1 and 100");
    const auto dir = data_dir(a);
    const auto config = fleet::load_fleet_config(dir);
    // The worker reads the subject at the centre: what is pending here goes up first.
    if (fleet::fleet_status(dir).backlog_subjects > 0) {
        progress("sending the pending subjects to the centre first", a.json);
        fleet::SyncOptions so;
        so.progress = [&](const std::string& line) { progress(line, a.json); };
        fleet::sync_once(dir, so);
    }
    st::CatalogueOptions co;
    co.read_only = true;
    const st::Catalogue catalogue(dir, co);
    fleet::apply_fleet_secrets(config.secrets);
    auto queue = fleet::FleetJobQueue::open(config.central, config.station);
    processing::PipelineOptions po;
    po.refine = refine;
    const auto options_json = capture::pipeline_options_json(po);
    json list = json::array();
    for (const auto& code : a.codes) {
        const auto subject = catalogue.registry().resolve_subject(code);
        // A copy of another station's subject never goes to the centre under this station's name.
        if (subject.provenance_json.find("fleet_origin") != std::string::npos)
            throw_error(ErrorCode::kInvalidArgument, "subject " + subject.pseudonym +
                                                         " is a copy of another station's subject: submit it at its own station");
        const auto inputs = capture::select_subject_inputs(catalogue, subject.id);
        fleet::FleetJobSubmit s;
        s.station = config.station;
        s.subject_id = subject.id.value;
        s.options_json = options_json;
        s.inputs_sha256 = capture::subject_inputs_digest(inputs, options_json);
        s.max_attempts = a.max_attempts;
        const auto outcome = queue.submit(s);
        list.push_back({{"job", outcome.job}, {"subject", subject.id.value}, {"pseudonym", subject.pseudonym}, {"created", outcome.created}});
        if (!a.json)
            std::cout << "subject " << subject.pseudonym << ": job " << outcome.job << (outcome.created ? " queued" : " already queued")
                      << "\n";
    }
    if (a.json) std::cout << json{{"jobs", list}}.dump() << "\n";
    return 0;
}

int run_status(const FleetArgs& a) {
    const auto s = fleet::fleet_status(data_dir(a));
    const auto opt = [](const std::optional<std::int64_t>& v) { return v ? json(*v) : json(nullptr); };
    std::string jobs_error;
    const json jobs = s.joined ? central_jobs(s.config, jobs_error) : json::array();
    if (a.json) {
        std::cout << json{{"joined", s.joined},
                          {"station", s.config.station},
                          {"central", s.config.central},
                          {"store", s.config.store},
                          {"backlog_subjects", s.backlog_subjects},
                          {"backlog_bytes", s.backlog_bytes},
                          {"backlog_tombstones", s.backlog_tombstones},
                          {"backlog_audit_rows", s.backlog_audit_rows},
                          {"lag_ms", opt(s.lag_ms)},
                          {"last_success_ms", opt(s.last_success_ms)},
                          {"last_error", s.last_error},
                          {"last_error_ms", opt(s.last_error_ms)},
                          {"jobs", jobs},
                          {"jobs_error", jobs_error}}
                         .dump()
                  << "\n";
        return 0;
    }
    if (!s.joined) std::cout << "not joined to a fleet (fleet join)\n";
    else std::cout << "station " << s.config.station << " -> " << s.config.central << ", " << s.config.store << "\n";
    std::cout << "backlog: " << s.backlog_subjects << " subjects, " << s.backlog_bytes << " B of files, "
              << s.backlog_tombstones << " erasures, " << s.backlog_audit_rows << " audit entries\n";
    std::cout << "lag: " << (s.lag_ms ? std::to_string(*s.lag_ms / 1000.0) + " s" : std::string("none")) << "\n";
    std::cout << "last sync: "
              << (s.last_success_ms ? std::to_string(*s.last_success_ms) + " (ms since epoch)" : std::string("never"))
              << "\n";
    if (!s.last_error.empty()) std::cout << "last error: " << s.last_error << "\n";
    if (!s.joined) return 0;
    if (!jobs_error.empty()) {
        std::cout << "pool jobs: unknown (" << jobs_error << ")\n";
        return 0;
    }
    std::map<std::string, int> by_state;
    for (const auto& j : jobs) ++by_state[j["state"].get<std::string>()];
    std::cout << "pool jobs: " << by_state["queued"] << " queued, " << by_state["leased"] << " leased, " << by_state["failed"]
              << " waiting to retry, " << by_state["done"] << " done, " << by_state["dead"] << " dead\n";
    for (const auto& j : jobs)
        std::cout << "  job " << j["job"] << "  subject " << j["subject"] << "  " << j["state"].get<std::string>() << "  attempt "
                  << j["attempts"] << "/" << j["max_attempts"]
                  << (j["last_error"].get<std::string>().empty() ? "" : "  " + j["last_error"].get<std::string>()) << "\n";
    return 0;
}

json to_json(const fleet::CentralSubject& s) {
    return {{"station", s.station},     {"id", s.id},           {"pseudonym", s.pseudonym},
            {"kind", s.kind},           {"created_ms", s.created_ms}, {"sessions", s.sessions},
            {"captures", s.captures},   {"accepted", s.accepted},     {"displacements", s.displacements}};
}

std::string central_url(const FleetArgs& a) {
    if (!a.central.empty()) return a.central;
    return fleet::load_fleet_config(data_dir(a)).central;
}
std::vector<std::string> secrets(const FleetArgs& a) {
    if (!a.secrets.empty() || !a.central.empty()) return a.secrets;
    return fleet::load_fleet_config(data_dir(a)).secrets;
}

int run_subjects(const FleetArgs& a) {
    const auto subjects = fleet::central_subjects(central_url(a), secrets(a));
    if (a.json) {
        json list = json::array();
        for (const auto& s : subjects) list.push_back(to_json(s));
        std::cout << json{{"subjects", list}}.dump() << "\n";
        return 0;
    }
    for (const auto& s : subjects)
        std::cout << s.station << "/" << s.id << "  " << s.pseudonym << "  " << s.kind << "  " << s.captures
                  << " captures (" << s.accepted << " accepted), " << s.displacements << " matrices\n";
    std::cout << subjects.size() << " subjects\n";
    return 0;
}

int run_show(const FleetArgs& a) {
    const auto s = fleet::central_subject(central_url(a), secrets(a), a.subject);
    if (a.json) {
        std::cout << to_json(s).dump() << "\n";
        return 0;
    }
    std::cout << s.station << "/" << s.id << " " << s.pseudonym << " (" << s.kind << "), created " << s.created_ms
              << " ms\n"
              << s.sessions << " sessions, " << s.captures << " captures (" << s.accepted << " accepted), "
              << s.displacements << " displacement matrices\n";
    return 0;
}

void add_fleet_command(CLI::App& app, int& exit_status) {
    auto* cmd = app.add_subcommand("fleet", "Join a fleet, send this station's data to its centre, show the backlog");
    cmd->require_subcommand(1);
    struct Spec {
        const char* name;
        const char* help;
        int (*run)(const FleetArgs&);
    };
    const Spec specs[] = {
        {"join", "Configure this station for a fleet (checks both ends; secrets from --secrets FILE or the environment)",
         run_join},
        {"sync", "Send the outbox (objects, then rows per subject) and apply other stations' erasures", run_sync},
        {"status", "Backlog, lag, last sync and last error", run_status},
        {"subjects", "Every subject at the centre, from every station (--central URL, or this station's fleet)",
         run_subjects},
        {"show", "One subject at the centre: STATION/ID or a pseudonym", run_show},
        {"submit", "Queue subjects for the fleet's processing pool (sends pending subjects first; idempotent)", run_submit},
    };
    for (const Spec& spec : specs) {
        auto args = std::make_shared<FleetArgs>();
        auto* sub = cmd->add_subcommand(spec.name, spec.help);
        sub->add_option(
            "--data", args->data,
            "data directory (default: $FACESTATION_DATA, $XDG_DATA_HOME/facestation, ~/.local/share/facestation)");
        sub->add_flag("--json", args->json, "print one JSON object");
        const std::string name = spec.name;
        if (name == "subjects" || name == "show") {
            sub->add_option("--central", args->central,
                            "PostgreSQL URL without a password (default: the joined station's)");
            sub->add_option("--secrets", args->secrets, "KEY=VALUE file with PGPASSFILE or PGPASSWORD (repeatable)");
            if (name == "show") sub->add_option("ID", args->subject, "STATION/ID or a pseudonym")->required();
        }
        if (name == "join") {
            sub->add_option("--central", args->central, "PostgreSQL URL without a password (PGPASSFILE/PGPASSWORD)")
                ->required();
            sub->add_option("--store", args->store, "S3 endpoint, http://HOST:PORT")->required();
            sub->add_option("--station", args->station, "this station's name in the fleet (default: the host name)");
            sub->add_option("--bucket", args->bucket, "S3 bucket (default facestation)");
            sub->add_option("--secrets", args->secrets,
                            "KEY=VALUE file with FACESTATION_S3_ACCESS_KEY/SECRET_KEY, PGPASSFILE or PGPASSWORD "
                            "(repeatable; its path is kept, never its contents)");
        }
        if (name == "submit") {
            sub->add_option("CODE", args->codes, "subject pseudonym(s) or id(s)")->required();
            sub->add_option("--refine", args->refine, "refinement: none, nicp, flow or both (default: as `process`, nicp)");
            sub->add_option("--max-attempts", args->max_attempts, "attempts before the job is dead (default 3)");
        }
        if (name == "sync") {
            sub->add_flag("--once", args->once, "one pass, no retries");
            sub->add_option("--retries", args->retries, "failed passes retried before giving up (default 6)");
            sub->add_option("--backoff", args->backoff_s, "first pause in seconds, doubled each time (default 0.5)");
            sub->add_option("--max-backoff", args->max_backoff_s, "longest pause in seconds (default 30)");
        }
        auto run = spec.run;
        sub->callback([args, run, &exit_status] {
            int status = 0;
            exit_status = run_reporting_errors(args->json, [&] { status = run(*args); });
            if (exit_status == 0) exit_status = status;
        });
    }
}
const bool kRegistered = register_command(add_fleet_command);

}  // namespace

}  // namespace facestation::ui
