// The web server's building blocks without HTTP: operator accounts (Argon2id, the file's mode, no
// plain text), the login limiter (counted before hashing, exponential, bounded), the bound on
// concurrent password checks, session tokens (kiosk sessions bounded, streams that do not refresh
// them) and the event ring that feeds the SSE clients.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <atomic>
#include <thread>
#include <vector>

#include "facestation/core/error.h"
#include "facestation/processing/auto_landmarks.h"
#include "facestation/processing/base_face.h"
#include "facestation/server/event_hub.h"
#include "facestation/server/operator_accounts.h"
#include "facestation/server/web_security.h"

namespace fs = std::filesystem;
using namespace facestation;
using namespace facestation::server;

namespace {

fs::path temp_dir(const std::string& name) {
    auto d = fs::temp_directory_path() / ("fs-server-test-" + name + "-" + std::to_string(::getpid()));
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
}

std::string slurp(const fs::path& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

TEST(OperatorAccounts, StoresArgon2idHashesOnlyInAPrivateFile) {
    const auto dir = temp_dir("accounts");
    OperatorAccounts accounts(OperatorAccounts::file_in(dir));
    accounts.add("alice", "correct-horse-1");
    const auto file = OperatorAccounts::file_in(dir);
    const std::string text = slurp(file);
    EXPECT_EQ(text.find("correct-horse-1"), std::string::npos);
    EXPECT_NE(text.find("$argon2id$"), std::string::npos);
    struct stat st {};
    ASSERT_EQ(::stat(file.c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0600);
    EXPECT_TRUE(accounts.verify("alice", "correct-horse-1"));
    EXPECT_FALSE(accounts.verify("alice", "correct-horse-2"));
    EXPECT_FALSE(accounts.verify("bob", "correct-horse-1"));
    // Two hashes of one password differ (salted).
    EXPECT_NE(hash_password("same-password"), hash_password("same-password"));
    fs::remove_all(dir);
}

TEST(OperatorAccounts, AddRemovePasswdAndTheirErrors) {
    const auto dir = temp_dir("accounts2");
    OperatorAccounts accounts(OperatorAccounts::file_in(dir));
    accounts.add("alice", "correct-horse-1");
    EXPECT_THROW(accounts.add("alice", "another-one-1"), Error);     // exists
    EXPECT_THROW(accounts.add("bob", "short"), Error);               // too short
    EXPECT_THROW(accounts.add("bad name", "long-enough-1"), Error);  // not [A-Za-z0-9._-]
    accounts.set_password("alice", "new-password-2");
    EXPECT_FALSE(accounts.verify("alice", "correct-horse-1"));
    EXPECT_TRUE(accounts.verify("alice", "new-password-2"));
    accounts.add("bob", "bobs-password");
    ASSERT_EQ(accounts.list().size(), 2u);
    accounts.remove("alice");
    EXPECT_FALSE(accounts.verify("alice", "new-password-2"));
    try {
        accounts.remove("alice");
        FAIL() << "removing an unknown operator did not throw";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::kNotFound);
    }
    fs::remove_all(dir);
}

TEST(LoginLimiter, LocksAfterMaxFailuresAndSuccessResets) {
    LoginLimiter limiter(5, std::chrono::minutes(15), std::chrono::seconds(60));
    for (int i = 0; i < 4; ++i) limiter.failed("name:alice");
    EXPECT_EQ(limiter.retry_after_s("name:alice"), 0);
    limiter.succeeded("name:alice");
    for (int i = 0; i < 4; ++i) limiter.failed("name:alice");
    EXPECT_EQ(limiter.retry_after_s("name:alice"), 0) << "a success must reset the count";
    limiter.failed("name:alice");
    const int wait = limiter.retry_after_s("name:alice");
    EXPECT_GT(wait, 0);
    EXPECT_LE(wait, 60);
    EXPECT_EQ(limiter.retry_after_s("name:bob"), 0) << "keys are independent";
}

TEST(LoginLimiter, AdmitsOnlyTheFreeAttemptsLeftWhenManyArriveAtOnce) {
    LoginLimiter limiter(5, std::chrono::minutes(15), std::chrono::seconds(60));
    // 20 attempts reserved before any outcome is known: 5 admitted, 15 told to wait.
    int admitted = 0, refused = 0;
    for (int i = 0; i < 20; ++i) (limiter.admit("name:alice") == 0 ? admitted : refused)++;
    EXPECT_EQ(admitted, 5);
    EXPECT_EQ(refused, 15);
    for (int i = 0; i < admitted; ++i) limiter.failed("name:alice");
    EXPECT_GT(limiter.admit("name:alice"), 0) << "five failures must lock the name";
    EXPECT_EQ(limiter.admit("name:bob"), 0) << "another name is not locked";
    limiter.released("name:bob");
    // Attempts admitted and then not tried (no hashing slot) give their place back.
    LoginLimiter other(2, std::chrono::minutes(15), std::chrono::seconds(60));
    EXPECT_EQ(other.admit("k"), 0);
    EXPECT_EQ(other.admit("k"), 0);
    EXPECT_GT(other.admit("k"), 0);
    other.released("k");
    EXPECT_EQ(other.admit("k"), 0);
}

TEST(LoginLimiter, TheLockDoublesWithEveryFailurePastTheLimitUpToTheMaximum) {
    LoginLimiter limiter(3, std::chrono::minutes(15), std::chrono::seconds(10), std::chrono::seconds(35));
    for (int i = 0; i < 3; ++i) limiter.failed("k");
    EXPECT_GT(limiter.retry_after_s("k"), 5);
    EXPECT_LE(limiter.retry_after_s("k"), 10);
    limiter.failed("k");  // a fourth failure (an attempt admitted before the lock) doubles it
    EXPECT_GT(limiter.retry_after_s("k"), 15);
    EXPECT_LE(limiter.retry_after_s("k"), 20);
    limiter.failed("k");
    limiter.failed("k");
    EXPECT_LE(limiter.retry_after_s("k"), 35) << "the lock is capped";
    EXPECT_GT(limiter.retry_after_s("k"), 30);
}

TEST(LoginLimiter, KeepsABoundedTableWhateverNamesAreTried) {
    LoginLimiter limiter(5, std::chrono::minutes(15), std::chrono::seconds(60), std::chrono::hours(1), 100);
    for (int i = 0; i < 5; ++i) limiter.failed("name:alice");
    ASSERT_GT(limiter.retry_after_s("name:alice"), 0);
    for (int i = 0; i < 5000; ++i) {
        const std::string key = "name:random" + std::to_string(i);
        ASSERT_EQ(limiter.admit(key), 0);
        limiter.failed(key);
    }
    EXPECT_LE(limiter.keys(), 101u);
    EXPECT_GT(limiter.retry_after_s("name:alice"), 0) << "unlocked keys are dropped before a locked one";
}

TEST(ConcurrencyLimit, HoldsAtMostItsSlotsAndTurnsAwayBeyondTheQueue) {
    ConcurrencyLimit limit(2, 3);
    std::atomic<int> inside{0}, most{0}, held{0}, refused{0};
    std::vector<std::thread> threads;
    for (int i = 0; i < 12; ++i)
        threads.emplace_back([&] {
            ConcurrencyLimit::Slot slot(limit, std::chrono::milliseconds(2000));
            if (!slot) {
                ++refused;
                return;
            }
            ++held;
            const int now = ++inside;
            for (int m = most.load(); now > m && !most.compare_exchange_weak(m, now);) {
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(100));
            --inside;
        });
    for (auto& t : threads) t.join();
    EXPECT_LE(most.load(), 2);
    EXPECT_EQ(limit.peak(), 2);
    // 2 at once plus 3 waiting: at least 5 get through, and the rest (12 - 5) are turned away at once.
    EXPECT_GE(held.load(), 5);
    EXPECT_GT(refused.load(), 0);
    EXPECT_EQ(held + refused, 12);
}

TEST(SessionStore, KioskSessionsAreBoundedAndNeverCostAnOperatorsSession) {
    SessionStore store(std::chrono::minutes(30), 4);
    const auto op = store.create({SessionKind::kOperator, "alice", 0, "", {}});
    const auto bound = store.create({SessionKind::kKiosk, "", 0, "", {}});
    store.bind_subject(bound, 9);  // a kiosk with its person's enrolment
    std::vector<std::string> tokens;
    for (int i = 0; i < 300; ++i) tokens.push_back(store.create({SessionKind::kKiosk, "", 0, "", {}}));
    EXPECT_EQ(store.kiosk_sessions(), 4u);
    EXPECT_TRUE(store.find(op)) << "an operator's session was dropped for kiosk sessions";
    EXPECT_TRUE(store.find(bound)) << "the kiosk session with an enrolment went before unconsented ones";
    EXPECT_TRUE(store.find(tokens.back()));
    EXPECT_FALSE(store.find(tokens.front()));
}

TEST(SessionStore, PeekingDoesNotKeepASessionAlive) {
    SessionStore store(std::chrono::seconds(1));
    const auto t = store.create({SessionKind::kOperator, "alice", 0, "", {}});
    for (int i = 0; i < 6; ++i) {
        EXPECT_TRUE(store.peek(t) || i >= 4);
        std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
    EXPECT_FALSE(store.peek(t)) << "a stream peeking at its session kept it from expiring";
    EXPECT_EQ(store.expires_in(t).count(), 0);
}

TEST(SessionStore, TokensAreRandomAndCsrfIsNotTheToken) {
    SessionStore store(std::chrono::seconds(1));
    const auto t1 = store.create({SessionKind::kOperator, "alice", 0, "", {}});
    const auto t2 = store.create({SessionKind::kKiosk, "", 0, "", {}});
    EXPECT_EQ(t1.size(), 64u);
    EXPECT_NE(t1, t2);
    const auto s1 = store.find(t1);
    ASSERT_TRUE(s1);
    EXPECT_NE(s1->csrf, t1);
    EXPECT_TRUE(tokens_equal(s1->csrf, store.find(t1)->csrf));
    EXPECT_FALSE(tokens_equal(s1->csrf, std::string(64, '0')));
    EXPECT_FALSE(tokens_equal("", ""));
    store.bind_subject(t2, 7);
    EXPECT_EQ(store.find(t2)->subject, 7);
    EXPECT_FALSE(store.find("not-a-token"));
    std::this_thread::sleep_for(std::chrono::milliseconds(1100));
    EXPECT_FALSE(store.find(t1)) << "an idle session must expire";
}

TEST(EventHub, EveryReaderGetsEveryEventInOrderOrIsToldOfAGap) {
    EventHub hub(8);
    for (int i = 0; i < 5; ++i) hub.publish({{"event", "tick"}, {"i", i}}, 1, true);
    bool gap = true;
    auto got = hub.since(0, std::chrono::milliseconds(0), gap);
    ASSERT_EQ(got.size(), 5u);
    EXPECT_FALSE(gap);
    for (std::size_t k = 0; k < got.size(); ++k) EXPECT_EQ(got[k].seq, k + 1);
    EXPECT_NE(got[0].data.find("\"ts_us\""), std::string::npos);
    for (int i = 0; i < 10; ++i) hub.publish({{"event", "tick"}}, 0, false);
    got = hub.since(2, std::chrono::milliseconds(0), gap);
    EXPECT_TRUE(gap) << "a reader that fell behind the ring must be told";
    EXPECT_EQ(got.size(), 8u);
    EXPECT_EQ(got.front().seq, 8u);
    // A waiting reader wakes when an event comes.
    std::thread later([&] {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        hub.publish({{"event", "late"}}, 0, false);
    });
    const auto t0 = std::chrono::steady_clock::now();
    got = hub.since(hub.last_seq(), std::chrono::seconds(5), gap);
    later.join();
    ASSERT_EQ(got.size(), 1u);
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(4));
}

TEST(EventHub, WakingTheReadersEndsTheirWaitWithoutAnEvent) {
    EventHub hub(8);
    std::thread later([&] {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        hub.wake_readers();
    });
    bool gap = false;
    const auto t0 = std::chrono::steady_clock::now();
    const auto got = hub.since(hub.last_seq(), std::chrono::seconds(5), gap);
    later.join();
    EXPECT_TRUE(got.empty());
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(2)) << "a logout must wake the streams at once";
}

// The landmark editor's warning: a landmarks model whose mean landmarks are a fixed random face-sized
// cloud; placements that are the mean moved rigidly and scaled are all plausible, and the chin put on
// the nose tip is the one far landmark.
TEST(LandmarkDeviations, FlagsTheLandmarkPutFarFromWhereTheModelExpectsIt) {
    processing::LandmarkModel model;
    constexpr int n = processing::BaseFace::kLandmarkCount;
    std::srand(7);
    model.shape.mean = Eigen::VectorXd::Random(3 * n) * 60.0;
    model.landmark_spread = Eigen::VectorXd::Constant(n, 2.0);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.2, 1.0, 0.1).normalized()).toRotationMatrix();
    Positions placed(n, 3);
    for (int i = 0; i < n; ++i) placed.row(i) = (1.1 * R * model.shape.mean.segment<3>(3 * i) + Eigen::Vector3d(5, -20, 600)).transpose();
    for (const auto& d : processing::landmark_deviations(model, placed)) EXPECT_FALSE(d.far()) << "landmark " << d.landmark << ": " << d.distance_mm << " mm";
    const auto& base = processing::base_face();
    const int chin = *base.index_of("chin"), nose = *base.index_of("nose_tip");
    placed.row(chin) = placed.row(nose);
    int far = 0;
    for (const auto& d : processing::landmark_deviations(model, placed)) {
        if (d.far()) {
            ++far;
            EXPECT_EQ(d.landmark, chin);
            EXPECT_GT(d.distance_mm, 15.0);
        }
    }
    EXPECT_EQ(far, 1);
    EXPECT_THROW(processing::landmark_deviations(model, Positions(3, 3)), Error);
}

}  // namespace
