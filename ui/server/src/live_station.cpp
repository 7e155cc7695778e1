// LiveStation and PreviewHub (live_station.h): the simulated station driven from the browser.
#include "live_station.h"

#include <malloc.h>

#include <unistd.h>

#include <fstream>
#include <regex>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "facestation/capture/processing_jobs.h"
#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"
#include "facestation/ui/cli_support.h"
#include "facestation/ui/event_json.h"
#include "facestation/drivers/device_factory.h"
#include "facestation/drivers/sim_camera.h"
#include "facestation/processing/face_model.h"
#include "facestation/sim/simulated_operator.h"
#include "facestation/sim/simulated_subject.h"
#include "facestation/storage/catalogue.h"

namespace facestation::server {

// ---------------------------------------------------------------- preview

PreviewHub::PreviewHub(int fps) : fps_(std::max(1, fps)) {}
PreviewHub::~PreviewHub() { stop(); }

void PreviewHub::start() {
    thread_ = std::thread([this] { run(); });
    scene_thread_ = std::thread([this] { refresh_scene(); });
}

void PreviewHub::stop() {
    stopping_ = true;
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
    if (scene_thread_.joinable()) scene_thread_.join();
}

void PreviewHub::set_subject(std::shared_ptr<sim::SimulatedSubject> subject, std::int64_t owner) {
    std::lock_guard lock(mutex_);
    subject_ = std::move(subject);
    subject_owner_ = owner;
    // A person's scene shown until the new one is rendered is nobody's to see but an operator's (the
    // empty head rest, owner 0, shows no one).
    if (scene_owner_ != owner && scene_owner_ != 0) scene_owner_ = -1;
}

void PreviewHub::watch(int delta) { watchers_ += delta; }

std::uint64_t PreviewHub::frames() const {
    std::lock_guard lock(mutex_);
    return seq_;
}

std::uint64_t PreviewHub::next_frame(std::uint64_t after, std::chrono::milliseconds wait, std::string& jpeg, std::int64_t& owner) {
    std::unique_lock lock(mutex_);
    cv_.wait_for(lock, wait, [&] { return stopping_ || seq_ > after; });
    if (seq_ <= after) return 0;
    jpeg = jpeg_;
    owner = jpeg_owner_;
    return seq_;
}

// The simulated camera renders the person with the full scanner physics (a fraction of a second a
// picture), far slower than a camera's 25-30 frames per second. The scene it sees is therefore
// refreshed here in the background a few times a second, and the camera (sim_camera.h: wire format,
// frame pacing) and the JPEG encoding run at the full rate on the latest scene, as with a real camera
// whose subject moves slowly.
void PreviewHub::refresh_scene() {
    const drivers::FrameSource empty_rest = drivers::make_synthetic_head_source();
    drivers::FrameRequest request;
    request.config.mode = drivers::ScanMode::kFast;
    request.lamp_levels = {1.0, 1.0};
    std::shared_ptr<sim::SimulatedSubject> shown;
    bool first = true;
    while (!stopping_) {
        std::shared_ptr<sim::SimulatedSubject> subject;
        std::int64_t owner = 0;
        {
            std::lock_guard lock(mutex_);
            subject = subject_;
            owner = subject_owner_;
        }
        if (first || (watchers_ > 0 && subject) || subject != shown) {
            try {
                auto images = std::make_shared<drivers::ScanImages>(
                    subject ? drivers::make_sim_subject_camera_source(subject)(request) : empty_rest(request));
                std::lock_guard lock(mutex_);
                scene_ = std::move(images);
                // Whom it shows, unless the person changed while it was rendered.
                scene_owner_ = subject_ == subject ? owner : -1;
                shown = subject;
                first = false;
            } catch (const std::exception& e) {
                std::fprintf(stderr, "facestation serve: preview scene: %s\n", e.what());
            }
        }
        for (int i = 0; i < 25 && !stopping_; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(40));
    }
}

void PreviewHub::run() {
    drivers::SimCameraOptions co;
    co.frame_rate_hz = fps_;
    std::int64_t grabbed_owner = 0;  // the owner of the scene the camera's last frame was made from
    co.source = [this, &grabbed_owner](const drivers::FrameRequest&) {
        for (;;) {
            {
                std::lock_guard lock(mutex_);
                if (scene_) {
                    grabbed_owner = scene_owner_;
                    return *scene_;
                }
            }
            if (stopping_) throw_error(ErrorCode::kCancelled, "preview stopped");
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
        }
    };
    auto camera = drivers::make_sim_camera(co);
    camera->start({drivers::PixelFormat::kMjpeg, 640, 480});
    const std::vector<int> jpeg_params{cv::IMWRITE_JPEG_QUALITY, 80};
    while (!stopping_) {
        if (watchers_ <= 0) {
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
            continue;
        }
        try {
            const auto frame = camera->grab(1000);
            const cv::Mat bgr(frame.height, frame.width, CV_8UC3, const_cast<std::uint8_t*>(frame.bgr.data()));
            std::vector<std::uint8_t> buf;
            cv::imencode(".jpg", bgr, buf, jpeg_params);
            std::lock_guard lock(mutex_);
            jpeg_.assign(buf.begin(), buf.end());
            // A change of person since the grab makes the frame nobody's.
            jpeg_owner_ = scene_owner_ == grabbed_owner ? grabbed_owner : -1;
            ++seq_;
            cv_.notify_all();
        } catch (const Error& e) {
            if (e.code() != ErrorCode::kCancelled) std::fprintf(stderr, "facestation serve: preview: %s\n", e.what());
        }
    }
}

// ---------------------------------------------------------------- live enrolment

namespace {
// Files of the enrolment the server runs, in the data directory: the station's state (capture/station.h)
// and a marker written before the catalogue session opens, so that a server killed at any moment leaves
// a name to find its session by.
std::filesystem::path state_file(const ServerOptions& o, std::int64_t subject) {
    return o.data_dir / ("serve-enrolment-" + std::to_string(subject) + ".json");
}
std::filesystem::path marker_file(const ServerOptions& o, std::int64_t subject) {
    return o.data_dir / ("serve-enrolment-" + std::to_string(subject) + ".started");
}

fleet::BackgroundSyncOptions fleet_sync_options(const ServerOptions& o) {
    fleet::BackgroundSyncOptions b;
    b.enabled = o.fleet_sync;
    b.log = [](const std::string& line) { std::fprintf(stderr, "facestation serve: %s\n", line.c_str()); };
    return b;
}
}  // namespace

LiveStation::LiveStation(const ServerOptions& options, EventHub& hub, PreviewHub& preview)
    : options_(options), hub_(hub), preview_(preview), fleet_sync_(options.data_dir, fleet_sync_options(options)) {
    devices_ = {{"scanner", "not checked"}, {"lamps", "not checked"}, {"camera", "not checked"}};
    close_interrupted_enrolments();
    // Processing events, with the time the last jobs took: the kiosk shows how far the building of the
    // person's face has come against it (the pipeline reports no stages of its own).
    processing_events_.subscribe([this](const capture::Event& e) {
        const auto* progress = std::get_if<capture::JobProgress>(&e.detail);
        const std::int64_t subject = progress ? progress->subject : 0;
        const std::int64_t job = progress ? progress->job : 0;
        nlohmann::json j = ui::event_json(e);
        {
            std::lock_guard lock(mutex_);
            const auto now = std::chrono::steady_clock::now();
            if (e.step == "started") {
                processing_started_[job] = now;
                if (!processing_ms_.empty()) {
                    std::vector<std::int64_t> v(processing_ms_.begin(), processing_ms_.end());
                    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
                    j["expected_ms"] = v[v.size() / 2];
                }
            } else if (const auto it = processing_started_.find(job); it != processing_started_.end()) {
                if (e.step == "done") {
                    processing_ms_.push_back(std::chrono::duration_cast<std::chrono::milliseconds>(now - it->second).count());
                    if (processing_ms_.size() > 5) processing_ms_.pop_front();
                }
                processing_started_.erase(it);
            }
        }
        hub_.publish(j, subject, true);
    });
    worker_ = std::thread([this] { processing_loop(); });
}

LiveStation::~LiveStation() { shutdown(); }

void LiveStation::shutdown() {
    {
        std::lock_guard lock(mutex_);
        stopping_ = true;
        abort_requested_ = true;
        cv_.notify_all();
    }
    {
        std::lock_guard lock(job_mutex_);
        kicked_ = true;
        job_cv_.notify_all();
    }
    if (thread_.joinable()) thread_.join();
    if (worker_.joinable()) worker_.join();
    fleet_sync_.stop();  // a bounded final pass: what the enrolment and the jobs stored goes out now
}

void LiveStation::wake_fleet_sync() { fleet_sync_.wake(); }

void LiveStation::close_interrupted_enrolments() {
    // serve-enrolment-<subject>.json (the station's state), .json.lock (the station's lock on it, which
    // a killed process leaves unheld), .started (the marker), and what an atomic write killed half-way
    // leaves (.serve-enrolment-<subject>.json.tmp<n>).
    static const std::regex ours(R"(^\.?serve-enrolment-(\d{1,18})\.(json|started)(\.lock|\.tmp\d*)?$)");
    std::map<std::int64_t, std::vector<std::filesystem::path>> subjects;
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator(options_.data_dir, ec)) {
        const std::string name = e.path().filename().string();
        std::smatch m;
        if (std::regex_match(name, m, ours)) subjects[std::stoll(m[1].str())].push_back(e.path());
    }
    // An enrolment whose marker names a live server (another `serve` on this data directory) is that
    // server's, not interrupted.
    std::erase_if(subjects, [&](const auto& kv) {
        std::ifstream in(marker_file(options_, kv.first));
        long pid = 0;
        if (!(in >> pid) || pid <= 0 || pid == ::getpid()) return false;
        std::ifstream cmd("/proc/" + std::to_string(pid) + "/cmdline");
        std::string line;
        std::getline(cmd, line, '\0');
        return line.find("facestation") != std::string::npos;
    });
    if (subjects.empty()) return;
    storage::CatalogueOptions co;
    co.actor = "serve";
    storage::Catalogue catalogue(options_.data_dir, co);
    for (const auto& [id, files] : subjects) {
        nlohmann::json entry{{"subject", id}, {"sessions", nlohmann::json::array()}, {"captures", 0}};
        try {
            for (const auto& s : catalogue.records().sessions(storage::SubjectId(id))) {
                if (s.state != storage::SessionState::kOpen) continue;
                catalogue.records().set_session_state(s.id, storage::SessionState::kAborted);
                entry["sessions"].push_back(s.id.value);
                entry["mode"] = std::string(storage::to_string(s.mode));
            }
            entry["captures"] = catalogue.records().subject_captures(storage::SubjectId(id)).size();
            catalogue.audit().record_action("serve.enrolment_interrupted", "subject", id, entry.dump());
        } catch (const Error& e) {
            entry["error"] = e.what();  // an erased subject: nothing to close
        }
        for (const auto& f : files) std::filesystem::remove(f, ec);
        entry["message"] = "the enrolment of subject " + std::to_string(id) + " was interrupted by a server restart: its session is closed as aborted, " +
                           std::to_string(entry["captures"].get<std::size_t>()) + " captures kept";
        std::fprintf(stderr, "facestation serve: %s\n", entry["message"].get<std::string>().c_str());
        interrupted_.push_back(entry);
    }
}

