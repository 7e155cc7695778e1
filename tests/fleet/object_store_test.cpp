// The S3 object store against Ceph's RADOS Gateway on 127.0.0.1 (the fleet_cluster fixture):
// content-addressed round trips, multipart uploads, verification on read, refusals, an object
// missing from the bucket's index sent again, and what a client sees while the cluster's only OSD is
// down and after it comes back.
#include <chrono>
#include <cstdlib>
#include <random>
#include <thread>

#include "facestation/core/error.h"
#include "facestation/fleet/object_store.h"
#include "facestation/storage/sha256.h"
#include "fleet_support.h"

namespace facestation::fleet {
namespace {

using namespace facestation::storage;

std::string random_bytes(std::size_t n, unsigned seed) {
    std::mt19937_64 rng(seed ^ static_cast<unsigned>(std::chrono::steady_clock::now().time_since_epoch().count()));
    std::string out(n, '\0');
    for (auto& c : out) c = static_cast<char>(rng());
    return out;
}

ErrorCode code_of(const std::function<void()>& f, std::string* message = nullptr) {
    try {
        f();
    } catch (const Error& e) {
        if (message) *message = e.what();
        return e.code();
    }
    ADD_FAILURE() << "no error";
    return ErrorCode::kInternal;
}

class ObjectStoreTest : public ::testing::Test {
protected:
    void SetUp() override { store_.ensure_bucket(); }
    ObjectStore store_{fleet_test::object_store_config()};
};

TEST_F(ObjectStoreTest, PutGetRoundTripIsContentAddressed) {
    const auto bytes = random_bytes(100'000, 1);
    const auto sha = store_.put(bytes);
    EXPECT_EQ(sha, sha256_hex(bytes));
    EXPECT_EQ(ObjectStore::key_of(sha), "sha256/" + sha.substr(0, 2) + "/" + sha);
    EXPECT_TRUE(store_.contains(sha));
    EXPECT_EQ(store_.get(sha), bytes);
    EXPECT_EQ(store_.put(bytes), sha);  // idempotent
    store_.remove(sha);
    EXPECT_FALSE(store_.contains(sha));
}

TEST_F(ObjectStoreTest, EmptyObject) {
    const auto sha = store_.put("");
    EXPECT_EQ(store_.get(sha), "");
}

TEST_F(ObjectStoreTest, LargeBodiesGoUpInParts) {
    auto config = fleet_test::object_store_config();
    config.part_size = 5u << 20;
    config.multipart_threshold = 5u << 20;
    const ObjectStore store(config);
    const auto bytes = random_bytes((12u << 20) + 12345, 2);  // three parts, the last a short one
    const auto sha = store.put(bytes);
    const auto info = store.head_object(ObjectStore::key_of(sha));
    ASSERT_TRUE(info.has_value());
    EXPECT_EQ(info->size, bytes.size());
    // S3 names a multipart object's ETag after its number of parts.
    EXPECT_NE(info->etag.find("-3"), std::string::npos) << info->etag;
    EXPECT_EQ(store.get(sha), bytes);
    // Below the threshold: one PUT, a plain ETag.
    const auto small = store.put(random_bytes(1u << 20, 3));
    EXPECT_EQ(store.head_object(ObjectStore::key_of(small))->etag.find('-'), std::string::npos);
}

TEST_F(ObjectStoreTest, CorruptObjectIsRefusedOnRead) {
    const auto good = random_bytes(5000, 4);
    const auto sha = sha256_hex(good);
    auto bad = good;
    bad[100] = static_cast<char>(bad[100] ^ 1);
    store_.put_object(ObjectStore::key_of(sha), bad);
    std::string message;
    EXPECT_EQ(code_of([&] { store_.get(sha); }, &message), ErrorCode::kCorrupt);
    EXPECT_NE(message.find(sha), std::string::npos) << message;
    // Putting the right bytes repairs it (same size, so put trusts the listing; put_object overwrites).
    store_.put_object(ObjectStore::key_of(sha), good);
    EXPECT_EQ(store_.get(sha), good);
}

TEST_F(ObjectStoreTest, PutReplacesAnObjectOfTheWrongSize) {
    const auto good = random_bytes(3000, 5);
    const auto sha = sha256_hex(good);
    store_.put_object(ObjectStore::key_of(sha), good.substr(0, 1000));  // a truncated upload
    EXPECT_EQ(store_.put(good), sha);
    EXPECT_EQ(store_.get(sha), good);
}

// The gap a PUT cut short by an OSD stop can leave (object_store.h): the object readable, its entry
// in the bucket's index missing. The fault itself needs the OSD to stop at one moment of a PUT (one
// fault-test run in three); here the entry is removed from the index shard's omap with the rados
// tool, which leaves exactly that state. put() must send the object again, and that PUT must bring
// the entry back.
TEST_F(ObjectStoreTest, ObjectMissingFromTheBucketIndexIsPutAgainAndListedAfter) {
    const auto bytes = random_bytes(70'000, 10);
    const auto sha = store_.put(bytes);
    const auto key = ObjectStore::key_of(sha);
    ASSERT_TRUE(store_.listed(sha));
    EXPECT_EQ(store_.list_keys(key), std::vector<std::string>{key});
    ASSERT_TRUE(fleet_test::remove_index_entry(store_.config().bucket, key));
    // The gap: readable by HEAD and GET, not listed.
    ASSERT_TRUE(store_.contains(sha));
    ASSERT_FALSE(store_.listed(sha));
    EXPECT_TRUE(store_.list_keys(key).empty());
    EXPECT_EQ(store_.get(sha), bytes);
    // put() trusts the listing, so it sends the object again, and the gateway indexes it.
    EXPECT_EQ(store_.put(bytes), sha);
    EXPECT_TRUE(store_.listed(sha));
    EXPECT_EQ(store_.list_keys(key), std::vector<std::string>{key});
    EXPECT_EQ(store_.get(sha), bytes);
}

TEST_F(ObjectStoreTest, ListingPagesThroughEveryKeyUnderAPrefix) {
    auto config = fleet_test::object_store_config("fleet-list-" + std::to_string(getpid()));
    const ObjectStore store(config);
    store.ensure_bucket();
    std::vector<std::string> keys;
    for (int i = 0; i < 1005; ++i) keys.push_back("p/" + std::to_string(100000 + i));
    // Written in parallel: a thousand small PUTs one after another take about half a minute here.
    std::vector<std::thread> writers;
    for (int t = 0; t < 8; ++t)
        writers.emplace_back([&, t] {
            for (std::size_t i = static_cast<std::size_t>(t); i < keys.size(); i += 8) store.put_object(keys[i], "x");
        });
    for (auto& w : writers) w.join();
    store.put_object("q/other", "y");
    EXPECT_EQ(store.list_keys("p/"), keys);  // two pages of at most 1,000, in order
    EXPECT_EQ(store.list_keys().size(), keys.size() + 1);
    EXPECT_FALSE(store.listed_object("p/1"));  // a prefix of listed keys is not itself listed
    const auto info = store.listed_object("q/other");
    ASSERT_TRUE(info);
    EXPECT_EQ(info->size, 1u);
    EXPECT_EQ(info->etag, "\"" + std::string("415290769594460e2e485922904f345d") + "\"");  // MD5 of "y"
}

TEST_F(ObjectStoreTest, MissingObjectIsNotFound) {
    const auto sha = sha256_hex(random_bytes(64, 6));
    EXPECT_FALSE(store_.contains(sha));
    EXPECT_EQ(code_of([&] { store_.get(sha); }), ErrorCode::kNotFound);
    EXPECT_EQ(code_of([&] { ObjectStore::key_of("not-a-hash"); }), ErrorCode::kInvalidArgument);
}

TEST_F(ObjectStoreTest, WrongSecretIsRefusedWithoutEchoingIt) {
    auto config = fleet_test::object_store_config();
    config.credentials.secret_key = "definitely-not-the-secret";
    std::string message;
    EXPECT_EQ(code_of([&] { ObjectStore(config).put("x"); }, &message), ErrorCode::kProtocol);
    EXPECT_NE(message.find("403"), std::string::npos) << message;
    EXPECT_EQ(message.find("definitely-not-the-secret"), std::string::npos) << message;
}

TEST_F(ObjectStoreTest, NothingListeningIsDisconnected) {
    auto config = fleet_test::object_store_config();
    config.endpoint = "http://127.0.0.1:1";
    EXPECT_EQ(code_of([&] { ObjectStore(config).put("x"); }), ErrorCode::kDisconnected);
}

TEST(ObjectStoreCredentials, EnvironmentComesBeforeTheFile) {
    setenv("FACESTATION_S3_ACCESS_KEY", "env-access", 1);
    setenv("FACESTATION_S3_SECRET_KEY", "env-secret", 1);
    EXPECT_EQ(s3_credentials_from("/nonexistent").access_key, "env-access");
    unsetenv("FACESTATION_S3_ACCESS_KEY");
    unsetenv("FACESTATION_S3_SECRET_KEY");
    EXPECT_EQ(code_of([] { s3_credentials_from("/nonexistent"); }), ErrorCode::kNotFound);
    EXPECT_EQ(code_of([] { s3_credentials_from(std::nullopt); }), ErrorCode::kNotFound);
}

// The cluster has one OSD. While it is down, the gateway answers 408 once `rados osd op timeout`
// (5 s in the fixture) has passed: a clear kTimeout, not a hang. Once it is back, earlier objects are
// intact and writes work again.
TEST_F(ObjectStoreTest, OsdDownIsATimeoutAndDataSurviveItsRestart) {
    auto settings = fleet_test::cluster();
    const auto osd = "bash '" + settings["FACESTATION_FLEET_SCRIPTS"] + "/ceph-osd' '" + settings["FACESTATION_CEPH_DIR"] + "' ";
    const auto before = random_bytes(200'000, 7);
    const auto sha = store_.put(before);
    ASSERT_EQ(std::system((osd + "stop").c_str()), 0);
    const auto start = std::chrono::steady_clock::now();
    std::string message;
    const auto code = code_of([&] { store_.put(random_bytes(1000, 8)); }, &message);
    const auto seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    ASSERT_EQ(std::system((osd + "start").c_str()), 0);
    EXPECT_EQ(code, ErrorCode::kTimeout) << message;
    EXPECT_NE(message.find("408"), std::string::npos) << message;
    EXPECT_LT(seconds, 30.0);
    // Back within a bounded wait (the RADOS gateway answers again 2-8 s after the OSD restarts).
    std::string after;
    for (int i = 0; i < 60 && after.empty(); ++i) {
        try {
            after = store_.get(sha);
        } catch (const Error&) {
            std::this_thread::sleep_for(std::chrono::milliseconds(500));
        }
    }
    EXPECT_EQ(after, before);
    const auto more = random_bytes(1000, 9);
    EXPECT_EQ(store_.get(store_.put(more)), more);
}

}  // namespace
}  // namespace facestation::fleet
