// EnrolmentStation: one enrolment through the devices, the checks and the catalogue (station.h).
#include "facestation/capture/station.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>
#include <thread>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <nlohmann/json.hpp>

#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"
#include "facestation/core/file_read.h"
#include "facestation/core/image_io.h"
#include "facestation/core/pose.h"
#include "facestation/core/range_image_io.h"
#include "facestation/processing/base_face.h"
#include "facestation/storage/capture_files.h"

namespace facestation::capture {
namespace {

constexpr const char* kStateFormat = "facestation-station-state";

void sleep_scaled(double seconds, double time_scale) {
    if (seconds * time_scale > 0.0) std::this_thread::sleep_for(std::chrono::duration<double>(seconds * time_scale));
}

ColourImage colour_of(const drivers::CameraFrame& frame) {
    ColourImage c;
    c.width = frame.width;
    c.height = frame.height;
    c.rgb.resize(frame.bgr.size());
    for (std::size_t i = 0; i + 2 < frame.bgr.size(); i += 3) {
        c.rgb[i] = frame.bgr[i + 2];
        c.rgb[i + 1] = frame.bgr[i + 1];
        c.rgb[i + 2] = frame.bgr[i];
    }
    return c;
}

std::string settings_json(const drivers::ScannerConfig& c, const std::vector<double>& levels) {
    return nlohmann::json{{"lens", drivers::lens_name(c.lens)},
                          {"mode", drivers::mode_name(c.mode)},
                          {"laser_power", c.laser_power},
                          {"auto_focus", c.auto_focus},
                          {"focus_distance_mm", c.focus_distance_mm},
                          {"lamp_levels", levels}}
        .dump();
}

std::string capture_key(storage::CaptureId id) { return std::to_string(id.value); }

}  // namespace

RangeImage capture_range_image(const storage::Catalogue& catalogue, const storage::Capture& capture) {
    return storage::read_capture_range_image(catalogue, capture);
}

ColourImage capture_colour_image(const storage::Catalogue& catalogue, const storage::Capture& capture) {
    return storage::read_capture_colour_image(catalogue, capture);
}

EnrolmentStation::EnrolmentStation(storage::Catalogue& catalogue, StationDevices devices, StationOptions options, EventBus& events,
                                   LandmarkPlacer placer, OperatorPolicy policy)
    : catalogue_(catalogue),
      devices_(devices),
      options_(std::move(options)),
      events_(events),
      placer_(std::move(placer)),
      policy_(std::move(policy)),
      enrolment_(options_.plan) {
    if (!devices_.scanner || !devices_.lights || !devices_.camera)
        throw_error(ErrorCode::kInvalidArgument, "station: the scanner, the lamps and the camera are all needed");
    if (!placer_) throw_error(ErrorCode::kInvalidArgument, "station: nobody to place the landmarks");
    if (!policy_) throw_error(ErrorCode::kInvalidArgument, "station: no operator policy for exhausted retakes");
    if (options_.state_path.empty()) throw_error(ErrorCode::kInvalidArgument, "station: no state path");
}

std::vector<storage::ExpectedCapture> acknowledged_captures(const std::filesystem::path& data_dir) {
    std::vector<storage::ExpectedCapture> out;
    std::error_code ec;
    for (const auto& entry : std::filesystem::directory_iterator(data_dir, ec)) {
        const auto& path = entry.path();
        if (path.extension() != ".json" || path.filename().string().front() == '.' || !entry.is_regular_file(ec)) continue;
        if (std::filesystem::file_size(path, ec) > (std::uintmax_t{1} << 20)) continue;  // a state file is a few KB
        try {
            const auto j = nlohmann::json::parse(read_whole_file(path, path.string()));
            if (!j.is_object() || j.value("format", std::string()) != kStateFormat) continue;
            for (const auto& p : j.at("enrolment").at("poses")) {
                const std::string id = p.at("capture_id").get<std::string>();
                if (id.empty() || id.find_first_not_of("0123456789") != std::string::npos || id.size() > 18) continue;
                out.push_back({storage::CaptureId(std::stoll(id)), path.filename().string() + " (pose " + p.at("pose").get<std::string>() + ")"});
            }
        } catch (const std::exception&) {
            continue;
        }
    }
    return out;
}

bool EnrolmentStation::has_saved_state(const std::filesystem::path& state_path) {
    std::error_code ec;
    return std::filesystem::is_regular_file(state_path, ec);
}

void EnrolmentStation::save() const {
    std::int64_t last_capture = 0;
    for (const auto& p : enrolment_.poses())
        if (!p.capture_id.empty()) last_capture = std::max<std::int64_t>(last_capture, std::stoll(p.capture_id));
    const nlohmann::json state{{"format", kStateFormat},     {"version", 1},
                               {"subject", subject_.value},  {"session", session_.value},
                               {"last_capture", last_capture}, {"enrolment", nlohmann::json::parse(enrolment_.to_json())}};
    write_file_atomically(options_.state_path, state.dump(1) + "\n");
}

std::optional<storage::ModelInfo> EnrolmentStation::landmark_model() const {
    if (!landmark_model_) return std::nullopt;
    return landmark_model_->info;
}

// Once per begin() or resume(): the model stays the same for the whole enrolment, even if one is
// trained meanwhile, so that all of a person's captures are placed alike.
void EnrolmentStation::choose_landmark_model() {
    landmark_model_.reset();
    if (options_.auto_landmarks == AutoLandmarkMode::kOff) return;
    std::string why;
    landmark_model_ = station_landmark_model(catalogue_, options_.auto_landmarks, options_.auto_landmarks_min_subjects,
                                             options_.auto_landmarks_model, &why);
    Event e{EventKind::kProgress};
    e.step = "landmarks";
    e.fraction = 1.0;
    if (landmark_model_) {
        e.message = "landmarks placed automatically by model \"" + landmark_model_->info.name + "\" (" +
                    std::to_string(landmark_model_->model.training_subjects.size()) + " subjects)";
        e.detail = LandmarkPlacement{true, landmark_model_->info.id.value, landmark_model_->info.name,
                                     landmark_model_->model.training_subjects.size()};
    } else {
        e.message = "landmarks placed by the operator" + (why.empty() ? std::string() : ": " + why);
        e.detail = LandmarkPlacement{};
    }
    events_.emit(e);
}

void EnrolmentStation::lock_state() {
    if (state_lock_) return;
    const std::filesystem::path path = options_.state_path.string() + ".lock";
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) throw_error(ErrorCode::kIo, "cannot open " + path.string() + ": " + std::strerror(errno));
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
        char pid[32] = {0};
        const auto n = ::pread(fd, pid, sizeof pid - 1, 0);
        ::close(fd);
        throw_error(ErrorCode::kBusy, "the enrolment in " + options_.state_path.string() + " is being run by process " +
                                          (n > 0 ? std::string(pid, static_cast<std::size_t>(n)) : std::string("(unknown)")) +
                                          "; wait for it to end or stop it, then resume");
    }
    const std::string pid = std::to_string(::getpid());
    if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, pid.data(), pid.size(), 0) < 0) {
        // The lock is what counts; the pid is only for the message above.
    }
    state_lock_ = std::shared_ptr<int>(new int(fd), [](int* p) {
        ::close(*p);
        delete p;
    });
}

