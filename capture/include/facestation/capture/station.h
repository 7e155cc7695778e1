// The station at work: one enrolment driven through the real devices (or the simulated
// ones behind the same bytes), every capture judged, stored in the catalogue and acknowledged before
// the state moves on. The Enrolment state machine (enrolment.h) decides what comes next; this class
// does it: device check, prompt and countdown, lamps up, scan with progress, photograph, lamps down,
// mesh + landmarks + correspondence + quality checks (pipeline.h), the capture and its landmarks in one
// catalogue transaction, the verdict, the state saved. Processing of the full set is queued as a
// catalogue job at the end (processing_jobs.h).
//
// Automatic landmarks: when the catalogue holds a landmarks model trained on enough subjects
// (landmark_models.h), the station places the 48 landmarks itself and stores them with source auto, the
// model and the confidences; otherwise, or when a fit fails outright, the LandmarkPlacer (the operator,
// or in simulation the simulated operator) places them. A fit below its confidence threshold moves the
// enrolment to "landmarks need review": in operator mode the placer is asked for the corrected landmarks
// (stored as the newest set, reviewed, after the automatic one); in kiosk mode the capture keeps the
// automatic set flagged for review (the console's landmark editor lists it) and the enrolment goes on.
//
// Crash safety: the station state (enrolment + subject + session) is written atomically after every
// step. On resume, captures the catalogue acknowledged after the last saved state are taken from the
// catalogue (the catalogue is the record of what was captured), so nothing accepted is redone or lost
// and no attempt is stored twice.
#pragma once

#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "facestation/capture/enrolment.h"
#include "facestation/capture/landmark_models.h"
#include "facestation/capture/events.h"
#include "facestation/drivers/camera.h"
#include "facestation/drivers/light_rig.h"
#include "facestation/drivers/range_scanner.h"
#include "facestation/processing/pipeline.h"
#include "facestation/storage/catalogue.h"

namespace facestation::capture {

struct StationDevices {
    drivers::RangeScanner* scanner = nullptr;
    drivers::LightRig* lights = nullptr;
    drivers::Camera* camera = nullptr;
};

// Landmarks on a fresh scan: the operator clicks them (the UI), or in simulation the simulated operator.
struct PlacedLandmarks {
    Positions positions;  // 48 x 3, scanner frame
    storage::LandmarkSource source = storage::LandmarkSource::kManual;
    std::string author;
};
using LandmarkPlacer = std::function<PlacedLandmarks(const std::string& pose, int attempt, const processing::ScanMesh& raw)>;

// Told of every scan as soon as its raw mesh is made, before landmarks are placed or anything stored
// (the simulation keeps its truth records here).
using ScanObserver = std::function<void(const std::string& pose, int attempt, const processing::ScanMesh& raw)>;

// What the operator decides once a pose has used all its attempts.
enum class OperatorDecision { kAcceptAnyway, kRetake, kSkip, kAbort };
using OperatorPolicy = std::function<OperatorDecision(const PoseRecord& pose)>;

struct StationOptions {
    EnrolmentPlan plan;
    std::string station_name = "station-1";
    std::string operator_name = "operator";
    storage::SessionMode mode = storage::SessionMode::kOperator;
    int countdown_s = 3;
    double time_scale = 1.0;                      // real seconds per station second (countdown, waits)
    std::vector<double> idle_levels{0.4, 0.4};    // lamps between captures
    std::vector<double> capture_levels{1.0, 1.0}; // lamps during a capture
    double fade_s = 0.5;
    drivers::ScannerConfig scanner;
    processing::PipelineOptions pipeline;
    std::filesystem::path state_path;             // where the station state is kept (required)
    AutoLandmarkMode auto_landmarks = AutoLandmarkMode::kAuto;
    int auto_landmarks_min_subjects = 10;         // a model trained on fewer subjects is not used
    std::string auto_landmarks_model;             // the model's name; empty: the newest landmarks model
    processing::AutoLandmarkOptions auto_landmark_fit;  // review threshold etc. (its min_training_subjects is the line above)
};

struct StationSummary {
    storage::SubjectId subject;
    storage::SessionId session;
    EnrolmentStep step = EnrolmentStep::kConsent;  // kProcessingQueued when all went through
    int captures = 0;                               // stored by this run
    int retakes = 0;                                // rejected attempts of this run
    int accepted = 0;                               // poses accepted at the end (by the checks or the operator)
    std::vector<std::string> rejection_reasons;     // "<pose> #<attempt>: <reasons>"
    std::optional<storage::ModelInfo> landmark_model;  // the model that placed landmarks, if one did
    int auto_landmarks = 0;                         // captures of this run whose landmarks the model placed
    int landmark_reviews = 0;                       // of those, corrected by the operator during the enrolment
    int reviews_pending = 0;                        // of those, stored flagged for a later review (kiosk)
    int landmark_fallbacks = 0;                     // fits that failed outright, placed by the placer instead
    std::vector<std::string> lost_poses;            // acknowledged in the state file, missing from the catalogue, taken again
};

// The captures the enrolment state files in `data_dir` (any *.json of the station state format, the
// CLI's enrolment-N.json and the server's alike) acknowledged: every pose's accepted capture. A state
// file that does not parse is skipped (it is no acknowledgement). For check and gc, which must not
// take those captures' files for orphans when the catalogue lost their rows.
std::vector<storage::ExpectedCapture> acknowledged_captures(const std::filesystem::path& data_dir);

class EnrolmentStation {
public:
    // Throws Error(kInvalidArgument) for missing devices, placer, policy or state path. With
    // AutoLandmarkMode::kOn, begin() and resume() throw Error(kNotFound) when the catalogue has no
    // landmarks model (or Error(kInvalidArgument) when it has too few subjects).
    EnrolmentStation(storage::Catalogue& catalogue, StationDevices devices, StationOptions options, EventBus& events,
                     LandmarkPlacer placer, OperatorPolicy policy);

