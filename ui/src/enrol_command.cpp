// `facestation enrol --sim`: one person enrolled at the simulated station, through the same workflow,
// devices' bytes and checks as at a real one, with the events shown on the console; then processed.
#include <iostream>

#include "console_events.h"
#include "facestation/capture/processing_jobs.h"
#include "facestation/core/error.h"
#include "facestation/storage/data_dir.h"
#include "facestation/ui/cli_support.h"
#include "sim_enrolment.h"

namespace facestation::ui {
namespace {

struct EnrolArgs {
    std::string data;
    bool sim = false, json = false, no_process = false, resume = false;
    std::uint64_t subject_seed = 1;
    double time_scale = 0.02;
    std::string truth;
    std::string behaviour = "scripted";
};

void run(const EnrolArgs& a) {
    if (!a.sim)
        throw_error(ErrorCode::kUnsupported,
                    "enrol without --sim needs the station's hardware and an operator screen (the web UI); use --sim here");
    if (!(a.time_scale > 0.0 && a.time_scale <= 10.0)) throw_error(ErrorCode::kInvalidArgument, "--time-scale must be in (0, 10]");
    const auto dir = a.data.empty() ? storage::default_data_dir() : std::filesystem::path(a.data);
    storage::CatalogueOptions co;
    co.create = true;
    co.actor = "enrol";
    storage::Catalogue catalogue(dir, co);
    capture::EventBus events;
    events.subscribe(console_event_sink(a.json ? ConsoleStyle::kJsonLines : ConsoleStyle::kHuman));
    progress("loading the face model", a.json);
    SimEnrolmentOptions o;
    o.subject_seed = a.subject_seed;
    o.time_scale = a.time_scale;
    o.resume = a.resume;
    if (a.behaviour != "scripted") {
        bool known = false;
        for (const auto b : {sim::Behaviour::kStill, sim::Behaviour::kMoves, sim::Behaviour::kBlinks, sim::Behaviour::kUnderActs})
            if (sim::behaviour_name(b) == a.behaviour) {
                o.script.force = b;
                known = true;
            }
        if (!known)
            throw_error(ErrorCode::kInvalidArgument, "--behaviour must be scripted, still, moves, blinks or under-acts, not \"" + a.behaviour + "\"");
    }
    o.truth_dir = a.truth.empty() ? dir / "sim-truth" : std::filesystem::path(a.truth);
    const auto result = run_sim_enrolment(catalogue, o, events);
    std::vector<capture::JobOutcome> jobs;
    if (!a.no_process && result.summary.step == capture::EnrolmentStep::kProcessingQueued) {
        capture::JobRunOptions jo;
        jo.events = &events;
        jobs = capture::run_processing_jobs(dir, jo);
        for (const auto& j : jobs)
            if (!j.succeeded) throw_error(ErrorCode::kInternal, "processing failed: " + j.error);
    }
    if (a.json) {
        nlohmann::json j{{"subject", result.pseudonym},
                         {"subject_id", result.summary.subject.value},
                         {"step", capture::enrolment_step_name(result.summary.step)},
                         {"captures", result.summary.captures},
                         {"retakes", result.summary.retakes},
                         {"rejections", result.summary.rejection_reasons},
                         {"processed", !jobs.empty()}};
        std::cout << j.dump() << std::endl;
    } else {
        std::printf("enrolled %s (subject %lld): %d captures, %d retakes; %s\n", result.pseudonym.c_str(),
                    static_cast<long long>(result.summary.subject.value), result.summary.captures, result.summary.retakes,
                    jobs.empty() ? "processing queued" : "processed: 7 displacement matrices stored");
    }
}

void add_enrol_command(CLI::App& app, int& exit_status) {
    auto args = std::make_shared<EnrolArgs>();
    auto* cmd = app.add_subcommand("enrol", "Enrol one person: consent, device check, neutral and six expressions (+ eyes closed), "
                                            "each checked, stored and then processed");
    cmd->add_flag("--sim", args->sim, "use the simulated station and a simulated person (who sometimes moves or blinks)");
    cmd->add_option("--subject-seed", args->subject_seed, "which simulated person")->capture_default_str();
    cmd->add_option("--data", args->data, "data directory (default: $FACESTATION_DATA, else the XDG data folder)");
    cmd->add_option("--time-scale", args->time_scale, "real seconds per device second in simulation")->capture_default_str();
    cmd->add_option("--truth", args->truth, "where the simulator's truth records go (default: DATA/sim-truth)");
    cmd->add_option("--behaviour", args->behaviour,
                    "the simulated person: scripted (sometimes moves, blinks or under-acts), or always still, moves, blinks, under-acts")
        ->capture_default_str();
    cmd->add_flag("--resume", args->resume, "continue the enrolment a killed run left in the data directory");
    cmd->add_flag("--no-process", args->no_process, "leave the processing job queued");
    cmd->add_flag("--json", args->json, "every event as a JSON line, then a summary object");
    cmd->callback([args, &exit_status] { exit_status = run_reporting_errors(args->json, [&] { run(*args); }); });
}
const bool kRegistered = register_command(add_enrol_command);

}  // namespace
}  // namespace facestation::ui