namespace {

// Poses of the saved state whose capture the catalogue lacks: reset in `state` to be taken again (and
// a session the catalogue lost is opened again: `session` becomes the new one).
std::vector<std::string> find_lost_poses(storage::Catalogue& catalogue_, const StationOptions& options_, storage::SubjectId subject_,
                                         storage::SessionId& session_, nlohmann::json& state) {
    if (!catalogue_.registry().find_subject(subject_)) {
        bool acknowledged = false;
        for (const auto& p : state.at("enrolment").at("poses")) acknowledged = acknowledged || !p.at("capture_id").get<std::string>().empty();
        if (!acknowledged) {
            // Written in the transaction that was to create the subject, which never committed.
            std::error_code ec;
            std::filesystem::remove(options_.state_path, ec);
            throw_error(ErrorCode::kNotFound, "no enrolment in progress: the one in " + options_.state_path.string() +
                                                  " stopped as it began and was never recorded (nothing was kept); start it again");
        }
        throw_error(ErrorCode::kCorrupt, options_.state_path.string() + " names subject " + std::to_string(subject_.value) +
                                             ", which the catalogue does not hold: it lost the subject (restore catalogue.db from a backup)");
    }
    bool session_known = false;
    for (const auto& s : catalogue_.records().sessions(subject_)) session_known = session_known || s.id == session_;
    const auto captures = session_known ? catalogue_.records().captures(session_) : std::vector<storage::Capture>{};
    auto& enrolment = state.at("enrolment");
    auto& poses = enrolment.at("poses");
    std::vector<std::string> lost;
    int first = -1;
    for (std::size_t i = 0; i < poses.size(); ++i) {
        auto& p = poses[i];
        const std::string id = p.at("capture_id").get<std::string>();
        if (id.empty()) continue;
        const std::string pose = p.at("pose").get<std::string>();
        const bool present = std::any_of(captures.begin(), captures.end(),
                                         [&](const storage::Capture& c) { return std::to_string(c.id.value) == id && c.pose == pose; });
        if (present) continue;
        lost.push_back(pose + " (capture " + id + ")");
        p["status"] = "pending";
        p["capture_id"] = "";
        p["attempts"] = 0;
        p["rejections"] = nlohmann::json::array();
        p["accepted_by_operator"] = false;
        p["extra_attempts"] = 0;
        p["review_pending"] = false;
        if (first < 0) first = static_cast<int>(i);
    }
    if (lost.empty()) return lost;
    // Taken again from the first lost pose on (advance() skips the poses still accepted).
    enrolment["step"] = std::string(enrolment_step_name(EnrolmentStep::kPose));
    enrolment["current"] = first;
    // The lost rows took their ids' high-water mark with them: no new capture may get one of them.
    catalogue_.records().keep_capture_ids_above(storage::CaptureId(state.value("last_capture", std::int64_t{0})));
    if (!session_known) {
        catalogue_.write_batch([&] {
            if (catalogue_.registry().consents(subject_).empty())
                catalogue_.registry().record_consent(subject_, enrolment.at("purposes").get<std::vector<std::string>>(), options_.operator_name);
            session_ = catalogue_.records().open_session({subject_, options_.station_name, options_.operator_name, options_.mode, std::nullopt});
        });
    }
    return lost;
}

}  // namespace

