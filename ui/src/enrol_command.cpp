// `facestation enrol --sim`: one person enrolled at the simulated station, through the same workflow,
// devices' bytes and checks as at a real one, with the events shown on the console; then processed.
// On a station that has joined a fleet the uploader runs in the background meanwhile (woken by each
// accepted capture and the processing), with a bounded final pass at the end.
#include <iostream>
#include <sstream>

#include "console_events.h"
#include "facestation/capture/processing_jobs.h"
#include "facestation/core/error.h"
#include "facestation/fleet/background_sync.h"
#include "facestation/storage/data_dir.h"
#include "facestation/ui/cli_support.h"
#include "sim_enrolment.h"

namespace facestation::ui {
namespace {

struct EnrolArgs {
    std::string data;
    bool sim = false, json = false, no_process = false, resume = false, no_fleet_sync = false;
    std::uint64_t subject_seed = 1;
    double time_scale = 0.02;
    std::string truth;
    std::string behaviour = "scripted";
    std::string poses, auto_landmarks = "auto", landmarks_model;
    std::string refine;  // empty: the pipeline's default
    bool kiosk = false;
    int auto_landmarks_min_subjects = 10;
    double landmark_review_below = -1.0;
};

// Whether an event means something new is in the catalogue worth sending: a capture's verdict, an
// operator's decision, a processing job's end.
bool worth_a_sync(const capture::Event& e) {
    return (e.kind == capture::EventKind::kQuality && e.passed) || e.kind == capture::EventKind::kOperator ||
           e.kind == capture::EventKind::kProcessing;
}

nlohmann::json fleet_sync_summary(const fleet::BackgroundSync& sync) {
    const auto s = sync.state();
    return {{"active", sync.active()}, {"passes", s.passes}, {"failures", s.failures}, {"subjects_sent", s.subjects_sent},
            {"last_error", s.last_error}};
}

nlohmann::json landmarks_summary(const capture::StationSummary& s) {
    nlohmann::json j{{"auto", s.landmark_model.has_value()},
                     {"auto_placed", s.auto_landmarks},
                     {"reviewed", s.landmark_reviews},
                     {"reviews_pending", s.reviews_pending},
                     {"fallbacks", s.landmark_fallbacks}};
    if (s.landmark_model) j.update({{"model", s.landmark_model->id.value}, {"model_name", s.landmark_model->name}});
    return j;
}

void run(const EnrolArgs& a) {
    if (!a.sim)
        throw_error(ErrorCode::kUnsupported,
                    "enrol without --sim needs the station's hardware and an operator screen (the web UI); use --sim here");
    if (!(a.time_scale > 0.0 && a.time_scale <= 10.0)) throw_error(ErrorCode::kInvalidArgument, "--time-scale must be in (0, 10]");
    const auto refine = parse_refine_option(a.refine);
    const auto dir = a.data.empty() ? storage::default_data_dir() : std::filesystem::path(a.data);
    storage::CatalogueOptions co;
    co.create = true;
    co.actor = "enrol";
    storage::Catalogue catalogue(dir, co);
    capture::EventBus events;
    events.subscribe(console_event_sink(a.json ? ConsoleStyle::kJsonLines : ConsoleStyle::kHuman));
    // The fleet's uploader, when the station has joined one: its failures are lines on stderr and in
    // `fleet status`, never the enrolment's.
    fleet::BackgroundSyncOptions bo;
    bo.enabled = !a.no_fleet_sync;
    bo.log = [](const std::string& line) { progress(line); };
    fleet::BackgroundSync sync(dir, bo);
    if (sync.active()) progress("fleet sync runs in the background (--no-fleet-sync turns it off)", a.json);
    events.subscribe([&sync](const capture::Event& e) {
        if (worth_a_sync(e)) sync.wake();
    });
    progress("loading the face model", a.json);
    SimEnrolmentOptions o;
    o.subject_seed = a.subject_seed;
    o.time_scale = a.time_scale;
    o.resume = a.resume;
    o.kiosk = a.kiosk;
    const auto mode = capture::parse_auto_landmark_mode(a.auto_landmarks);
    if (!mode) throw_error(ErrorCode::kInvalidArgument, "--auto-landmarks must be on, off or auto, not \"" + a.auto_landmarks + "\"");
    o.auto_landmarks = *mode;
    if (a.auto_landmarks_min_subjects < 2) throw_error(ErrorCode::kInvalidArgument, "--auto-landmarks-min-subjects must be at least 2");
    o.auto_landmarks_min_subjects = a.auto_landmarks_min_subjects;
    o.landmarks_model = a.landmarks_model;
    if (a.landmark_review_below > 1.0) throw_error(ErrorCode::kInvalidArgument, "--landmark-review-below must be in [0, 1]");
    o.landmark_review_below = a.landmark_review_below;
    {
        std::stringstream ss(a.poses);
        for (std::string pose; std::getline(ss, pose, ',');)
            if (!pose.empty()) o.poses.push_back(pose);
    }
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
        jo.pipeline.refine = refine;
        jobs = capture::run_processing_jobs(dir, jo);
        for (const auto& j : jobs)
            if (!j.succeeded) throw_error(ErrorCode::kInternal, "processing failed: " + j.error);
    }
    if (sync.active()) {
        progress("fleet sync: the final pass", a.json);
        sync.stop();
    }
    if (a.json) {
        nlohmann::json j{{"subject", result.pseudonym},
                         {"subject_id", result.summary.subject.value},
                         {"step", capture::enrolment_step_name(result.summary.step)},
                         {"captures", result.summary.captures},
                         {"retakes", result.summary.retakes},
                         {"rejections", result.summary.rejection_reasons},
                         {"landmarks", landmarks_summary(result.summary)},
                         {"processed", !jobs.empty()}};
        if (sync.active()) j["fleet_sync"] = fleet_sync_summary(sync);
        std::cout << j.dump() << std::endl;
    } else {
        std::printf("enrolled %s (subject %lld): %d captures, %d retakes; %s\n", result.pseudonym.c_str(),
                    static_cast<long long>(result.summary.subject.value), result.summary.captures, result.summary.retakes,
                    jobs.empty() ? "processing queued" : "processed: the displacement matrices are stored");
        const auto& s = result.summary;
        if (s.landmark_model)
            std::printf("landmarks: %d placed by model \"%s\", %d corrected by the operator, %d left for review, %d placed by the operator after a failed fit\n",
                        s.auto_landmarks, s.landmark_model->name.c_str(), s.landmark_reviews, s.reviews_pending, s.landmark_fallbacks);
        if (sync.active()) {
            const auto st = sync.state();
            if (st.last_error.empty()) std::printf("fleet: sent to the centre (%lld passes)\n", static_cast<long long>(st.passes));
            else std::printf("fleet: not sent yet, kept in the outbox (%s); `facestation fleet status` shows the backlog\n", st.last_error.c_str());
        }
    }
}

void add_enrol_command(CLI::App& app, int& exit_status) {
    auto args = std::make_shared<EnrolArgs>();
    auto* cmd = app.add_subcommand("enrol", "Enrol one person: consent, device check, neutral and six expressions (+ eyes closed), "
                                            "each checked, stored and then processed");
    cmd->add_flag("--sim", args->sim, "use the simulated station and a simulated person (who sometimes moves or blinks)");
    cmd->add_option("--subject-seed", args->subject_seed, "which simulated person")->capture_default_str();
    add_data_option(*cmd, args->data);
    cmd->add_option("--time-scale", args->time_scale, "real seconds per device second in simulation")->capture_default_str();
    cmd->add_option("--truth", args->truth, "where the simulator's truth records go (default: DATA/sim-truth)");
    cmd->add_option("--behaviour", args->behaviour,
                    "the simulated person: scripted (sometimes moves, blinks or under-acts), or always still, moves, blinks, under-acts")
        ->capture_default_str();
    cmd->add_flag("--resume", args->resume, "continue the enrolment a killed run left in the data directory");
    cmd->add_option("--poses", args->poses, "comma-separated poses of the plan (default: neutral, the six expressions, eyes_closed)");
    cmd->add_flag("--kiosk", args->kiosk, "a kiosk session: landmarks that need review are kept flagged for the console, not corrected now");
    cmd->add_option("--auto-landmarks", args->auto_landmarks,
                    "place the landmarks with the catalogue's landmarks model: auto (when one with enough subjects is there), on (required), off")
        ->capture_default_str();
    cmd->add_option("--auto-landmarks-min-subjects", args->auto_landmarks_min_subjects, "use a landmarks model only when trained on this many subjects")
        ->capture_default_str();
    cmd->add_option("--landmarks-model", args->landmarks_model, "the landmarks model's name (default: the newest)");
    cmd->add_option("--landmark-review-below", args->landmark_review_below, "ask for a review of fits whose confidence is below this (default: the fit's 0.5)");
    cmd->add_flag("--no-process", args->no_process, "leave the processing job queued");
    cmd->add_option("--refine", args->refine, "the processing's refinement: none, nicp, flow or both (default: as `process`, nicp)");
    cmd->add_flag("--no-fleet-sync", args->no_fleet_sync, "on a station in a fleet, do not send to the centre in the background (fleet sync does it later)");
    on_run(*cmd, args->json, "every event as a JSON line, then a summary object", exit_status, [args] { run(*args); });
}
const bool kRegistered = register_command(add_enrol_command);

}  // namespace
}  // namespace facestation::ui
