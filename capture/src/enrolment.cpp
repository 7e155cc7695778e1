// The enrolment state machine, its prompts and its persistence.
#include "facestation/capture/enrolment.h"

#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <nlohmann/json.hpp>

#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"
#include "facestation/core/file_read.h"

namespace facestation::capture {

namespace {

const std::map<std::string, Prompt>& prompts() {
    static const std::map<std::string, Prompt> table = [] {
        std::map<std::string, Prompt> t;
        auto add = [&t](Pose p, const char* en, const char* pt) {
            const std::string pose(pose_name(p));
            t[pose] = Prompt{pose, en, pt, "pose/" + pose};
        };
        add(Pose::kNeutral, "Relax your face and look straight at the scanner.", "Relaxe o rosto e olhe diretamente para o scanner.");
        add(Pose::kJoy, "Smile broadly, as if you just heard good news.", "Sorria abertamente, como se tivesse acabado de receber uma boa notícia.");
        add(Pose::kSadness, "Look sad: lower the corners of your mouth and raise the inner ends of your brows.",
            "Faça uma expressão triste: abaixe os cantos da boca e levante o início das sobrancelhas.");
        add(Pose::kFear, "Look afraid: raise your brows, open your eyes wide and stretch your lips.",
            "Faça uma expressão de medo: levante as sobrancelhas, arregale os olhos e estique os lábios.");
        add(Pose::kAnger, "Look angry: lower and draw your brows together and press your lips.",
            "Faça uma expressão de raiva: abaixe e junte as sobrancelhas e aperte os lábios.");
        add(Pose::kSurprise, "Look surprised: raise your brows and let your jaw drop.",
            "Faça uma expressão de surpresa: levante as sobrancelhas e deixe o queixo cair.");
        add(Pose::kDisgust, "Look disgusted: wrinkle your nose and raise your upper lip.",
            "Faça uma expressão de nojo: franza o nariz e levante o lábio superior.");
        add(Pose::kEyesClosed, "Close your eyes gently and keep still.", "Feche os olhos suavemente e fique parado.");
        return t;
    }();
    return table;
}

std::string_view status_name(PoseStatus s) {
    switch (s) {
        case PoseStatus::kPending: return "pending";
        case PoseStatus::kAccepted: return "accepted";
        case PoseStatus::kSkipped: return "skipped";
    }
    return "pending";
}

}  // namespace

std::string_view enrolment_step_name(EnrolmentStep step) {
    switch (step) {
        case EnrolmentStep::kConsent: return "consent";
        case EnrolmentStep::kDeviceCheck: return "device_check";
        case EnrolmentStep::kPose: return "pose";
        case EnrolmentStep::kLandmarkReview: return "landmark_review";
        case EnrolmentStep::kProcessingQueued: return "processing_queued";
        case EnrolmentStep::kAborted: return "aborted";
    }
    return "aborted";
}

Prompt prompt_for(const std::string& pose) {
    const auto it = prompts().find(pose);
    if (it == prompts().end()) throw_error(ErrorCode::kInvalidArgument, "unknown pose \"" + pose + "\"");
    return it->second;
}

Prompt landmark_review_prompt(const std::string& pose) {
    return Prompt{pose, "Please stay seated for a moment: the operator is checking your scan.",
                  "Por favor, permaneça sentado por um momento: o operador está conferindo o seu escaneamento.", "review/landmarks"};
}

RetakeAdvice retake_advice(const std::string& check, double value, double limit) {
    if (check == "in_view") {
        if (limit == 0.0) return {"please centre your head in the guide", "centralize a cabeça no guia"};
        if (value < limit) return {"please move back a little", "afaste-se um pouco"};
        return {"please move a little closer", "aproxime-se um pouco"};
    }
    if (check == "coverage")
        return {"we could not see enough of your face: please move your hair away from it, and take off your glasses if you wear them",
                "não conseguimos ver o suficiente do seu rosto: afaste o cabelo do rosto e tire os óculos, se estiver usando"};
    if (check == "holes")
        return {"part of your face was hidden: please keep your hair and hands away from it",
                "parte do seu rosto ficou escondida: mantenha o cabelo e as mãos longe do rosto"};
    if (check == "stillness") return {"please hold still during the scan", "fique parado durante o escaneamento"};
    if (check == "expression_change") return {"please make the expression more strongly", "faça a expressão com mais intensidade"};
    if (check == "eyes_closed") return {"please keep your eyes closed", "mantenha os olhos fechados"};
    if (check == "eyes_open") return {"please keep your eyes open during the scan", "mantenha os olhos abertos durante o escaneamento"};
    return {};
}

Enrolment::Enrolment(EnrolmentPlan plan) : plan_(std::move(plan)) {
    if (plan_.poses.empty()) throw_error(ErrorCode::kInvalidArgument, "enrolment plan: no poses");
    if (plan_.max_attempts < 1) throw_error(ErrorCode::kInvalidArgument, "enrolment plan: max_attempts must be at least 1");
    std::set<std::string> seen;
    for (const auto& pose : plan_.poses) {
        prompt_for(pose);  // throws for an unknown pose
        if (!seen.insert(pose).second) throw_error(ErrorCode::kInvalidArgument, "enrolment plan: pose \"" + pose + "\" appears twice");
        poses_.push_back(PoseRecord{pose, PoseStatus::kPending, 0, {}, {}, false, 0, 0, false, {}});
    }
}

void Enrolment::require(EnrolmentStep expected, const char* action) const {
    if (step_ == expected) return;
    if (expected == EnrolmentStep::kPose && step_ == EnrolmentStep::kConsent)
        throw_error(ErrorCode::kInvalidArgument, std::string(action) + ": no capture before consent");
    throw_error(ErrorCode::kInvalidArgument, std::string(action) + ": the enrolment is at " + std::string(enrolment_step_name(step_)) +
                                                 ", not " + std::string(enrolment_step_name(expected)));
}

void Enrolment::record_consent(const std::vector<std::string>& purposes, const std::string& operator_name) {
    require(EnrolmentStep::kConsent, "consent");
    if (purposes.empty()) throw_error(ErrorCode::kInvalidArgument, "consent: at least one purpose must be consented to");
    purposes_ = purposes;
    operator_ = operator_name;
    step_ = EnrolmentStep::kDeviceCheck;
}

void Enrolment::devices_ready() {
    require(EnrolmentStep::kDeviceCheck, "device check");
    step_ = EnrolmentStep::kPose;
    advance();
}

void Enrolment::advance() {
    for (std::size_t i = 0; i < poses_.size(); ++i)
        if (poses_[i].status == PoseStatus::kPending) {
            current_ = static_cast<int>(i);
            step_ = EnrolmentStep::kPose;
            return;
        }
    current_ = -1;
    step_ = EnrolmentStep::kProcessingQueued;
}

const PoseRecord& Enrolment::current() const {
    if (step_ != EnrolmentStep::kLandmarkReview) require(EnrolmentStep::kPose, "current pose");
    return poses_[static_cast<std::size_t>(current_)];
}

bool Enrolment::awaiting_operator() const {
    if (step_ != EnrolmentStep::kPose) return false;
    const PoseRecord& p = poses_[static_cast<std::size_t>(current_)];
    return p.attempts >= plan_.max_attempts + p.extra_attempts;
}

void Enrolment::capture_assessed(bool passed, const std::string& reasons, const std::string& capture_id) {
    require(EnrolmentStep::kPose, "capture");
    if (awaiting_operator())
        throw_error(ErrorCode::kInvalidArgument, "capture: " + current().pose + " used all " + std::to_string(plan_.max_attempts) +
                                                     " attempts; the operator must accept, skip, redo or abort");
    PoseRecord& p = poses_[static_cast<std::size_t>(current_)];
    ++p.attempts;
    if (passed) {
        p.status = PoseStatus::kAccepted;
        p.capture_id = capture_id;
        advance();
    } else {
        p.rejections.push_back(reasons.empty() ? std::string("rejected") : reasons);
        p.capture_id = capture_id;  // the latest rejected capture, for accept_anyway
    }
}

void Enrolment::landmarks_need_review(const std::string& reasons) {
    require(EnrolmentStep::kPose, "landmark review");
    if (awaiting_operator())
        throw_error(ErrorCode::kInvalidArgument, "landmark review: " + current().pose + " used all its attempts; the operator decides first");
    PoseRecord& p = poses_[static_cast<std::size_t>(current_)];
    p.review_reasons = reasons.empty() ? std::string("low confidence") : reasons;
    step_ = EnrolmentStep::kLandmarkReview;
}

void Enrolment::landmarks_reviewed() {
    require(EnrolmentStep::kLandmarkReview, "landmarks reviewed");
    PoseRecord& p = poses_[static_cast<std::size_t>(current_)];
    ++p.landmark_reviews;
    p.review_pending = false;
    step_ = EnrolmentStep::kPose;
}

void Enrolment::review_deferred() {
    require(EnrolmentStep::kLandmarkReview, "review deferred");
    poses_[static_cast<std::size_t>(current_)].review_pending = true;
    step_ = EnrolmentStep::kPose;
}

void Enrolment::accept_anyway(const std::string& capture_id) {
    require(EnrolmentStep::kPose, "accept anyway");
    PoseRecord& p = poses_[static_cast<std::size_t>(current_)];
    if (p.rejections.empty()) throw_error(ErrorCode::kInvalidArgument, "accept anyway: " + p.pose + " has no rejected capture");
    p.status = PoseStatus::kAccepted;
    p.accepted_by_operator = true;
    if (!capture_id.empty()) p.capture_id = capture_id;
    advance();
}

void Enrolment::retake() {
    require(EnrolmentStep::kPose, "retake");
    if (!awaiting_operator())
        throw_error(ErrorCode::kInvalidArgument, "retake: " + current().pose + " still has attempts left");
    ++poses_[static_cast<std::size_t>(current_)].extra_attempts;
}

void Enrolment::skip() {
    require(EnrolmentStep::kPose, "skip");
    poses_[static_cast<std::size_t>(current_)].status = PoseStatus::kSkipped;
    advance();
}

void Enrolment::redo(const std::string& pose) {
    if (step_ != EnrolmentStep::kPose && step_ != EnrolmentStep::kProcessingQueued)
        throw_error(ErrorCode::kInvalidArgument, "redo: the enrolment is at " + std::string(enrolment_step_name(step_)));
    for (std::size_t i = 0; i < poses_.size(); ++i)
        if (poses_[i].pose == pose) {
            poses_[i] = PoseRecord{pose, PoseStatus::kPending, 0, {}, {}, false, 0, 0, false, {}};
            current_ = static_cast<int>(i);
            step_ = EnrolmentStep::kPose;
            return;
        }
    throw_error(ErrorCode::kInvalidArgument, "redo: pose \"" + pose + "\" is not in the plan");
}

void Enrolment::abort() {
    if (step_ == EnrolmentStep::kProcessingQueued) throw_error(ErrorCode::kInvalidArgument, "abort: the enrolment is complete");
    step_ = EnrolmentStep::kAborted;
    current_ = -1;
}

// The JSON form of the state (a friend of Enrolment: it reads and restores the private fields).
struct EnrolmentJson {
    static nlohmann::json write(const Enrolment& e);
    static Enrolment read(const nlohmann::json& j);
};

nlohmann::json EnrolmentJson::write(const Enrolment& e) {
    nlohmann::json poses = nlohmann::json::array();
    for (const auto& p : e.poses_)
        poses.push_back({{"pose", p.pose}, {"status", status_name(p.status)}, {"attempts", p.attempts}, {"rejections", p.rejections},
                         {"capture_id", p.capture_id}, {"accepted_by_operator", p.accepted_by_operator},
                         {"extra_attempts", p.extra_attempts}, {"landmark_reviews", p.landmark_reviews},
                         {"review_pending", p.review_pending}, {"review_reasons", p.review_reasons}});
    return {{"format", "facestation-enrolment"}, {"version", 1}, {"step", enrolment_step_name(e.step_)}, {"current", e.current_},
            {"max_attempts", e.plan_.max_attempts}, {"purposes", e.purposes_}, {"operator", e.operator_}, {"poses", poses}};
}

Enrolment EnrolmentJson::read(const nlohmann::json& j) {
    try {
        if (j.at("format") != "facestation-enrolment" || j.at("version") != 1)
            throw_error(ErrorCode::kCorrupt, "enrolment state: unknown format or version");
        EnrolmentPlan plan;
        plan.poses.clear();
        for (const auto& p : j.at("poses")) plan.poses.push_back(p.at("pose").get<std::string>());
        plan.max_attempts = j.at("max_attempts").get<int>();
        Enrolment e(plan);
        const std::string step = j.at("step").get<std::string>();
        bool known = false;
        for (const auto s : {EnrolmentStep::kConsent, EnrolmentStep::kDeviceCheck, EnrolmentStep::kPose, EnrolmentStep::kLandmarkReview,
                             EnrolmentStep::kProcessingQueued, EnrolmentStep::kAborted})
            if (enrolment_step_name(s) == step) {
                e.step_ = s;
                known = true;
            }
        if (!known) throw_error(ErrorCode::kCorrupt, "enrolment state: unknown step \"" + step + "\"");
        e.current_ = j.at("current").get<int>();
        e.purposes_ = j.at("purposes").get<std::vector<std::string>>();
        e.operator_ = j.at("operator").get<std::string>();
        std::size_t i = 0;
        for (const auto& p : j.at("poses")) {
            PoseRecord& r = e.poses_[i++];
            const std::string status = p.at("status").get<std::string>();
            r.status = status == "accepted" ? PoseStatus::kAccepted : status == "skipped" ? PoseStatus::kSkipped : PoseStatus::kPending;
            r.attempts = p.at("attempts").get<int>();
            r.rejections = p.at("rejections").get<std::vector<std::string>>();
            r.capture_id = p.at("capture_id").get<std::string>();
            r.accepted_by_operator = p.at("accepted_by_operator").get<bool>();
            r.extra_attempts = p.value("extra_attempts", 0);  // absent in states saved before retake existed
            r.landmark_reviews = p.value("landmark_reviews", 0);  // absent before automatic landmarks
            r.review_pending = p.value("review_pending", false);
            r.review_reasons = p.value("review_reasons", std::string());
        }
        // A crash while the landmarks waited for review: that scan was never stored, so the pose is
        // taken again (the person is still there, or the enrolment is resumed with them).
        if (e.step_ == EnrolmentStep::kLandmarkReview) e.step_ = EnrolmentStep::kPose;
        if (e.step_ == EnrolmentStep::kPose && (e.current_ < 0 || e.current_ >= static_cast<int>(e.poses_.size())))
            throw_error(ErrorCode::kCorrupt, "enrolment state: current pose out of range");
        if (e.step_ == EnrolmentStep::kPose) e.advance();  // resume at the first pose not yet accepted
        return e;
    } catch (const Error&) {
        throw;
    } catch (const std::exception& ex) {
        throw_error(ErrorCode::kCorrupt, std::string("enrolment state: ") + ex.what());
    }
}

std::string Enrolment::to_json(int indent) const { return EnrolmentJson::write(*this).dump(indent); }

Enrolment Enrolment::from_json(const std::string& state) {
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(state);
    } catch (const std::exception& ex) {
        throw_error(ErrorCode::kCorrupt, std::string("enrolment state: ") + ex.what());
    }
    return EnrolmentJson::read(j);
}

void Enrolment::save(const std::filesystem::path& path) const { write_file_atomically(path, to_json(1) + "\n"); }

Enrolment Enrolment::load(const std::filesystem::path& path) {
    const std::string state = read_whole_file(path, path.string() + ": no enrolment state");
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(state);
    } catch (const std::exception& ex) {
        throw_error(ErrorCode::kCorrupt, path.string() + ": " + ex.what());
    }
    return EnrolmentJson::read(j);
}

}  // namespace facestation::capture