void EnrolmentStation::begin(storage::SubjectId subject, const std::vector<std::string>& purposes) {
    lock_state();
    if (has_saved_state(options_.state_path))
        throw_error(ErrorCode::kInvalidArgument, "station: an enrolment is in progress (" + options_.state_path.string() + "); resume it");
    catalogue_.registry().subject(subject);  // throws kNotFound
    choose_landmark_model();      // before anything is recorded: a required model that is missing stops here
    enrolment_.record_consent(purposes, options_.operator_name);
    catalogue_.write_batch([&] {
        catalogue_.registry().record_consent(subject, purposes, options_.operator_name);
        session_ = catalogue_.records().open_session({subject, options_.station_name, options_.operator_name, options_.mode, std::nullopt});
    });
    subject_ = subject;
    save();
    emit_state();
}

void EnrolmentStation::resume() {
    if (!has_saved_state(options_.state_path)) throw_error(ErrorCode::kNotFound, options_.state_path.string() + ": no enrolment in progress");
    lock_state();  // before anything is read: a second station on this enrolment stops here
    const std::string state = read_whole_file(options_.state_path, options_.state_path.string() + ": no enrolment in progress");
    std::vector<std::string> lost;
    try {
        auto j = nlohmann::json::parse(state);
        if (j.at("format") != kStateFormat || j.at("version") != 1)
            throw_error(ErrorCode::kCorrupt, options_.state_path.string() + ": not a station state");
        subject_ = storage::SubjectId(j.at("subject").get<std::int64_t>());
        session_ = storage::SessionId(j.at("session").get<std::int64_t>());
        lost = find_lost_poses(catalogue_, options_, subject_, session_, j);
        enrolment_ = Enrolment::from_json(j.at("enrolment").dump());
        reconcile_with_catalogue(j.at("last_capture").get<std::int64_t>());
    } catch (const nlohmann::json::exception& e) {
        throw_error(ErrorCode::kCorrupt, options_.state_path.string() + ": " + e.what());
    }
    if (!lost.empty()) {
        summary_.lost_poses = lost;
        Event e{EventKind::kError};
        e.step = "resume";
        std::string names;
        for (const auto& l : lost) names += (names.empty() ? "" : ", ") + l;
        e.message = "the catalogue lost " + std::to_string(lost.size()) + " acknowledged pose(s): " + names + "; they are taken again";
        e.detail = LostPoses{lost};
        events_.emit(e);
    }
    choose_landmark_model();
    emit_state();
}

