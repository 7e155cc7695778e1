// EnrolmentStation: one enrolment through the devices, the checks and the catalogue (station.h).
#include "facestation/capture/station.h"

#include <algorithm>
#include <chrono>
#include <fstream>
#include <sstream>
#include <thread>

#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"
#include "facestation/core/image_io.h"
#include "facestation/core/range_image_io.h"
#include "facestation/processing/base_face.h"

namespace facestation::capture {
namespace {

constexpr const char* kStateFormat = "facestation-station-state";

void sleep_scaled(double seconds, double time_scale) {
    if (seconds * time_scale > 0.0) std::this_thread::sleep_for(std::chrono::duration<double>(seconds * time_scale));
}

RangeImage range_of(const drivers::RangeGrid& grid) {
    RangeImage r;
    r.width = grid.width;
    r.height = grid.height;
    r.xyz = grid.xyz;
    r.valid = grid.valid;
    return r;
}

ColourImage colour_of(const drivers::RgbImage& image) {
    ColourImage c;
    c.width = image.width;
    c.height = image.height;
    c.rgb = image.rgb;
    return c;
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

const storage::RawFileRef& file_of(const storage::Capture& capture, const std::string& role) {
    for (const auto& f : capture.files)
        if (f.role == role) return f;
    throw_error(ErrorCode::kNotFound, "capture " + std::to_string(capture.id.value) + " has no " + role + " file");
}

}  // namespace

RangeImage capture_range_image(const storage::Catalogue& catalogue, const storage::Capture& capture) {
    return decode_range_image(catalogue.read_raw_file(file_of(capture, "range")), "capture " + std::to_string(capture.id.value));
}

ColourImage capture_colour_image(const storage::Catalogue& catalogue, const storage::Capture& capture) {
    return decode_png(catalogue.read_raw_file(file_of(capture, "colour")), "capture " + std::to_string(capture.id.value));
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
                               {"last_capture", last_capture}, {"enrolment", enrolment_.to_json()}};
    write_file_atomically(options_.state_path, state.dump(1) + "\n");
}

void EnrolmentStation::begin(storage::SubjectId subject, const std::vector<std::string>& purposes) {
    if (has_saved_state(options_.state_path))
        throw_error(ErrorCode::kInvalidArgument, "station: an enrolment is in progress (" + options_.state_path.string() + "); resume it");
    catalogue_.subject(subject);  // throws kNotFound
    enrolment_.record_consent(purposes, options_.operator_name);
    catalogue_.write_batch([&] {
        catalogue_.record_consent(subject, purposes, options_.operator_name);
        session_ = catalogue_.open_session({subject, options_.station_name, options_.operator_name, options_.mode, std::nullopt});
    });
    subject_ = subject;
    save();
    emit_state();
}

void EnrolmentStation::resume() {
    std::ifstream in(options_.state_path);
    if (!in) throw_error(ErrorCode::kNotFound, options_.state_path.string() + ": no enrolment in progress");
    std::ostringstream ss;
    ss << in.rdbuf();
    try {
        const auto j = nlohmann::json::parse(ss.str());
        if (j.at("format") != kStateFormat || j.at("version") != 1)
            throw_error(ErrorCode::kCorrupt, options_.state_path.string() + ": not a station state");
        subject_ = storage::SubjectId(j.at("subject").get<std::int64_t>());
        session_ = storage::SessionId(j.at("session").get<std::int64_t>());
        enrolment_ = Enrolment::from_json(j.at("enrolment"));
        reconcile_with_catalogue(j.at("last_capture").get<std::int64_t>());
    } catch (const nlohmann::json::exception& e) {
        throw_error(ErrorCode::kCorrupt, options_.state_path.string() + ": " + e.what());
    }
    emit_state();
}

// Captures the catalogue acknowledged after the saved state (a crash between the two writes) are
// applied to the state machine in order, so they are neither lost nor taken again.
void EnrolmentStation::reconcile_with_catalogue(std::int64_t known) {
    auto captures = catalogue_.captures(session_);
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
        if (p.pose == "neutral" && p.status == PoseStatus::kAccepted && !p.capture_id.empty()) {
            const auto capture = catalogue_.capture(storage::CaptureId(std::stoll(p.capture_id)));
            const auto sets = catalogue_.landmarks(capture.id);
            if (sets.empty()) return nullptr;
            processing::PoseScan scan{"neutral", capture_range_image(catalogue_, capture), std::nullopt, sets.back().positions};
            neutral_ = processing::correspond_scan(scan, options_.pipeline);
            return &*neutral_;
        }
    return nullptr;
}

void EnrolmentStation::capture_current_pose() {
    const PoseRecord& record = enrolment_.current();
    const std::string pose = record.pose;
    int attempt = 1;
    for (const auto& c : catalogue_.captures(session_))
        if (c.pose == pose) attempt = std::max(attempt, c.attempt + 1);

    const Prompt prompt = enrolment_.prompt();
    Event e{EventKind::kPrompt};
    e.pose = pose;
    e.attempt = attempt;
    e.message = prompt.english;
    e.detail = {{"english", prompt.english}, {"portuguese", prompt.portuguese}, {"example_image", prompt.example_image}};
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
    const drivers::ScanImages images = devices_.scanner->fetch();
    const drivers::CameraFrame photo = devices_.camera->grab(2000);
    devices_.lights->set_levels(options_.idle_levels, options_.fade_s);

    // Judge it while the person is still seated.
    processing::PoseScan scan{pose, range_of(images.range), colour_of(images.colour), {}};
    processing::ScanMesh raw = mesh_from_range_image(scan.range, &*scan.colour, options_.pipeline.mesh);
    const PlacedLandmarks landmarks = placer_(pose, attempt, raw);
    scan.landmarks = landmarks.positions;
    processing::CorrespondedScan corresponded = processing::correspond_scan(scan, std::move(raw), options_.pipeline);
    processing::QualityReport quality = corresponded.quality;
    if (pose != "neutral") {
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
        id = catalogue_.add_capture(c);
        storage::LandmarkSet set;
        set.capture = id;
        set.source = landmarks.source;
        set.author = landmarks.author;
        const auto& face = processing::base_face();
        for (const auto& l : face.landmarks) set.names.push_back(l.name);
        set.positions = landmarks.positions;
        catalogue_.add_landmarks(set);
    });
    ++summary_.captures;
    if (!passed) {
        ++summary_.retakes;
        summary_.rejection_reasons.push_back(pose + " #" + std::to_string(attempt) + ": " + quality.reasons());
    }
    if (pose == "neutral" && passed) neutral_ = std::move(corresponded);