bool LiveStation::running() const {
    std::lock_guard lock(mutex_);
    return running_;
}

std::int64_t LiveStation::subject() const {
    std::lock_guard lock(mutex_);
    return subject_;
}

nlohmann::json LiveStation::status() const {
    std::lock_guard lock(mutex_);
    nlohmann::json j = state_;
    j["running"] = running_;
    j["awaiting_operator"] = awaiting_;
    j["subject"] = subject_;
    j["faults"] = nlohmann::json::array();
    for (const auto& f : faults_) j["faults"].push_back(f);
    j["devices"] = devices_;
    j["interrupted"] = interrupted_;
    return j;
}

void LiveStation::start(std::int64_t subject, bool kiosk, const std::string& operator_name, const std::vector<std::string>& purposes) {
    std::lock_guard lock(mutex_);
    if (running_) throw_error(ErrorCode::kBusy, "an enrolment is running already (subject " + std::to_string(subject_) + ")");
    if (stopping_) throw_error(ErrorCode::kCancelled, "the server is stopping");
    if (thread_.joinable()) thread_.join();  // the previous one has ended
    running_ = true;
    awaiting_ = false;
    abort_requested_ = false;
    decision_.reset();
    subject_ = subject;
    state_ = {{"step", "consent"}, {"pose", ""}, {"mode", kiosk ? "kiosk" : "operator"}, {"poses", nlohmann::json::object()}};
    thread_ = std::thread([this, subject, kiosk, operator_name, purposes] { run_enrolment(subject, kiosk, operator_name, purposes); });
}