// Captures the catalogue acknowledged after the saved state (a crash between the two writes) are
// applied to the state machine in order, so they are neither lost nor taken again.
void EnrolmentStation::reconcile_with_catalogue(std::int64_t known) {
    auto captures = catalogue_.records().captures(session_);
    std::sort(captures.begin(), captures.end(), [](const auto& a, const auto& b) { return a.id < b.id; });
    for (const auto& c : captures) {
        if (c.id.value <= known || enrolment_.step() != EnrolmentStep::kPose) continue;
        if (enrolment_.current().pose != c.pose || enrolment_.awaiting_operator()) continue;
        enrolment_.capture_assessed(c.verdict == storage::CaptureVerdict::kAccepted, c.verdict_reason, capture_key(c.id));
        ++summary_.captures;
    }
    save();
}

void EnrolmentStation::emit_state() {
    Event e(EventKind::kState);
    e.step = std::string(enrolment_step_name(enrolment_.step()));
    if (enrolment_.step() == EnrolmentStep::kPose) e.pose = enrolment_.current().pose;
    e.message = "enrolment: " + e.step + (e.pose.empty() ? "" : " (" + e.pose + ")");
    events_.emit(e);
}

void EnrolmentStation::check_devices() {
    Event progress{EventKind::kProgress};
    progress.step = "device check";
    const auto identity = devices_.scanner->identify();
    devices_.scanner->configure(options_.scanner);
    device_serials_["scanner"] = identity.serial;
    progress.fraction = 0.33;
    progress.message = "scanner " + identity.model + " (" + identity.serial + ") ready";
    events_.emit(progress);
    const auto lights = devices_.lights->info();
    device_serials_["lights"] = lights.serial;
    devices_.lights->set_levels(options_.idle_levels, options_.fade_s);
    sleep_scaled(0.5, options_.time_scale);  // filaments settle before the photometer is read
    const auto health = devices_.lights->lamp_health();
    for (std::size_t i = 0; i < health.size(); ++i)
        if (health[i] == drivers::LampHealth::kFailed)
            throw_error(ErrorCode::kDevice, "lamp " + std::to_string(i + 1) + " gives no light: replace it, then resume the enrolment");
    progress.fraction = 0.66;
    progress.message = "lamps (widget " + lights.serial + ") warm";
    events_.emit(progress);
    devices_.camera->start();
    (void)devices_.camera->grab(2000);
    device_serials_["camera"] = devices_.camera->name();
    progress.fraction = 1.0;
    progress.message = "camera " + devices_.camera->name() + " streaming";
    events_.emit(progress);
    enrolment_.devices_ready();
    save();
    emit_state();
}

const processing::CorrespondedScan* EnrolmentStation::neutral() {
    if (neutral_) return &*neutral_;
    for (const auto& p : enrolment_.poses())
        if (is_neutral(p.pose) && p.status == PoseStatus::kAccepted && !p.capture_id.empty()) {
            const auto capture = catalogue_.records().capture(storage::CaptureId(std::stoll(p.capture_id)));
            const auto sets = catalogue_.records().landmarks(capture.id);
            if (sets.empty()) return nullptr;
            processing::PoseScan scan{std::string(kNeutralPoseName), capture_range_image(catalogue_, capture), std::nullopt, sets.back().positions};
            neutral_ = processing::correspond_scan(scan, options_.pipeline);
            return &*neutral_;
        }
    return nullptr;
}

