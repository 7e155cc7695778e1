// The enrolment of one person as an explicit, serialisable state machine: consent,
// device check, then for each pose of the plan a prompt, a capture, its quality verdict, and accept or
// retake; then processing is queued. Operators may accept a rejected capture anyway, skip a pose, redo an
// accepted one, or abort. The machine holds no devices: the station drives it and persists it (to_json)
// after every step, so that after a crash it resumes at the first pose not yet accepted and never redoes
// an accepted capture. When the station places the landmarks automatically and the fit is unsure, the
// pose waits at "landmarks need review" until the operator has corrected them (or, at a kiosk, the
// review is left for later and the pose goes on).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "facestation/core/pose.h"

namespace facestation::capture {

// kLandmarkReview ("landmark_review"): the scan just taken holds automatic landmarks that need an
// operator; the capture is stored once they are reviewed, then the pose goes on as from kPose.
enum class EnrolmentStep { kConsent, kDeviceCheck, kPose, kLandmarkReview, kProcessingQueued, kAborted };

std::string_view enrolment_step_name(EnrolmentStep step);

struct EnrolmentPlan {
    // Pose names, as stored and prompted (an unknown one is rejected); by default every pose in enrolment order.
    std::vector<std::string> poses = [] {
        std::vector<std::string> names;
        for (const Pose p : kEnrolmentPoses) names.emplace_back(pose_name(p));
        return names;
    }();
    int max_attempts = 3;  // per pose; after the last rejected attempt the operator decides
};

enum class PoseStatus { kPending, kAccepted, kSkipped };

struct PoseRecord {
    std::string pose;
    PoseStatus status = PoseStatus::kPending;
    int attempts = 0;
    std::vector<std::string> rejections;  // the reasons of each rejected attempt, in order
    std::string capture_id;               // the accepted capture (catalogue id), empty otherwise
    bool accepted_by_operator = false;    // accepted although the checks rejected it
    int extra_attempts = 0;               // granted by the operator beyond the plan's max_attempts
    int landmark_reviews = 0;             // attempts whose automatic landmarks an operator reviewed
    bool review_pending = false;          // a capture of this pose keeps automatic landmarks still to be reviewed (kiosk)
    std::string review_reasons = {};      // why the latest fit asked for a review
};

// What the person is asked to do, in the station's two languages.
struct Prompt {
    std::string pose;
    std::string english;
    std::string portuguese;
    std::string example_image;  // key of the example picture the screen shows ("pose/joy")
};

// The prompt for a pose of the plan. Throws Error(kInvalidArgument) for an unknown pose name.
Prompt prompt_for(const std::string& pose);
// What the person hears while the operator reviews the landmarks of the scan just taken (pose: the one scanned).
Prompt landmark_review_prompt(const std::string& pose);
// What the person is told when a quality check (processing/capture_quality.h: its name, measured value
// and limit) rejects an attempt: plain words for people, English and Brazilian Portuguese; the measured
// values stay in the check's technical reason, for the console and the events. Empty for a check
// that passed or an unknown name.
struct RetakeAdvice {
    std::string english, portuguese;
};
RetakeAdvice retake_advice(const std::string& check, double value, double limit);

class Enrolment {
public:
    // Throws Error(kInvalidArgument) for an empty plan, a duplicated or unknown pose, or max_attempts < 1.
    explicit Enrolment(EnrolmentPlan plan = {});

    EnrolmentStep step() const { return step_; }
    const std::vector<PoseRecord>& poses() const { return poses_; }
    const EnrolmentPlan& plan() const { return plan_; }

    // Consent: nothing is captured before it. Throws Error(kInvalidArgument) unless at kConsent or
    // when `purposes` is empty.
    void record_consent(const std::vector<std::string>& purposes, const std::string& operator_name);
    const std::vector<std::string>& consented_purposes() const { return purposes_; }

    // The device check passed (scanner, lamps, camera present, lamps warm).
    void devices_ready();

    // At kPose or kLandmarkReview: the pose being captured and its prompt.
    const PoseRecord& current() const;
    Prompt prompt() const { return prompt_for(current().pose); }

    // The verdict of one capture of the current pose. Accepted: the pose is done, the next pending
    // one becomes current (or processing is queued). Rejected: a retake, unless that was the last
    // attempt, in which case the operator must decide (awaiting_operator()).
    void capture_assessed(bool passed, const std::string& reasons, const std::string& capture_id);
    bool awaiting_operator() const;

    // Automatic landmarks. landmarks_need_review: at kPose (not awaiting the operator), the fit of the
    // scan just taken is unsure: the pose waits at kLandmarkReview. landmarks_reviewed: the operator
    // has corrected them (back to kPose; the capture is assessed next). review_deferred: nobody can
    // review now (a kiosk): back to kPose with the pose marked review_pending. Throws
    // Error(kInvalidArgument) at any other step.
    void landmarks_need_review(const std::string& reasons);
    void landmarks_reviewed();
    void review_deferred();
    bool awaiting_landmark_review() const { return step_ == EnrolmentStep::kLandmarkReview; }

    // Operator overrides. accept_anyway: the last rejected capture of the current pose is accepted
    // (needs a rejected attempt). retake: one more attempt at the current pose once it has used all
    // its attempts (the rejected ones stay on record). skip: the current pose is left out. redo: an
    // accepted or skipped pose becomes pending again and current. abort: the session ends; nothing
    // accepted is lost.
    void accept_anyway(const std::string& capture_id);
    void retake();
    void skip();
    void redo(const std::string& pose);
    void abort();

    // Serialisation: everything needed to resume, as JSON text (indent: spaces per level; -1: one
    // line). from_json throws Error(kCorrupt) for text that is not JSON or not an enrolment state.
    std::string to_json(int indent = -1) const;
    static Enrolment from_json(const std::string& state);

    // Persistence as an atomically written JSON file (temp + fsync + rename): a crash leaves the last
    // complete state. load throws Error(kNotFound) or Error(kCorrupt).
    void save(const std::filesystem::path& path) const;
    static Enrolment load(const std::filesystem::path& path);

private:
    friend struct EnrolmentJson;  // the JSON form (enrolment.cpp)
    void require(EnrolmentStep expected, const char* action) const;
    void advance();  // to the first pending pose, or processing queued when none is left

    EnrolmentPlan plan_;
    EnrolmentStep step_ = EnrolmentStep::kConsent;
    std::vector<PoseRecord> poses_;
    int current_ = -1;
    std::vector<std::string> purposes_;
    std::string operator_;
};

}  // namespace facestation::capture