void LiveStation::decide(LiveDecision decision) {
    std::lock_guard lock(mutex_);
    if (!running_) throw_error(ErrorCode::kInvalidArgument, "no enrolment is running");
    if (decision == LiveDecision::kAbort) {
        abort_requested_ = true;
    } else if (!awaiting_) {
        throw_error(ErrorCode::kInvalidArgument, "no pose is waiting for the operator (it has attempts left)");
    }
    decision_ = decision;
    cv_.notify_all();
}

void LiveStation::on_event(const capture::Event& e, std::int64_t subject) {
    {
        std::lock_guard lock(mutex_);
        if (e.kind == capture::EventKind::kState) {
            state_["step"] = e.step;
            state_["pose"] = e.pose;
        }
        if (e.kind == capture::EventKind::kPrompt) state_["attempt"] = e.attempt;
        if (e.kind == capture::EventKind::kQuality) {
            auto& p = state_["poses"][e.pose];
            p["attempts"] = e.attempt;
            p["passed"] = e.passed;
            const auto* verdict = std::get_if<capture::QualityVerdict>(&e.detail);
            p["capture"] = verdict ? verdict->capture : std::int64_t{0};
            p["message"] = e.message;
        }
        if (e.kind == capture::EventKind::kProgress && e.step == "device check") {
            const auto space = e.message.find(' ');
            if (space != std::string::npos) devices_[e.message.substr(0, space)] = e.message;
        }
        // Who places the landmarks in this enrolment (the station's choice at its start), and the last
        // fit that asked for a review.
        if (e.kind == capture::EventKind::kProgress && e.step == "landmarks" && e.pose.empty()) state_["landmarks"] = ui::event_json(e).value("detail", nlohmann::json::object());
        if (e.kind == capture::EventKind::kLandmarkReview) state_["landmark_review"] = ui::event_json(e);
        if (e.kind == capture::EventKind::kError) {
            faults_.push_back(ui::event_json(e));
            if (faults_.size() > 20) faults_.pop_front();
        }
    }
    // An accepted capture (or an operator's decision) is in the catalogue: worth sending.
    if ((e.kind == capture::EventKind::kQuality && e.passed) || e.kind == capture::EventKind::kOperator) fleet_sync_.wake();
    nlohmann::json j = ui::event_json(e);
    // A rejection in words for the person (the kiosk shows these; the message keeps the measures).
    if (e.kind == capture::EventKind::kQuality && !e.passed) {
        nlohmann::json en = nlohmann::json::array(), pt = nlohmann::json::array();
        const auto* verdict = std::get_if<capture::QualityVerdict>(&e.detail);
        for (const auto& c : verdict ? verdict->checks : std::vector<processing::QualityCheck>{}) {
            if (c.passed) continue;
            const auto advice = capture::retake_advice(c.name, c.value, c.limit);
            if (advice.english.empty()) continue;
            en.push_back(advice.english);
            pt.push_back(advice.portuguese);
        }
        j["advice"] = {{"en", en}, {"pt", pt}};
    }
    hub_.publish(j, subject, true);
}

