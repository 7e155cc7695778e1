// `facestation process`: runs the queued processing jobs of a data directory on both cores (the
// station runs them after each enrolment; this is for reprocessing after new landmarks, or after a
// crash left jobs behind).
#include <iostream>

#include "facestation/capture/processing_jobs.h"
#include "facestation/core/error.h"
#include "facestation/storage/catalogue.h"
#include "facestation/storage/data_dir.h"
#include "facestation/ui/cli_support.h"

namespace facestation::ui {
namespace {

struct ProcessArgs {
    std::string data;
    int workers = 2;
    std::string refine;  // empty: the station's default (PipelineOptions::refine)
    std::vector<std::string> reprocess;  // subject codes to queue again first
    bool json = false;
};

void run(const ProcessArgs& a) {
    if (a.workers < 1 || a.workers > 64) throw_error(ErrorCode::kInvalidArgument, "--workers must be between 1 and 64");
    const auto dir = a.data.empty() ? storage::default_data_dir() : std::filesystem::path(a.data);
    capture::EventBus events;
    if (!a.json) events.subscribe([](const capture::Event& e) { progress(e.message); });
    const auto refine = parse_refine_option(a.refine);
    if (!a.reprocess.empty()) {
        storage::Catalogue catalogue(dir);
        for (const auto& code : a.reprocess) {
            const auto subject = catalogue.registry().find_subject(code);
            if (!subject) throw_error(ErrorCode::kNotFound, "no subject " + code);
            catalogue.job_queue().enqueue_job(capture::kProcessSubjectJob, subject->id, std::nullopt);
        }
    }
    capture::JobRunOptions o;
    o.workers = a.workers;
    o.pipeline.refine = refine;
    o.events = &events;
    const auto outcomes = capture::run_processing_jobs(dir, o);
    const auto elsewhere = capture::jobs_running_elsewhere(dir);
    const capture::JobOutcome* first_failure = nullptr;
    int failed = 0;
    nlohmann::json jobs = nlohmann::json::array();
    for (const auto& j : outcomes) {
        if (!j.succeeded && !first_failure) first_failure = &j;
        failed += j.succeeded ? 0 : 1;
        jobs.push_back({{"job", j.job.value}, {"subject", j.subject.value}, {"succeeded", j.succeeded}, {"error", j.error},
                        {"attempt", j.attempt}, {"total_ms", j.result.times.total_ms()}});
    }
    nlohmann::json running = nlohmann::json::array();
    for (const auto& j : elsewhere)
        running.push_back({{"job", j.id.value}, {"subject", j.subject ? j.subject->value : 0}, {"worker_pid", *j.worker_pid}});
    if (a.json) {
        std::cout << nlohmann::json{{"jobs", jobs}, {"running_elsewhere", running}}.dump() << std::endl;
    } else {
        std::printf("%zu jobs run, %d failed\n", outcomes.size(), failed);
        // A second `process` beside a running one: say what it left to the other, rather than run it twice.
        for (const auto& j : elsewhere)
            std::printf("job %lld (subject %lld) is being processed by process %lld; not run again here\n", static_cast<long long>(j.id.value),
                        static_cast<long long>(j.subject ? j.subject->value : 0), static_cast<long long>(*j.worker_pid));
    }
    // Jobs that used their attempts stay failed: said, so that "0 jobs run" never hides them.
    {
        storage::CatalogueOptions ro;
        ro.read_only = true;
        for (const auto& j : storage::Catalogue(dir, ro).job_queue().jobs())
            if (j.state == storage::JobState::kFailed && j.attempts >= capture::kMaxJobAttempts)
                progress("job " + std::to_string(j.id.value) + " (subject " + std::to_string(j.subject ? j.subject->value : 0) + ") failed " +
                             std::to_string(j.attempts) + " times and is not retried; the last error: " + j.last_error,
                         a.json);
    }
    if (first_failure)
        throw_error(first_failure->code, std::to_string(failed) + " processing job(s) failed; job " + std::to_string(first_failure->job.value) +
                                             " (subject " + std::to_string(first_failure->subject.value) + ", attempt " +
                                             std::to_string(first_failure->attempt) + " of " + std::to_string(capture::kMaxJobAttempts) +
                                             "): " + first_failure->error + " (`facestation process` tries it again; `facestation catalogue jobs` lists the jobs)");
}

void add_process_command(CLI::App& app, int& exit_status) {
    auto args = std::make_shared<ProcessArgs>();
    auto* cmd = app.add_subcommand("process", "Run the queued processing jobs (correspondence, alignment, displacement matrices)");
    add_data_option(*cmd, args->data);
    cmd->add_option("--workers", args->workers, "parallel workers")->capture_default_str();
    cmd->add_option("--refine", args->refine, "refine each expression's correspondence against the neutral: none, nicp (non-rigid ICP), flow (optical flow between the colour images) or both (default nicp)")
        ->capture_default_str();
    cmd->add_option("--reprocess", args->reprocess, "subject code(s) to queue again first (with or without --refine)");
    on_run(*cmd, args->json, "one JSON object with the jobs run", exit_status, [args] { run(*args); });
}
const bool kRegistered = register_command(add_process_command);

}  // namespace
}  // namespace facestation::ui