    // A new enrolment: records consent for the subject (the catalogue's and the state machine's) and
    // opens a session. Throws Error(kInvalidArgument) if a state file exists already (resume it instead).
    void begin(storage::SubjectId subject, const std::vector<std::string>& purposes);
    // Picks up the enrolment in state_path. Throws Error(kNotFound) when there is none. Every capture
    // the state file acknowledged is looked up in the catalogue first: poses whose capture is missing
    // (a damaged database lost it) are named in an kError event and in the summary's lost_poses, and
    // taken again; their ids are not given again. Throws Error(kCorrupt) when the catalogue lost the
    // subject itself.
    // begin() and resume() hold a lock on the state file (state_path + ".lock") for the station's
    // life: a second station on the same enrolment gets Error(kBusy), before any device is touched.
    void resume();
    static bool has_saved_state(const std::filesystem::path& state_path);

    // Runs until processing is queued or the enrolment is aborted. Device failures throw (the state is
    // saved; run() again after fixing them resumes).
    StationSummary run();

    const Enrolment& enrolment() const { return enrolment_; }
    // The landmarks model in use (chosen at begin() or resume()); nullopt: the placer places them.
    std::optional<storage::ModelInfo> landmark_model() const;
    void set_scan_observer(ScanObserver observer) { observer_ = std::move(observer); }

private:
    void save() const;
    void emit_state();
    void reconcile_with_catalogue(std::int64_t last_known_capture);
    void lock_state();
    void check_devices();
    void choose_landmark_model();
    // The landmarks of the scan just taken: the model's fit (fit_set gets its set), corrected by the
    // placer when it needs review in operator mode; the placer's alone without a model.
    PlacedLandmarks place_landmarks(const std::string& pose, int attempt, const processing::ScanMesh& raw, const ColourImage& colour,
                                    std::optional<storage::LandmarkSet>& fit_set);
    void fall_back(const std::string& pose, int attempt, const std::string& why, std::optional<storage::LandmarkSet>& fit_set);
    void capture_current_pose();
    const processing::CorrespondedScan* neutral();

    storage::Catalogue& catalogue_;
    StationDevices devices_;
    StationOptions options_;
    EventBus& events_;
    LandmarkPlacer placer_;
    OperatorPolicy policy_;
    ScanObserver observer_;
    std::optional<StoredLandmarkModel> landmark_model_;
    Enrolment enrolment_;
    storage::SubjectId subject_{};
    storage::SessionId session_{};
    std::optional<processing::CorrespondedScan> neutral_;
    std::map<std::string, std::string> device_serials_;  // read once at the device check, stored with every capture
    StationSummary summary_;
    std::shared_ptr<int> state_lock_;  // the descriptor holding the state file's lock
};

// The raw files of a capture as the station stores them: role "range" (.fsr), "colour" (png, the
// scanner's colour image), "photo" (png, the 2D camera). Decoding for processing:
RangeImage capture_range_image(const storage::Catalogue& catalogue, const storage::Capture& capture);
ColourImage capture_colour_image(const storage::Catalogue& catalogue, const storage::Capture& capture);

}  // namespace facestation::capture
