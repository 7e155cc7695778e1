// The web server's building blocks without HTTP: operator accounts (Argon2id, the file's mode, no
// plain text), the login limiter, session tokens and the event ring that feeds the SSE clients.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "facestation/core/error.h"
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

}  // namespace
