// The enrolment state machine: consent gate, retakes, operator overrides, abort, and resume after the
// station is killed (SIGKILL) at random moments with nothing accepted lost or redone.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <map>
#include <random>

#include "facestation/capture/enrolment.h"
#include "facestation/core/error.h"

using namespace facestation;
using namespace facestation::capture;

namespace {
ErrorCode code_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.code();
    }
    return ErrorCode::kInternal;
}
Enrolment started() {
    Enrolment e;
    e.record_consent({"research"}, "operator-1");
    e.devices_ready();
    return e;
}
}  // namespace

TEST(Enrolment, NothingIsCapturedBeforeConsent) {
    Enrolment e;
    EXPECT_EQ(e.step(), EnrolmentStep::kConsent);
    try {
        e.capture_assessed(true, "", "c1");
        FAIL();
    } catch (const Error& err) {
        EXPECT_NE(std::string(err.what()).find("no capture before consent"), std::string::npos) << err.what();
    }
    EXPECT_EQ(code_of([&] { e.devices_ready(); }), ErrorCode::kInvalidArgument);
    EXPECT_EQ(code_of([&] { e.record_consent({}, "op"); }), ErrorCode::kInvalidArgument);
    e.record_consent({"research", "animation"}, "op");
    EXPECT_EQ(e.step(), EnrolmentStep::kDeviceCheck);
    EXPECT_EQ(code_of([&] { e.capture_assessed(true, "", "c1"); }), ErrorCode::kInvalidArgument);
}

TEST(Enrolment, WalksThePlanWithPromptsInBothLanguages) {
    Enrolment e = started();
    int n = 0;
    while (e.step() == EnrolmentStep::kPose) {
        const Prompt p = e.prompt();
        EXPECT_FALSE(p.english.empty());
        EXPECT_FALSE(p.portuguese.empty());
        EXPECT_EQ(p.example_image, "pose/" + p.pose);
        e.capture_assessed(true, "", "c" + std::to_string(n++));
    }
    EXPECT_EQ(n, 8);
    EXPECT_EQ(e.step(), EnrolmentStep::kProcessingQueued);
    for (const auto& p : e.poses()) EXPECT_EQ(p.status, PoseStatus::kAccepted);
}

TEST(Enrolment, RetakesUntilTheLimitThenTheOperatorDecides) {
    EnrolmentPlan plan;
    plan.poses = {"neutral", "joy"};
    plan.max_attempts = 2;
    Enrolment e(plan);
    e.record_consent({"research"}, "op");
    e.devices_ready();
    e.capture_assessed(false, "hold still", "c1");
    EXPECT_EQ(e.current().pose, "neutral");
    EXPECT_FALSE(e.awaiting_operator());
    e.capture_assessed(false, "a hole at nose_tip", "c2");
    EXPECT_TRUE(e.awaiting_operator());
    EXPECT_EQ(code_of([&] { e.capture_assessed(true, "", "c3"); }), ErrorCode::kInvalidArgument);
    EXPECT_EQ(e.current().rejections, (std::vector<std::string>{"hold still", "a hole at nose_tip"}));
    e.accept_anyway("");
    EXPECT_TRUE(e.poses()[0].accepted_by_operator);
    EXPECT_EQ(e.poses()[0].capture_id, "c2");
    EXPECT_EQ(e.current().pose, "joy");
    EXPECT_EQ(code_of([&] { e.accept_anyway("c9"); }), ErrorCode::kInvalidArgument);  // nothing rejected yet
    e.skip();
    EXPECT_EQ(e.poses()[1].status, PoseStatus::kSkipped);
    EXPECT_EQ(e.step(), EnrolmentStep::kProcessingQueued);
}