void EnrolmentStation::fall_back(const std::string& pose, int attempt, const std::string& why, std::optional<storage::LandmarkSet>& fit_set) {
    ++summary_.landmark_fallbacks;
    if (fit_set && fit_set->review == storage::LandmarkReview::kNeeded) --summary_.reviews_pending;
    if (fit_set) --summary_.auto_landmarks;  // the placer placed this capture's landmarks after all
    if (fit_set) {
        // Kept on record (what the model did on this scan), superseded by the placer's set.
        fit_set->review = storage::LandmarkReview::kReviewed;
        fit_set->review_reasons = join_reasons({fit_set->review_reasons, why});
    }
    Event e{EventKind::kLandmarkReview};
    e.pose = pose;
    e.attempt = attempt;
    e.message = pose + ": automatic landmarks failed (" + why + "); the operator places them";
    LandmarkReviewRequest review;
    review.reviewer = "operator";
    review.fallback = true;
    review.reasons = {why};
    e.detail = std::move(review);
    events_.emit(e);
}

PlacedLandmarks EnrolmentStation::place_landmarks(const std::string& pose, int attempt, const processing::ScanMesh& raw,
                                                  const ColourImage& colour, std::optional<storage::LandmarkSet>& fit_set) {
    if (!landmark_model_) return placer_(pose, attempt, raw);
    Event progress{EventKind::kProgress};
    progress.pose = pose;
    progress.attempt = attempt;
    progress.step = "landmarks";
    progress.message = "placing the landmarks (model \"" + landmark_model_->info.name + "\")";
    events_.emit(progress);
    processing::AutoLandmarkOptions o = options_.auto_landmark_fit;
    o.min_training_subjects = options_.auto_landmarks_min_subjects;
    processing::AutoLandmarks fit;
    try {
        fit = processing::place_landmarks_automatically(landmark_model_->model, raw, &colour, o);
    } catch (const Error& e) {
        // No face found (or a fit that cannot run): the person may have turned away; the placer decides.
        if (e.code() != ErrorCode::kNotFound && e.code() != ErrorCode::kInvalidArgument) throw;
        fall_back(pose, attempt, e.what(), fit_set);
        return placer_(pose, attempt, raw);
    }
    ++summary_.auto_landmarks;
    fit_set = landmark_set_from_fit(storage::CaptureId{}, fit, landmark_model_->info);
    PlacedLandmarks placed;
    placed.positions = fit.positions;
    placed.source = storage::LandmarkSource::kAuto;
    placed.author = fit_set->author;
    if (!fit.needs_review) return placed;

    const bool operator_reviews = options_.mode == storage::SessionMode::kOperator;
    enrolment_.landmarks_need_review(fit_set->review_reasons);
    save();
    emit_state();
    const Prompt prompt = landmark_review_prompt(pose);
    Event e{EventKind::kLandmarkReview};
    e.pose = pose;
    e.attempt = attempt;
    e.message = pose + ": landmarks need review (confidence " + std::to_string(static_cast<int>(std::lround(fit.overall_confidence * 100))) +
                " %" + (fit.review_reasons.empty() ? std::string() : ": " + fit_set->review_reasons) + ")" +
                (operator_reviews ? "; the operator corrects them" : "; kept for a later review");
    LandmarkReviewRequest review;
    review.reviewer = operator_reviews ? "operator" : "later";
    review.overall_confidence = fit.overall_confidence;
    review.confidence = fit.confidence;
    review.reasons = fit.review_reasons;
    review.model = landmark_model_->info.id.value;
    review.prompt = prompt;
    e.detail = std::move(review);
    events_.emit(e);
    if (!operator_reviews) {
        enrolment_.review_deferred();
        ++summary_.reviews_pending;
        save();
        return placed;
    }
    PlacedLandmarks corrected = placer_(pose, attempt, raw);
    if (corrected.source == storage::LandmarkSource::kAuto) corrected.source = storage::LandmarkSource::kManual;
    fit_set->review = storage::LandmarkReview::kReviewed;  // looked at and superseded by the correction
    enrolment_.landmarks_reviewed();
    ++summary_.landmark_reviews;
    save();
    return corrected;
}

