// What `enrol --sim`, `demo` and `eval` share: one enrolment of a simulated person at a simulated
// station (the devices behind their real protocol bytes, the person listening to the prompts, the
// simulated operator clicking the landmarks), the truth records kept beside it, and the scoring of a
// demo folder against them. Internal to the ui library.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "facestation/capture/events.h"
#include "facestation/capture/station.h"
#include "facestation/sim/enrolment_eval.h"
#include "facestation/sim/simulated_subject.h"
#include "facestation/storage/catalogue.h"

namespace facestation::ui {

struct SimEnrolmentOptions {
    std::uint64_t subject_seed = 1;
    double time_scale = 0.02;         // device seconds run 50x faster than real ones
    int countdown_s = 3;
    sim::SubjectScript script;
    std::filesystem::path truth_dir;  // truth records go to <truth_dir>/<pseudonym>/<pose>-<attempt>.json
    double click_sigma_mm = 1.0;      // the simulated operator's clicking error
    bool resume = false;              // pick up the enrolment a killed run left in the data directory
    std::vector<std::string> poses;   // the plan's poses; empty: the station's eight
    bool kiosk = false;               // a kiosk session: nobody reviews landmarks during the enrolment
    // Automatic landmarks (station.h): the mode, the smallest model used, the model's name (empty:
    // newest) and the fit's review threshold (< 0: the fit's default).
    capture::AutoLandmarkMode auto_landmarks = capture::AutoLandmarkMode::kAuto;
    int auto_landmarks_min_subjects = 10;
    std::string landmarks_model;
    double landmark_review_below = -1.0;
};

struct SimEnrolmentResult {
    capture::StationSummary summary;
    std::string pseudonym;
    std::vector<sim::SubjectScan> scans;
};

// Registers a subject, enrols them and queues their processing. The station state is kept in
// <data>/enrolment-<subject>.json (and the simulated person's seed beside it) until the enrolment
// ends, so that with options.resume a killed run is picked up where it stopped. Throws
// Error(kNotFound) for resume without an enrolment in progress.
SimEnrolmentResult run_sim_enrolment(storage::Catalogue& catalogue, const SimEnrolmentOptions& options, capture::EventBus& events);

// The evaluation inputs of every subject with displacement matrices in `data_dir` whose truth records
// are in `truth_dir` (subjects without truth are not simulated and are left out).
std::vector<sim::SubjectEvalInput> load_eval_inputs(const std::filesystem::path& data_dir, const std::filesystem::path& truth_dir);

}  // namespace facestation::ui