TEST(Enrolment, TheOperatorCanGrantAnotherAttemptOnceThePoseIsOutOfThem) {
    EnrolmentPlan plan;
    plan.poses = {"neutral", "joy"};
    plan.max_attempts = 1;
    Enrolment e(plan);
    e.record_consent({"research"}, "op");
    e.devices_ready();
    EXPECT_EQ(code_of([&] { e.retake(); }), ErrorCode::kInvalidArgument);  // attempts left: nothing to grant
    e.capture_assessed(false, "eyes closed", "c1");
    ASSERT_TRUE(e.awaiting_operator());
    e.retake();
    EXPECT_FALSE(e.awaiting_operator());
    EXPECT_EQ(e.current().pose, "neutral");
    // The granted attempt survives a restart (the state file) like everything else.
    const Enrolment resumed = Enrolment::from_json(e.to_json());
    EXPECT_FALSE(resumed.awaiting_operator());
    e.capture_assessed(false, "eyes closed", "c2");
    EXPECT_TRUE(e.awaiting_operator());  // one attempt granted, one used
    e.retake();
    e.capture_assessed(true, "", "c3");
    EXPECT_EQ(e.poses()[0].attempts, 3);
    EXPECT_EQ(e.poses()[0].rejections.size(), 2u);  // the rejected attempts stay on record
    EXPECT_FALSE(e.poses()[0].accepted_by_operator);
    EXPECT_EQ(e.current().pose, "joy");
}

TEST(Enrolment, RedoAndAbort) {
    Enrolment e = started();
    e.capture_assessed(true, "", "n1");
    e.capture_assessed(true, "", "j1");
    e.redo("neutral");
    EXPECT_EQ(e.current().pose, "neutral");
    EXPECT_EQ(e.poses()[1].capture_id, "j1");  // other accepted poses stay
    e.capture_assessed(true, "", "n2");
    EXPECT_EQ(e.current().pose, "sadness");  // back to the first pending pose
    EXPECT_EQ(code_of([&] { e.redo("smirk"); }), ErrorCode::kInvalidArgument);
    e.abort();
    EXPECT_EQ(e.step(), EnrolmentStep::kAborted);
    EXPECT_EQ(e.poses()[0].capture_id, "n2");
    EXPECT_EQ(code_of([&] { e.capture_assessed(true, "", "x"); }), ErrorCode::kInvalidArgument);
}

TEST(Enrolment, LandmarksNeedReviewHoldsThePoseUntilReviewedOrDeferred) {
    Enrolment e = started();
    EXPECT_EQ(code_of([&] { e.landmarks_reviewed(); }), ErrorCode::kInvalidArgument);  // nothing to review
    e.landmarks_need_review("left cheek missing");
    EXPECT_EQ(e.step(), EnrolmentStep::kLandmarkReview);
    EXPECT_EQ(enrolment_step_name(e.step()), "landmark_review");
    EXPECT_TRUE(e.awaiting_landmark_review());
    EXPECT_EQ(e.current().pose, "neutral");
    EXPECT_EQ(e.current().review_reasons, "left cheek missing");
    EXPECT_EQ(code_of([&] { e.capture_assessed(true, "", "1"); }), ErrorCode::kInvalidArgument);  // not before the review
    // A crash while waiting: the scan was never stored, so the pose is taken again.
    const Enrolment resumed = Enrolment::from_json(e.to_json());
    EXPECT_EQ(resumed.step(), EnrolmentStep::kPose);
    EXPECT_EQ(resumed.current().pose, "neutral");
    EXPECT_EQ(resumed.current().attempts, 0);
    e.landmarks_reviewed();
    EXPECT_EQ(e.step(), EnrolmentStep::kPose);
    EXPECT_EQ(e.current().landmark_reviews, 1);
    e.capture_assessed(true, "", "1");
    EXPECT_EQ(e.current().pose, "joy");
    // At a kiosk: deferred, the pose goes on and says a review is pending; the state keeps it.
    e.landmarks_need_review("");
    e.review_deferred();
    EXPECT_EQ(e.step(), EnrolmentStep::kPose);
    EXPECT_TRUE(e.current().review_pending);
    e.capture_assessed(true, "", "2");
    const Enrolment again = Enrolment::from_json(e.to_json());
    EXPECT_TRUE(again.poses()[1].review_pending);
    EXPECT_EQ(again.poses()[0].landmark_reviews, 1);
    EXPECT_EQ(prompt_for("neutral").pose, landmark_review_prompt("neutral").pose);
    EXPECT_NE(landmark_review_prompt("joy").portuguese, landmark_review_prompt("joy").english);
}