void EnrolmentStation::capture_current_pose() {
    const PoseRecord& record = enrolment_.current();
    const std::string pose = record.pose;
    int attempt = 1;
    for (const auto& c : catalogue_.records().captures(session_))
        if (c.pose == pose) attempt = std::max(attempt, c.attempt + 1);

    const Prompt prompt = enrolment_.prompt();
    Event e{EventKind::kPrompt};
    e.pose = pose;
    e.attempt = attempt;
    e.message = prompt.english;
    e.detail = prompt;
    events_.emit(e);
    for (int s = options_.countdown_s; s > 0; --s) {
        Event tick{EventKind::kCountdown};
        tick.pose = pose;
        tick.attempt = attempt;
        tick.seconds = s;
        events_.emit(tick);
        sleep_scaled(1.0, options_.time_scale);
    }

    devices_.lights->set_levels(options_.capture_levels, options_.fade_s);
    devices_.scanner->start_scan();
    for (;;) {
        const auto p = devices_.scanner->progress();
        Event tick{EventKind::kProgress};
        tick.pose = pose;
        tick.attempt = attempt;
        tick.step = "sweep";
        tick.fraction = p.sweep_fraction;
        events_.emit(tick);
        if (p.state != drivers::ScannerState::kScanning) break;
        sleep_scaled(0.25, options_.time_scale);
    }
    drivers::ScanImages images = devices_.scanner->fetch();
    const drivers::CameraFrame photo = devices_.camera->grab(2000);
    devices_.lights->set_levels(options_.idle_levels, options_.fade_s);

    // Judge it while the person is still seated.
    processing::PoseScan scan{pose, std::move(images.range), std::move(images.colour), {}};
    processing::ScanMesh raw = mesh_from_range_image(scan.range, &*scan.colour, options_.pipeline.mesh);
    if (observer_) observer_(pose, attempt, raw);
    std::optional<storage::LandmarkSet> fit_set;  // the automatic fit, stored before any correction
    PlacedLandmarks landmarks = place_landmarks(pose, attempt, raw, *scan.colour, fit_set);
    scan.landmarks = landmarks.positions;
    std::optional<processing::CorrespondedScan> corresponded_or;
    try {
        corresponded_or = processing::correspond_scan(scan, fit_set ? raw : std::move(raw), options_.pipeline);
    } catch (const Error& e) {
        // An automatic fit whose landmarks do not even lie on the scan: the placer's turn.
        if (!fit_set || landmarks.source != storage::LandmarkSource::kAuto || e.code() != ErrorCode::kInvalidArgument) throw;
        fall_back(pose, attempt, std::string("its landmarks do not lie on the scan: ") + e.what(), fit_set);
        landmarks = placer_(pose, attempt, raw);
        scan.landmarks = landmarks.positions;
        corresponded_or = processing::correspond_scan(scan, std::move(raw), options_.pipeline);
    }
    processing::CorrespondedScan corresponded = std::move(*corresponded_or);
    processing::QualityReport quality = corresponded.quality;
    if (!is_neutral(pose)) {
        if (const auto* n = neutral()) {
            const auto related = processing::relate_to_neutral(corresponded, *n, options_.pipeline);
            quality.merge(related.quality);
        }
    }
    const bool passed = quality.passed();

    storage::NewCapture c;
    c.session = session_;
    c.pose = pose;
    c.attempt = attempt;
    c.device_serials = device_serials_;
    c.settings_json = settings_json(options_.scanner, options_.capture_levels);
    for (const auto& check : quality.checks) c.quality[check.name] = check.value;
    c.verdict = passed ? storage::CaptureVerdict::kAccepted : storage::CaptureVerdict::kRejected;
    c.verdict_reason = quality.reasons();
    c.files = {{"range", "fsr", encode_range_image(scan.range)},
               {"colour", "png", encode_png(*scan.colour)},
               {"photo", "png", encode_png(colour_of(photo))}};
    storage::CaptureId id;
    catalogue_.write_batch([&] {
        id = catalogue_.records().add_capture(c);
        if (fit_set) {
            fit_set->capture = id;
            catalogue_.records().add_landmarks(*fit_set);
        }
        if (landmarks.source != storage::LandmarkSource::kAuto) {  // the placer's set: the newest, so the one used
            storage::LandmarkSet set;
            set.capture = id;
            set.source = landmarks.source;
            set.author = landmarks.author;
            const auto& face = processing::base_face();
            for (const auto& l : face.landmarks) set.names.push_back(l.name);
            set.positions = landmarks.positions;
            if (fit_set) set.review = storage::LandmarkReview::kReviewed;  // an operator's correction of the fit
            catalogue_.records().add_landmarks(set);
        }
    });
    ++summary_.captures;
    if (!passed) {
        ++summary_.retakes;
        summary_.rejection_reasons.push_back(pose + " #" + std::to_string(attempt) + ": " + quality.reasons());
    }
    if (is_neutral(pose) && passed) neutral_ = std::move(corresponded);

    enrolment_.capture_assessed(passed, quality.reasons(), capture_key(id));
    save();
    Event verdict{EventKind::kQuality};
    verdict.pose = pose;
    verdict.attempt = attempt;
    verdict.passed = passed;
    verdict.message = passed ? pose + " accepted" : pose + " rejected: " + quality.reasons();
    verdict.detail = QualityVerdict{id.value, quality.checks};
    events_.emit(verdict);
}