void LiveStation::run_enrolment(std::int64_t subject_id, bool kiosk, std::string operator_name, std::vector<std::string> purposes) {
    const std::uint64_t seed = options_.subject_seed + enrolments_++;
    std::shared_ptr<sim::SimulatedSubject> person;
    try {
        const auto& model = processing::default_face_model();
        sim::SubjectScript script;
        if (options_.sim_still) script.move_rate = script.blink_rate = script.under_act_rate = 0.0;
        person = std::make_shared<sim::SimulatedSubject>(model, seed, script);
        // The same person spoiling an attempt on purpose (the forced retakes of --sim-retake): they
        // blink during the sweep, which the eye check always catches (moving is caught only when
        // it shifts the stable regions past their limit, not on every neutral).
        sim::SubjectScript moving;
        moving.force = sim::Behaviour::kBlinks;
        auto twin = std::make_shared<sim::SimulatedSubject>(model, seed, moving);
        auto last = std::make_shared<std::shared_ptr<sim::SimulatedSubject>>(person);
        auto scans = std::make_shared<std::map<std::string, int>>();
        const std::set<std::string> retakes(options_.sim_retakes.begin(), options_.sim_retakes.end());
        const auto still_source = drivers::make_sim_subject_source(person);
        const auto moving_source = drivers::make_sim_subject_source(twin);
        drivers::SimStationOptions so;
        so.time_scale = options_.time_scale;
        so.source = [=](const drivers::FrameRequest& r) {
            const std::string pose = person->pose();
            const bool spoil = ++(*scans)[pose] == 1 && retakes.count(pose) > 0;
            *last = spoil ? twin : person;
            return spoil ? moving_source(r) : still_source(r);
        };
        so.camera_source = drivers::make_sim_subject_camera_source(person);
        const auto devices = drivers::open_sim_devices(std::move(so));
        preview_.set_subject(person, subject_id);

        capture::EventBus local;
        local.subscribe([person, twin](const capture::Event& e) {
            if (e.kind == capture::EventKind::kPrompt) {
                person->take_pose(e.pose);
                twin->take_pose(e.pose);
            }
        });
        local.subscribe([this, subject_id](const capture::Event& e) { on_event(e, subject_id); });

        storage::CatalogueOptions co;
        // A kiosk-mode enrolment started from the console is recorded under its operator's name.
        co.actor = operator_name == "kiosk" ? "kiosk" : "operator:" + operator_name;
        storage::Catalogue catalogue(options_.data_dir, co);

        capture::StationOptions so2;
        so2.time_scale = options_.time_scale;
        so2.countdown_s = options_.countdown_s;
        so2.operator_name = operator_name;
        so2.mode = kiosk ? storage::SessionMode::kKiosk : storage::SessionMode::kOperator;
        so2.state_path = state_file(options_, subject_id);
        so2.auto_landmarks = capture::parse_auto_landmark_mode(options_.auto_landmarks).value_or(capture::AutoLandmarkMode::kAuto);
        so2.auto_landmarks_min_subjects = options_.auto_landmarks_min_subjects;
        so2.auto_landmarks_model = options_.landmarks_model;
        std::filesystem::remove(so2.state_path);
        write_file_atomically(marker_file(options_, subject_id), std::to_string(::getpid()) + "\n");
        // An abort from the console takes effect once the scan in progress is in (whoever places its
        // landmarks: the model, or the simulated operator).
        auto observer = [this](const std::string&, int, const processing::ScanMesh&) {
            std::lock_guard lock(mutex_);
            if (abort_requested_) throw_error(ErrorCode::kCancelled, "the operator aborted the enrolment");
        };
        // The simulated operator clicks the landmarks on the scan just taken, or corrects an unsure
        // automatic fit (there is no person at the console to click them during a kiosk enrolment;
        // the landmark editor corrects them later).
        auto placer = [this, last](const std::string& pose, int attempt, const processing::ScanMesh& raw) {
            {
                std::lock_guard lock(mutex_);
                if (abort_requested_) throw_error(ErrorCode::kCancelled, "the operator aborted the enrolment");
            }
            const auto history = (*last)->history();
            if (history.empty()) throw_error(ErrorCode::kInternal, "simulated operator: no scan to click on");
            sim::OperatorOptions clicks;
            clicks.click_sigma_mm = 1.0;
            clicks.seed = (*last)->person().seed * 1000003u + std::hash<std::string>{}(pose) + static_cast<std::uint64_t>(attempt);
            capture::PlacedLandmarks placed;
            placed.positions = sim::place_landmarks(raw.mesh, history.back().truth.landmarks, clicks).landmarks;
            placed.source = storage::LandmarkSource::kSimulated;
            placed.author = "simulated operator";
            return placed;
        };
        // A pose out of attempts waits for the console; nobody deciding within operator_wait_s keeps
        // the last attempt (accept anyway), as run_sim_enrolment's simulated operator does.
        auto policy = [this, subject_id](const capture::PoseRecord& record) {
            std::unique_lock lock(mutex_);
            awaiting_ = true;
            decision_.reset();
            nlohmann::json j{{"event", "awaiting_operator"}, {"pose", record.pose}, {"attempt", record.attempts},
                             {"message", record.pose + ": out of attempts; accept anyway, retake, skip or abort"}};
            hub_.publish(j, subject_id, true);
            cv_.wait_for(lock, std::chrono::duration<double>(options_.operator_wait_s), [&] { return decision_.has_value() || abort_requested_; });
            awaiting_ = false;
            const auto d = abort_requested_ ? LiveDecision::kAbort : decision_.value_or(LiveDecision::kAcceptAnyway);
            decision_.reset();
            switch (d) {
                case LiveDecision::kAbort: return capture::OperatorDecision::kAbort;
                case LiveDecision::kSkip: return capture::OperatorDecision::kSkip;
                case LiveDecision::kRetake: return capture::OperatorDecision::kRetake;
                case LiveDecision::kAcceptAnyway: break;
            }
            return capture::OperatorDecision::kAcceptAnyway;
        };
        capture::EnrolmentStation station(catalogue, {devices.scanner.get(), devices.lights.get(), devices.camera.get()}, so2, local, placer, policy);
        station.set_scan_observer(observer);
        station.begin(storage::SubjectId(subject_id), purposes);
        capture::StationSummary summary;
        try {
            summary = station.run();
        } catch (const Error& e) {
            if (e.code() != ErrorCode::kCancelled) throw;
            for (const auto& s : catalogue.records().sessions(storage::SubjectId(subject_id)))
                if (s.state == storage::SessionState::kOpen) catalogue.records().set_session_state(s.id, storage::SessionState::kAborted);
            summary.step = capture::EnrolmentStep::kAborted;
            capture::Event ev{capture::EventKind::kOperator};
            ev.message = "operator aborted the enrolment";
            ev.step = "abort";
            on_event(ev, subject_id);
        }
        std::filesystem::remove(so2.state_path);
        std::filesystem::remove(so2.state_path.string() + ".lock");  // capture/station.h: the station's lock on its state
        std::filesystem::remove(marker_file(options_, subject_id));
        nlohmann::json done{{"event", "enrolment_finished"},
                            {"step", capture::enrolment_step_name(summary.step)},
                            {"captures", summary.captures},
                            {"retakes", summary.retakes},
                            {"rejections", summary.rejection_reasons}};
        {
            std::lock_guard lock(mutex_);
            state_["summary"] = done;
        }
        // The person leaves the camera before the end is told: no frame of theirs follows it.
        preview_.set_subject(nullptr, 0);
        hub_.publish(done, subject_id, true);
        fleet_sync_.wake();
        if (summary.step == capture::EnrolmentStep::kProcessingQueued) kick_processing();
    } catch (const std::exception& ex) {
        std::fprintf(stderr, "facestation serve: enrolment of subject %lld failed: %s\n", static_cast<long long>(subject_id), ex.what());
        // Nothing is left open: the session is closed as aborted (the captures taken are kept) and the
        // state files go; the person starts again.
        try {
            storage::CatalogueOptions co;
            co.actor = operator_name == "kiosk" ? "kiosk" : "operator:" + operator_name;
            storage::Catalogue catalogue(options_.data_dir, co);
            for (const auto& s : catalogue.records().sessions(storage::SubjectId(subject_id)))
                if (s.state == storage::SessionState::kOpen) catalogue.records().set_session_state(s.id, storage::SessionState::kAborted);
        } catch (const std::exception& e2) {
            std::fprintf(stderr, "facestation serve: closing the session of subject %lld: %s\n", static_cast<long long>(subject_id), e2.what());
        }
        std::error_code ec;
        std::filesystem::remove(state_file(options_, subject_id), ec);
        std::filesystem::remove(state_file(options_, subject_id).string() + ".lock", ec);
        std::filesystem::remove(marker_file(options_, subject_id), ec);
        capture::Event ev{capture::EventKind::kError};
        ev.message = ex.what();
        on_event(ev, subject_id);
        preview_.set_subject(nullptr, 0);
        hub_.publish({{"event", "enrolment_finished"}, {"step", "failed"}, {"message", ex.what()}}, subject_id, true);
    }
    preview_.set_subject(nullptr, 0);
    person.reset();
    // An enrolment frees a few hundred MB (scans, meshes, the person's textures) on this thread's and
    // the devices' malloc arenas; give it back to the system now, or a station's resident memory
    // would climb with every person by what glibc keeps cached.
    malloc_trim(0);
    std::lock_guard lock(mutex_);
    running_ = false;
}

void LiveStation::kick_processing() {
    std::lock_guard lock(job_mutex_);
    kicked_ = true;
    job_cv_.notify_all();
}

void LiveStation::processing_loop() {
    for (;;) {
        {
            std::unique_lock lock(job_mutex_);
            job_cv_.wait_for(lock, std::chrono::seconds(5), [&] { return kicked_; });
            kicked_ = false;
        }
        {
            std::lock_guard lock(mutex_);
            if (stopping_) return;
        }
        if (!options_.process) continue;
        try {
            capture::JobRunOptions jo;
            jo.workers = 1;  // the other core serves the station
            jo.events = &processing_events_;
            jo.pipeline.refine = ui::parse_refine_option(options_.refine);  // checked by serve before the start
            const auto outcomes = capture::run_processing_jobs(options_.data_dir, jo);
            if (!outcomes.empty()) fleet_sync_.wake();  // the matrices go to the centre too
        } catch (const std::exception& e) {
            std::fprintf(stderr, "facestation serve: processing: %s\n", e.what());
        }
    }
}

}  // namespace facestation::server
