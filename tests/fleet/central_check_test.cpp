// The centre's integrity check (CentralCatalogue::check, `catalogue check --central`) on the fixture's
// PostgreSQL server and Ceph gateway: a centre filled by `fleet sync` passes with every object read back;
// each kind of damage (a row whose referent is gone, a dropped foreign key, rows of an erased subject, a
// missing, resized or rewritten object, a migration step missing) is reported with what and where; the
// check never migrates (an empty database stays empty and fails).
#include <nlohmann/json.hpp>

#include "../cli_run.h"
#include "facestation/core/error.h"
#include "facestation/fleet/central_catalogue.h"
#include "facestation/fleet/fleet_jobs.h"
#include "facestation/fleet/object_store.h"
#include "facestation/storage/sha256.h"
#include "fleet_compare.h"
#include "fleet_support.h"

namespace facestation::fleet {
namespace {

using namespace facestation::storage;
namespace testing = facestation::storage::testing;

namespace fs = std::filesystem;
using facestation::testing::CliRun;
using facestation::testing::run_shell;

const std::string kCli = FACESTATION_CLI;

std::string q(const std::string& s) { return "'" + s + "'"; }

bool any_error_has(const CentralCheckReport& r, const std::string& text) {
    return std::any_of(r.errors.begin(), r.errors.end(),
                       [&](const std::string& e) { return e.find(text) != std::string::npos; });
}

std::string all_errors(const CentralCheckReport& r) {
    std::string out;
    for (const auto& e : r.errors) out += e + "\n";
    return out;
}

class CentralCheck : public ::testing::Test {
protected:
    void SetUp() override {
        std::tie(pg_env_, s3_env_, store_url_) = fleet_test::cluster_files();
        bucket_ = "check-" + std::to_string(getpid()) + "-" + std::to_string(counter_++);
        url_ = db_.url();  // ScratchDatabase set PGPASSFILE
    }
    CliRun run(const std::string& cmd) { return run_shell(tmp_.path(), "env -u PGPASSFILE " + cmd); }
    // Two stations' subjects at the centre and in the store, through the real commands.
    void fill() {
        for (const std::string station : {"a", "b"}) {
            const auto dir = tmp_.path() / station;
            fleet_compare::make_station(dir, station, 2, 3000, station == "a" ? 61 : 71);
            auto r = run(kCli + " fleet join --data " + q(dir) + " --central " + q(url_) + " --store " + q(store_url_) +
                         " --bucket " + bucket_ + " --station " + station + " --secrets " + q(pg_env_) +
                         " --secrets " + q(s3_env_));
            ASSERT_EQ(r.status, 0) << r.err;
            r = run(kCli + " fleet sync --once --data " + q(dir));
            ASSERT_EQ(r.status, 0) << r.err;
        }
    }
    CentralCheckReport check(bool with_store = true, bool verify = true) {
        const ObjectStore store(fleet_test::object_store_config(bucket_));
        CentralOptions o;
        o.schema_version = 0;
        auto centre = CentralCatalogue::open(url_, o);
        CentralCheckOptions c;
        c.store = with_store ? &store : nullptr;
        c.verify_hashes = verify;
        return centre.check(c);
    }
    void sql(const std::string& statement) {
        pqxx::connection c(url_);
        pqxx::work tx(c);
        // Triggers (and with them the foreign keys' checks) off for this transaction: the damage a bulk
        // load or a manual repair can leave behind.
        tx.exec("SET LOCAL session_replication_role = replica");
        tx.exec(statement);
        tx.commit();
    }
    std::string cli_check(bool store = true) {
        return kCli + " catalogue check --json --central " + q(url_) + " --secrets " + q(pg_env_) + " --secrets " +
               q(s3_env_) + (store ? " --store " + q(store_url_) + " --bucket " + bucket_ : "");
    }

