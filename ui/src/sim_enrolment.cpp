// run_sim_enrolment() and load_eval_inputs() (sim_enrolment.h).
#include "sim_enrolment.h"

#include <atomic>
#include <fstream>
#include <thread>
#include <map>

#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"
#include "facestation/drivers/device_factory.h"
#include "facestation/drivers/frame_source.h"
#include "facestation/processing/face_model.h"
#include "facestation/sim/simulated_operator.h"
#include "facestation/storage/provenance.h"

namespace facestation::ui {

namespace {

// The enrolment a killed run left behind: its state file and the simulated person's seed.
struct PendingEnrolment {
    std::filesystem::path state;
    storage::SubjectId subject;
    std::uint64_t seed = 0;
};

std::optional<PendingEnrolment> pending_enrolment(const std::filesystem::path& data_dir) {
    std::error_code ec;
    for (const auto& entry : std::filesystem::directory_iterator(data_dir, ec)) {
        const std::string name = entry.path().filename().string();
        if (name.rfind("enrolment-", 0) != 0 || entry.path().extension() != ".json" || name.find(".sim.") != std::string::npos) continue;
        std::ifstream in(entry.path().string() + ".sim");
        nlohmann::json sidecar;
        if (!(in >> sidecar)) throw_error(ErrorCode::kCorrupt, entry.path().string() + ".sim: missing or unreadable");
        return PendingEnrolment{entry.path(), storage::SubjectId(sidecar.at("subject").get<std::int64_t>()),
                                sidecar.at("seed").get<std::uint64_t>()};
    }
    return std::nullopt;
}

SimEnrolmentResult finish_sim_enrolment(capture::EnrolmentStation& station, const std::shared_ptr<sim::SimulatedSubject>& subject,
                                        const std::string& pseudonym, const std::filesystem::path& state_path,
                                        const std::filesystem::path& sidecar);

}  // namespace

SimEnrolmentResult run_sim_enrolment(storage::Catalogue& catalogue, const SimEnrolmentOptions& o, capture::EventBus& events) {
    std::optional<PendingEnrolment> pending;
    if (o.resume) {
        pending = pending_enrolment(catalogue.data_dir());
        if (!pending) throw_error(ErrorCode::kNotFound, "no enrolment in progress in " + catalogue.data_dir().string());
    }
    // A required landmarks model that is not there stops the enrolment before anyone is registered.
    if (o.auto_landmarks == capture::AutoLandmarkMode::kOn)
        (void)capture::station_landmark_model(catalogue, o.auto_landmarks, o.auto_landmarks_min_subjects, o.landmarks_model);
    const std::uint64_t seed = pending ? pending->seed : o.subject_seed;
    const auto& model = processing::default_face_model();
    auto subject = std::make_shared<sim::SimulatedSubject>(model, seed, o.script);
    drivers::SimStationOptions so;
    so.time_scale = o.time_scale;
    so.source = drivers::make_sim_subject_source(subject);
    so.camera_source = drivers::make_sim_subject_camera_source(subject);
    const auto devices = drivers::open_sim_devices(std::move(so));

    // The person hears the prompts; everything else goes on to the caller's sinks.
    capture::EventBus local;
    local.subscribe([subject](const capture::Event& e) {
        if (e.kind == capture::EventKind::kPrompt) subject->take_pose(e.pose);
    });
    local.subscribe([&events](const capture::Event& e) { events.emit(e); });

    storage::SubjectId id;
    std::string pseudonym;
    if (pending) {
        id = pending->subject;
        if (const auto known = catalogue.registry().find_subject(id)) pseudonym = known->pseudonym;
    }

    capture::StationOptions options;
    options.time_scale = o.time_scale;
    options.countdown_s = o.countdown_s;
    options.operator_name = "simulated operator";
    if (pending) options.state_path = pending->state;
    if (!o.poses.empty()) options.plan.poses = o.poses;
    if (o.kiosk) options.mode = storage::SessionMode::kKiosk;
    options.auto_landmarks = o.auto_landmarks;
    options.auto_landmarks_min_subjects = o.auto_landmarks_min_subjects;
    options.auto_landmarks_model = o.landmarks_model;
    if (o.landmark_review_below >= 0.0) options.auto_landmark_fit.review_below = o.landmark_review_below;
    std::filesystem::path sidecar = pending ? std::filesystem::path(pending->state.string() + ".sim") : std::filesystem::path();
    std::shared_ptr<std::filesystem::path> truth_dir = std::make_shared<std::filesystem::path>();
    const double sigma = o.click_sigma_mm;
    // Every scan's truth is kept under the catalogue's attempt number as soon as it is taken, before
    // the capture is stored (whoever places its landmarks), so a stored capture always has its truth.
    auto observer = [subject, truth_dir](const std::string& pose, int attempt, const processing::ScanMesh&) {
        const auto history = subject->history();
        if (history.empty()) throw_error(ErrorCode::kInternal, "simulation: no scan taken");
        auto truth = history.back().truth;
        truth.attempt = attempt;
        if (!truth_dir->empty()) sim::write_truth_record(*truth_dir / (pose + "-" + std::to_string(attempt) + ".json"), truth);
    };
    // The simulated operator clicks on the scan just taken (or corrects an unsure automatic fit).
    auto placer = [subject, sigma](const std::string& pose, int attempt, const processing::ScanMesh& raw) {
        const auto history = subject->history();
        if (history.empty()) throw_error(ErrorCode::kInternal, "simulated operator: no scan to click on");
        const auto& truth = history.back().truth;
        sim::OperatorOptions clicks;
        clicks.click_sigma_mm = sigma;
        clicks.seed = subject->person().seed * 1000003u + std::hash<std::string>{}(pose) + static_cast<std::uint64_t>(attempt);
        capture::PlacedLandmarks placed;
        placed.positions = sim::place_landmarks(raw.mesh, truth.landmarks, clicks).landmarks;
        placed.source = storage::LandmarkSource::kSimulated;
        placed.author = "simulated operator";
        return placed;
    };
    // After three spoilt attempts the operator keeps the last one: the figures show what it cost.
    auto policy = [](const capture::PoseRecord&) { return capture::OperatorDecision::kAcceptAnyway; };
    const auto open_truth_dir = [&] {
        *truth_dir = o.truth_dir.empty() ? std::filesystem::path() : o.truth_dir / pseudonym;
        if (!truth_dir->empty()) std::filesystem::create_directories(*truth_dir);
    };
    if (pending) {
        capture::EnrolmentStation station(catalogue, {devices.scanner.get(), devices.lights.get(), devices.camera.get()}, options, local, placer, policy);
        station.set_scan_observer(observer);
        try {
            station.resume();
        } catch (const Error& e) {
            // An enrolment that stopped as it began was never recorded: its files go with it.
            if (e.code() == ErrorCode::kNotFound) std::filesystem::remove(sidecar);
            throw;
        }
        open_truth_dir();
        return finish_sim_enrolment(station, subject, pseudonym, options.state_path, sidecar);
    }
    // A new person: the subject, the sidecar, the consent, the session and the state file in one
    // transaction, so that a crash leaves either all of them or nothing the catalogue acknowledged
    // (a state file of an uncommitted subject, which resume recognises and removes).
    std::optional<capture::EnrolmentStation> station;
    catalogue.write_batch([&] {
        storage::NewSubject ns;
        ns.display_name = "simulated person " + std::to_string(seed);
        id = catalogue.registry().add_subject(ns);
        pseudonym = catalogue.registry().subject(id).pseudonym;
        options.state_path = catalogue.data_dir() / ("enrolment-" + std::to_string(id.value) + ".json");
        sidecar = options.state_path.string() + ".sim";
        // The id is new, so a state file under its name is a leftover of such an uncommitted begin.
        std::filesystem::remove(options.state_path);
        write_file_atomically(sidecar, nlohmann::json{{"subject", id.value}, {"seed", seed}}.dump() + "\n");
        station.emplace(catalogue, capture::StationDevices{devices.scanner.get(), devices.lights.get(), devices.camera.get()}, options, local, placer, policy);
        station->set_scan_observer(observer);
        station->begin(id, {"capture", "research"});
    });
    open_truth_dir();
    return finish_sim_enrolment(*station, subject, pseudonym, options.state_path, sidecar);
}

namespace {
SimEnrolmentResult finish_sim_enrolment(capture::EnrolmentStation& station, const std::shared_ptr<sim::SimulatedSubject>& subject,
                                        const std::string& pseudonym, const std::filesystem::path& state_path,
                                        const std::filesystem::path& sidecar) {
    SimEnrolmentResult result;
    result.summary = station.run();
    result.pseudonym = pseudonym;
    result.scans = subject->history();
    std::filesystem::remove(state_path);
    std::filesystem::remove(sidecar);
    return result;
}
}  // namespace

std::vector<sim::SubjectEvalInput> load_eval_inputs(const std::filesystem::path& data_dir, const std::filesystem::path& truth_dir) {
    storage::CatalogueOptions co;
    co.read_only = true;
    const storage::Catalogue catalogue(data_dir, co);
    std::vector<sim::SubjectEvalInput> out;
    for (const auto& subject : catalogue.registry().subjects()) {
        const auto dir = truth_dir / subject.pseudonym;
        std::error_code ec;
        if (!std::filesystem::is_directory(dir, ec)) continue;
        const auto matrices = catalogue.records().displacements(subject.id);
        if (matrices.empty()) continue;
        auto truth_of = [&](const storage::Capture& c) {
            return sim::read_truth_record(dir / (c.pose + "-" + std::to_string(c.attempt) + ".json"));
        };
        auto latest_landmarks = [&](const storage::Capture& c) {
            const auto sets = catalogue.records().landmarks(c.id);
            if (sets.empty()) throw_error(ErrorCode::kNotFound, "capture " + std::to_string(c.id.value) + " has no landmarks");
            return sets.back().positions;
        };
        auto mesh_of = [&](const storage::Capture& c) {
            const auto m = catalogue.records().mesh(c.id, 4);
            if (!m) throw_error(ErrorCode::kNotFound, "capture " + std::to_string(c.id.value) + " has no corresponded mesh: run processing first");
            return *m;
        };
        sim::SubjectEvalInput in;
        in.subject = subject.pseudonym;
        std::optional<storage::Capture> neutral;
        for (const auto& m : matrices) {
            const storage::MatrixProvenance provenance = storage::decode_provenance(m.provenance_detail);
            if (!provenance.neutral_capture)
                throw_error(ErrorCode::kCorrupt, subject.pseudonym + ": the " + m.pose + " matrix does not name its neutral capture");
            const auto n = catalogue.records().capture(*provenance.neutral_capture);
            if (!neutral) {
                neutral = n;
                in.neutral_truth = truth_of(n);
                in.neutral_corresponded = mesh_of(n).V;
                in.neutral_landmarks = latest_landmarks(n);
            }
            if (!m.capture) continue;
            const auto c = catalogue.records().capture(*m.capture);
            sim::PoseEvalInput p;
            p.pose = m.pose;
            p.truth = truth_of(c);
            p.corresponded = mesh_of(c).V;
            p.displacement = m.D.cast<double>();
            if (!provenance.expression_to_neutral)
                throw_error(ErrorCode::kCorrupt, subject.pseudonym + ": the " + m.pose + " matrix has no alignment in its provenance");
            p.alignment.matrix() = *provenance.expression_to_neutral;
            p.landmarks = latest_landmarks(c);
            in.poses.push_back(std::move(p));
        }
        // Whole-face ICP, the comparison for the stable-region mask, against the neutral's raw scan; the
        // same robust ICP on every vertex, so that the masks are what differs. Two threads: it is the
        // slow part of an evaluation.
        const processing::ScanMesh neutral_raw = processing::mesh_from_range_image(capture::capture_range_image(catalogue, *neutral));
        processing::PoseAlignmentOptions whole;
        whole.mask = processing::AlignmentMask::kWholeFace;
        whole.method = processing::IcpMethod::kRobust;
        std::atomic<std::size_t> next{0};
        auto work = [&] {
            for (std::size_t k; (k = next++) < in.poses.size();)
                in.poses[k].whole_face_alignment =
                    processing::align_pose_to_neutral(in.poses[k].corresponded, in.neutral_corresponded, neutral_raw.mesh, whole)
                        .expression_to_neutral;
        };
        std::thread helper(work);
        work();
        helper.join();
        out.push_back(std::move(in));
    }
    return out;
}

}  // namespace facestation::ui