    enrolment_.capture_assessed(passed, quality.reasons(), capture_key(id));
    save();
    Event verdict{EventKind::kQuality};
    verdict.pose = pose;
    verdict.attempt = attempt;
    verdict.passed = passed;
    verdict.message = passed ? pose + " accepted" : pose + " rejected: " + quality.reasons();
    nlohmann::json checks = nlohmann::json::array();
    for (const auto& check : quality.checks)
        checks.push_back({{"name", check.name}, {"passed", check.passed}, {"value", check.value}, {"limit", check.limit}, {"reason", check.reason}});
    verdict.detail = {{"capture", id.value}, {"checks", checks}};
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
                    if (record.pose == "neutral") neutral_.reset();
                    catalogue_.set_capture_verdict(storage::CaptureId(std::stoll(record.capture_id)), storage::CaptureVerdict::kAccepted,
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
        if (enrolment_.step() != EnrolmentStep::kPose || enrolment_.current().pose != "neutral") emit_state();
    }
    bool session_open = false;
    for (const auto& s : catalogue_.sessions(subject_))
        if (s.id == session_) session_open = s.state == storage::SessionState::kOpen;
    if (!session_open) {
        // A resumed enrolment whose ending was already recorded: nothing to queue again.
    } else if (enrolment_.step() == EnrolmentStep::kProcessingQueued) {
        catalogue_.write_batch([&] {
            catalogue_.enqueue_job("process_subject", subject_, std::nullopt);
            catalogue_.set_session_state(session_, storage::SessionState::kCompleted);
        });
    } else if (enrolment_.step() == EnrolmentStep::kAborted) {
        catalogue_.set_session_state(session_, storage::SessionState::kAborted);
    }
    devices_.camera->stop();
    summary_.step = enrolment_.step();
    for (const auto& p : enrolment_.poses()) summary_.accepted += p.status == PoseStatus::kAccepted ? 1 : 0;
    return summary_;
}

}  // namespace facestation::capture