StationSummary EnrolmentStation::run() {
    summary_.subject = subject_;
    summary_.session = session_;
    if (!subject_.valid()) throw_error(ErrorCode::kInvalidArgument, "station: begin() or resume() first");
    if (enrolment_.step() == EnrolmentStep::kDeviceCheck) check_devices();
    else if (enrolment_.step() == EnrolmentStep::kPose) {  // resumed past the device check
        device_serials_ = {{"scanner", devices_.scanner->identify().serial},
                           {"lights", devices_.lights->info().serial},
                           {"camera", devices_.camera->name()}};
        devices_.scanner->configure(options_.scanner);
        devices_.camera->start();
    }
    while (enrolment_.step() == EnrolmentStep::kPose) {
        if (enrolment_.awaiting_operator()) {
            const PoseRecord record = enrolment_.current();
            const OperatorDecision decision = policy_(record);
            Event e{EventKind::kOperator};
            e.pose = record.pose;
            switch (decision) {
                case OperatorDecision::kAcceptAnyway:
                    enrolment_.accept_anyway(record.capture_id);
                    e.message = "operator accepted " + record.pose + " anyway";
                    if (is_neutral(record.pose)) neutral_.reset();
                    catalogue_.records().set_capture_verdict(storage::CaptureId(std::stoll(record.capture_id)), storage::CaptureVerdict::kAccepted,
                                                   "accepted by the operator: " + record.rejections.back());
                    break;
                case OperatorDecision::kRetake:
                    enrolment_.retake();
                    e.message = "operator asked for another attempt at " + record.pose;
                    break;
                case OperatorDecision::kSkip:
                    enrolment_.skip();
                    e.message = "operator skipped " + record.pose;
                    break;
                case OperatorDecision::kAbort:
                    enrolment_.abort();
                    e.message = "operator aborted the enrolment";
                    break;
            }
            save();
            events_.emit(e);
            emit_state();
            continue;
        }
        capture_current_pose();
        if (enrolment_.step() != EnrolmentStep::kPose || !is_neutral(enrolment_.current().pose)) emit_state();
    }
    bool session_open = false;
    for (const auto& s : catalogue_.records().sessions(subject_))
        if (s.id == session_) session_open = s.state == storage::SessionState::kOpen;
    if (!session_open) {
        // A resumed enrolment whose ending was already recorded: nothing to queue again.
    } else if (enrolment_.step() == EnrolmentStep::kProcessingQueued) {
        catalogue_.write_batch([&] {
            catalogue_.job_queue().enqueue_job("process_subject", subject_, std::nullopt);
            catalogue_.records().set_session_state(session_, storage::SessionState::kCompleted);
        });
    } else if (enrolment_.step() == EnrolmentStep::kAborted) {
        catalogue_.records().set_session_state(session_, storage::SessionState::kAborted);
    }
    devices_.camera->stop();
    // The enrolment is over: its lock file goes (while still held, so nobody can take it meanwhile).
    if (state_lock_ && (enrolment_.step() == EnrolmentStep::kProcessingQueued || enrolment_.step() == EnrolmentStep::kAborted)) {
        std::error_code ec;
        std::filesystem::remove(options_.state_path.string() + ".lock", ec);
    }
    summary_.step = enrolment_.step();
    summary_.landmark_model = landmark_model();
    for (const auto& p : enrolment_.poses()) summary_.accepted += p.status == PoseStatus::kAccepted ? 1 : 0;
    return summary_;
}

}  // namespace facestation::capture