    static inline int counter_ = 0;
    fleet_test::ScratchDatabase db_;
    testing::TempDir tmp_;
    std::string pg_env_, s3_env_, store_url_, bucket_, url_;
};

TEST_F(CentralCheck, ACentreFilledBySyncPasses) {
    fill();
    const auto r = check();
    EXPECT_TRUE(r.ok()) << all_errors(r);
    EXPECT_EQ(r.schema_version, kCentralSchemaVersion);
    const auto raw = fleet_compare::central_count(url_, "SELECT count(*) FROM raw_files");
    EXPECT_EQ(raw, 8);  // 2 stations x 2 subjects x 2 captures, one file each
    EXPECT_EQ(r.objects_checked, raw);
    EXPECT_EQ(r.objects_verified, raw);
    // Every capture file's reference and the captures' and sessions' own, at least.
    EXPECT_GE(r.references_checked, 8 + 8 + 4);
    EXPECT_EQ(r.unreferenced_raw_files, 0);
    EXPECT_EQ(r.stray_objects, 0);  // every object of the bucket is a raw file's
    EXPECT_EQ(check(false).objects_checked, 0);
    EXPECT_EQ(check(true, false).objects_verified, 0);

    const auto cli = run(cli_check());
    ASSERT_EQ(cli.status, 0) << cli.err;
    const auto j = nlohmann::json::parse(cli.out);
    EXPECT_EQ(j["ok"], true);
    EXPECT_EQ(j["objects_verified"], raw);
}

// The pool's result blobs are looked for like the raw files; objects no row names are counted and
// named, not errors (an upload sends objects before rows, so a running sync shows some).
TEST_F(CentralCheck, PoolResultBlobsAreCheckedAndStrayObjectsCounted) {
    fill();
    const ObjectStore store(fleet_test::object_store_config(bucket_));
    auto queue = FleetJobQueue::open(url_, "check-test");
    FleetJobSubmit submit;
    submit.station = "a";
    submit.subject_id = 1;
    submit.inputs_sha256 = std::string(64, 'c');
    queue.submit(submit);
    const auto job = queue.claim("check-test", 30000);
    ASSERT_TRUE(job);
    const std::string blob = "a mesh's bytes";
    FleetJobResult result;
    result.pose = "neutral";
    result.kind = "mesh";
    result.level = 4;
    result.object_key = sha256_hex(blob);
    ASSERT_TRUE(queue.complete(job->id, job->lease_token, {result}, [&](const FleetJobResult&) { store.put(blob); }));
    auto r = check();
    EXPECT_TRUE(r.ok()) << all_errors(r);
    EXPECT_EQ(r.result_objects_checked, 1);
    EXPECT_EQ(r.stray_objects, 0);

    const auto stray = store.put("nobody's object");
    r = check();
    EXPECT_TRUE(r.ok()) << all_errors(r);
    EXPECT_EQ(r.stray_objects, 1);
    EXPECT_EQ(r.first_stray_object, ObjectStore::key_of(stray));
    auto cli = run(cli_check());
    ASSERT_EQ(cli.status, 0) << cli.err;
    EXPECT_EQ(nlohmann::json::parse(cli.out)["stray_objects"], 1);

    store.remove(result.object_key);
    r = check();
    EXPECT_TRUE(any_error_has(r, "pool job " + std::to_string(job->id) + ": result blob " + result.object_key +
                                     " has no object in the store"))
        << all_errors(r);
    cli = run(kCli + " catalogue check --central " + q(url_) + " --secrets " + q(pg_env_) + " --secrets " + q(s3_env_) +
              " --store " + q(store_url_) + " --bucket " + bucket_);
    EXPECT_EQ(cli.status, exit_status(ErrorCode::kCorrupt));
    EXPECT_NE(cli.out.find("note: 1 object(s) in the store that no row names"), std::string::npos) << cli.out;
}

TEST_F(CentralCheck, EveryKindOfDamageIsReported) {
    fill();
    ASSERT_TRUE(check().ok());
    const ObjectStore store(fleet_test::object_store_config(bucket_));
    pqxx::connection c(url_);
    std::vector<std::string> shas;
    {
        pqxx::read_transaction tx(c);
        for (const auto& row : tx.exec("SELECT sha256 FROM raw_files ORDER BY sha256")) shas.push_back(row[0].c_str());
    }
    ASSERT_EQ(shas.size(), 8u);
    // A landmark whose set is gone, and a capture file of a capture that is not there.
    sql("DELETE FROM landmark_sets WHERE station = 'a' AND id = (SELECT min(id) FROM landmark_sets WHERE station = 'a')");
    sql("INSERT INTO capture_files(station, capture_id, role, sha256) VALUES ('b', 987654, 'scan', '" + shas[0] + "')");
    // A dropped foreign key: reported, and its references still checked.
    sql("ALTER TABLE meshes DROP CONSTRAINT meshes_station_topology_id_fkey");
    sql("DELETE FROM mesh_topologies WHERE station = 'b'");
    // An erased subject whose rows are still there.
    sql("INSERT INTO fleet_tombstones(station, subject_id, erased_ms, received_ms) "
        "SELECT station, id, 1, 1 FROM subjects WHERE station = 'b' ORDER BY id LIMIT 1");
    // Objects: one gone, one of another size, one with other bytes of the same size.
    store.remove(shas[1]);
    store.put_object(ObjectStore::key_of(shas[2]), "short");
    const auto same_size = store.get(shas[3]);
    store.put_object(ObjectStore::key_of(shas[3]), std::string(same_size.size(), 'x'));
    // A migration step missing.
    sql("DELETE FROM schema_migrations WHERE version = 2");

    const auto r = check();
    EXPECT_FALSE(r.ok());
    const std::string errors = all_errors(r);
    EXPECT_TRUE(any_error_has(r, "landmarks row (station,set_id)")) << errors;
    EXPECT_TRUE(any_error_has(r, "names no landmark_sets row")) << errors;
    EXPECT_TRUE(any_error_has(r, "capture_files row (station,capture_id) = (b/987654) names no captures row")) << errors;
    EXPECT_TRUE(any_error_has(r, "the foreign key meshes(station,topology_id) -> mesh_topologies(station,id) is missing"))
        << errors;
    EXPECT_TRUE(any_error_has(r, "names no mesh_topologies row")) << errors;
    EXPECT_TRUE(any_error_has(r, "subjects has 1 row(s) of the erased subject b/")) << errors;
    EXPECT_TRUE(any_error_has(r, "sessions has 1 row(s) of the erased subject b/")) << errors;
    EXPECT_TRUE(any_error_has(r, "raw file " + shas[1] + " has no object")) << errors;
    EXPECT_TRUE(any_error_has(r, "raw file " + shas[2] + ": the object has 5 bytes")) << errors;
    EXPECT_TRUE(any_error_has(r, "raw file " + shas[3] + ": object")) << errors;
    EXPECT_TRUE(any_error_has(r, "migration step 2 of")) << errors;
    EXPECT_EQ(r.objects_checked, 8);
    EXPECT_EQ(r.objects_verified, 5);
    // Nothing else: the undamaged shas and tables say nothing.
    for (std::size_t i = 4; i < shas.size(); ++i) EXPECT_FALSE(any_error_has(r, shas[i])) << errors;
    EXPECT_FALSE(any_error_has(r, "names no sessions row")) << errors;
    EXPECT_FALSE(any_error_has(r, "names no subjects row")) << errors;

    // The command: one JSON object with the problems, the exit status of corrupt; one line without --json.
    auto cli = run(cli_check());
    EXPECT_EQ(cli.status, exit_status(ErrorCode::kCorrupt)) << cli.err;
    const auto j = nlohmann::json::parse(cli.out);
    EXPECT_EQ(j["ok"], false);
    EXPECT_EQ(j["errors"].size(), r.errors.size());
    EXPECT_EQ(j["error"]["code"], "corrupt");
    cli = run(kCli + " catalogue check --central " + q(url_) + " --secrets " + q(pg_env_));
    EXPECT_EQ(cli.status, exit_status(ErrorCode::kCorrupt));
    EXPECT_NE(cli.last_err_line().find("facestation: corrupt: central catalogue check found"), std::string::npos)
        << cli.err;
    EXPECT_NE(cli.out.find("no --store: objects not looked at"), std::string::npos) << cli.out;
}

TEST_F(CentralCheck, NeverMigratesAndSaysWhatIsWrongWithTheCall) {
    // An empty database: no schema, and it stays without one.
    const auto r = check(false);
    EXPECT_FALSE(r.ok());
    EXPECT_TRUE(any_error_has(r, "has no schema")) << all_errors(r);
    EXPECT_EQ(fleet_compare::central_count(url_, "SELECT count(*) FROM pg_tables WHERE schemaname = 'public'"), 0);
    // Usage errors are one line.
    auto cli = run(kCli + " catalogue check --store " + q(store_url_) + " --data " + q(tmp_.path() / "none"));
    EXPECT_NE(cli.status, 0);
    EXPECT_NE(cli.last_err_line().find("--store and --secrets go with --central"), std::string::npos) << cli.err;
    cli = run(kCli + " catalogue check --central postgresql://u:pw@127.0.0.1:1/x");
    EXPECT_NE(cli.status, 0);
    EXPECT_NE(cli.last_err_line().find("must not contain a password"), std::string::npos) << cli.err;
    cli = run(kCli + " catalogue check --central " + q(url_) + " --secrets " + q(tmp_.path() / "missing.env"));
    EXPECT_NE(cli.status, 0);
    EXPECT_NE(cli.last_err_line().find("cannot read the secrets file"), std::string::npos) << cli.err;
}

}  // namespace
}  // namespace facestation::fleet