TEST(Enrolment, RejectsBadPlansAndStates) {
    EnrolmentPlan dup;
    dup.poses = {"joy", "joy"};
    EXPECT_EQ(code_of([&] { Enrolment{dup}; }), ErrorCode::kInvalidArgument);
    EnrolmentPlan unknown;
    unknown.poses = {"smirk"};
    EXPECT_EQ(code_of([&] { Enrolment{unknown}; }), ErrorCode::kInvalidArgument);
    EXPECT_EQ(code_of([&] { Enrolment::from_json(R"({"format": "x"})"); }), ErrorCode::kCorrupt);
    EXPECT_EQ(code_of([&] { Enrolment::load("/nonexistent/state.json"); }), ErrorCode::kNotFound);
}

TEST(Enrolment, RoundTripsThroughJson) {
    Enrolment e = started();
    e.capture_assessed(true, "", "n1");
    e.capture_assessed(false, "barely changed", "j1");
    const Enrolment back = Enrolment::from_json(e.to_json());
    EXPECT_EQ(back.to_json(), e.to_json());
    EXPECT_EQ(back.current().pose, "joy");
    EXPECT_EQ(back.current().attempts, 1);
}

TEST(Enrolment, ResumesAfterSigkillWithNothingAcceptedLostOrRedone) {
    const auto dir = std::filesystem::temp_directory_path() / ("fs_enrol_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    std::mt19937 rng(7);
    for (int trial = 0; trial < 30; ++trial) {
        const auto path = dir / "state.json";
        std::filesystem::remove(path);
        int pipe_fd[2];
        ASSERT_EQ(::pipe(pipe_fd), 0);
        const pid_t child = ::fork();
        ASSERT_GE(child, 0);
        if (child == 0) {
            // The station: every step is saved before it is acknowledged (written to the pipe).
            ::close(pipe_fd[0]);
            Enrolment e;
            e.save(path);
            e.record_consent({"research"}, "op");
            e.save(path);
            e.devices_ready();
            e.save(path);
            int n = 0;
            while (e.step() == EnrolmentStep::kPose) {
                const std::string pose = e.current().pose, id = pose + "-" + std::to_string(n++);
                const bool pass = n % 3 != 0;  // every third attempt is rejected
                e.capture_assessed(pass, pass ? "" : "hold still", id);
                e.save(path);
                if (pass) {
                    const std::string ack = pose + " " + id + "\n";
                    if (::write(pipe_fd[1], ack.data(), ack.size()) < 0) _exit(2);
                }
                ::usleep(200);
            }
            _exit(0);
        }
        ::close(pipe_fd[1]);
        ::usleep(std::uniform_int_distribution<int>(0, 30000)(rng));
        ::kill(child, SIGKILL);
        int status = 0;
        ::waitpid(child, &status, 0);
        std::map<std::string, std::string> acknowledged;
        char buf[4096];
        std::string text;
        ssize_t got;
        while ((got = ::read(pipe_fd[0], buf, sizeof buf)) > 0) text.append(buf, static_cast<std::size_t>(got));
        ::close(pipe_fd[0]);
        std::istringstream lines(text);
        std::string pose, id;
        while (lines >> pose >> id) acknowledged[pose] = id;
        if (!std::filesystem::exists(path)) {
            EXPECT_TRUE(acknowledged.empty());
            continue;
        }
        Enrolment resumed = Enrolment::load(path);  // never a partial file: always loads
        for (const auto& [p, capture_id] : acknowledged) {
            bool found = false;
            for (const auto& r : resumed.poses())
                if (r.pose == p) {
                    found = true;
                    EXPECT_EQ(r.status, PoseStatus::kAccepted) << p << " acknowledged but not accepted after the kill";
                    EXPECT_EQ(r.capture_id, capture_id);
                }
            EXPECT_TRUE(found);
        }
        // Resume: the next pose is the first not yet accepted, and accepted ones are never redone.
        if (resumed.step() == EnrolmentStep::kPose) {
            for (std::size_t i = 0; i < resumed.poses().size() && resumed.poses()[i].pose != resumed.current().pose; ++i)
                EXPECT_NE(resumed.poses()[i].status, PoseStatus::kPending);
            EXPECT_NE(resumed.current().status, PoseStatus::kAccepted);
        }
    }
    std::filesystem::remove_all(dir);
}
