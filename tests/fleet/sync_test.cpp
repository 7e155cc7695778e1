// `facestation fleet join|sync|status` end to end against the fixture's PostgreSQL server and Ceph
// gateway: join errors, a subject's rows and objects identical at the centre, a rerun that adds
// nothing, a SIGKILLed sync resumed, the centre stopped in the middle, a catalogue locked by another
// writer reported as busy, an erasure carried to the
// centre and to another station, and no secret in the configuration or the output.
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <nlohmann/json.hpp>
#include <thread>

#include "../cli_run.h"
#include "../storage/test_support.h"
#include "facestation/fleet/schema_concepts.h"
#include "facestation/core/error.h"
#include "facestation/storage/catalogue.h"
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

using fleet_compare::central_count;
using fleet_compare::expect_identical;
using fleet_compare::local_rows;
using fleet_compare::make_station;

class FleetSync : public ::testing::Test {
protected:
    void SetUp() override {
        auto cluster = fleet_test::cluster();
        pg_env_ = cluster["FACESTATION_PG_ENV"];
        s3_env_ = cluster["FACESTATION_S3_ENV"];
        scripts_ = cluster["FACESTATION_FLEET_SCRIPTS"];
        cluster_dir_ = cluster["FACESTATION_FLEET_DIR"];
        store_url_ = fleet_test::read_env_file(s3_env_).at("FACESTATION_S3_URL");
        unsetenv("PGPASSFILE");  // the commands must take it from --secrets
    }
    std::string join(const fs::path& dir, const std::string& station) {
        return kCli + " fleet join --data " + q(dir) + " --central " + q(db_.url()) + " --store " + q(store_url_) +
               " --bucket fleet-sync --station " + station + " --secrets " + q(pg_env_) + " --secrets " + q(s3_env_);
    }
    // PGPASSFILE is not inherited: the commands must find it through --secrets.
    CliRun run(const std::string& cmd) { return run_shell(tmp_.path(), "env -u PGPASSFILE " + cmd); }
    std::string sync(const fs::path& dir) { return kCli + " fleet sync --once --json --data " + q(dir); }
    nlohmann::json status(const fs::path& dir) {
        const auto r = run(kCli + " fleet status --json --data " + q(dir));
        EXPECT_EQ(r.status, 0) << r.err;
        return nlohmann::json::parse(r.out);
    }
    std::string url() {
        setenv("PGPASSFILE", fleet_test::read_env_file(pg_env_).at("PGPASSFILE").c_str(), 1);
        return db_.url();
    }
    void pg(const std::string& action) {
        ASSERT_EQ(std::system(("bash " + q(scripts_ + "/pg-ctl") + " " + q(cluster_dir_ + "/pg") + " " + action).c_str()), 0);
    }

    fleet_test::ScratchDatabase db_;
    testing::TempDir tmp_;
    std::string pg_env_, s3_env_, scripts_, cluster_dir_, store_url_;
};

TEST_F(FleetSync, JoinErrorsAreOneLine) {
    const auto dir = tmp_.path() / "a";
    make_station(dir, "a", 0, 0, 1);
    // Not joined: sync says so.
    auto r = run(kCli + " fleet sync --once --data " + q(dir));
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.last_err_line().find("has not joined a fleet"), std::string::npos) << r.err;
    // A password in the URL.
    r = run(kCli + " fleet join --data " + q(dir) + " --central postgresql://u:pw@127.0.0.1:1/x --store " +
            q(store_url_) + " --station a");
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.last_err_line().find("must not contain a password"), std::string::npos) << r.err;
    // Nothing listening at the centre.
    r = run(kCli + " fleet join --data " + q(dir) + " --central postgresql://u@127.0.0.1:1/x --store " + q(store_url_) +
            " --station a --secrets " + q(s3_env_));
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.last_err_line().find("cannot connect to the central catalogue"), std::string::npos) << r.err;
    // Nothing listening at the store.
    r = run(kCli + " fleet join --data " + q(dir) + " --central " + q(db_.url()) +
            " --store http://127.0.0.1:1 --station a --secrets " + q(pg_env_) + " --secrets " + q(s3_env_));
    EXPECT_NE(r.status, 0);
    EXPECT_FALSE(fs::exists(dir / "fleet.json"));
    // No S3 keys.
    r = run(kCli + " fleet join --data " + q(dir) + " --central " + q(db_.url()) + " --store " + q(store_url_) +
            " --station a --secrets " + q(pg_env_));
    EXPECT_NE(r.status, 0);
    EXPECT_FALSE(fs::exists(dir / "fleet.json"));
    EXPECT_EQ(status(dir)["joined"], false);
}

TEST_F(FleetSync, SubjectArrivesIdenticalAndARerunAddsNothing) {
    const auto dir = tmp_.path() / "a";
    make_station(dir, "a", 2, 20000, 11);
    EXPECT_EQ(status(dir)["backlog_subjects"], 2);
    auto r = run(join(dir, "a"));
    ASSERT_EQ(r.status, 0) << r.err;
    // No secret in the configuration or the output.
    const auto pgpass = fleet_test::read_env_file(pg_env_).at("PGPASSFILE");
    const auto pg_line = facestation::testing::slurp(pgpass);
    const auto password = pg_line.substr(pg_line.rfind(':') + 1, pg_line.find_last_not_of("\n") - pg_line.rfind(':'));
    const auto secret = fleet_test::read_env_file(s3_env_).at("FACESTATION_S3_SECRET_KEY");
    ASSERT_GE(password.size(), 8u);
    const auto config = facestation::testing::slurp(dir / "fleet.json");
    for (const auto& s : {password, secret}) {
        EXPECT_EQ(config.find(s), std::string::npos);
        EXPECT_EQ(r.out.find(s), std::string::npos);
        EXPECT_EQ(r.err.find(s), std::string::npos);
    }
    const auto s0 = status(dir);
    EXPECT_EQ(s0["backlog_subjects"], 2);
    EXPECT_EQ(s0["backlog_bytes"], 4 * 20000);
    EXPECT_TRUE(s0["lag_ms"].is_number());

    r = run(sync(dir));
    ASSERT_EQ(r.status, 0) << r.err;
    auto report = nlohmann::json::parse(r.out);
    EXPECT_EQ(report["subjects"], 2);
    expect_identical(dir, url(), "a");
    const auto s1 = status(dir);
    EXPECT_EQ(s1["backlog_subjects"], 0);
    EXPECT_TRUE(s1["lag_ms"].is_null());
    EXPECT_TRUE(s1["last_success_ms"].is_number());
    // Every raw file is in the object store, verified on read.
    const ObjectStore store(fleet_test::object_store_config("fleet-sync"));
    for (const auto& row : local_rows(dir, catalogue_concepts()[4])) EXPECT_EQ(sha256_hex(store.get(row[0])), row[0]);

    // Fleet-wide queries.
    r = run(kCli + " fleet subjects --json --central " + q(db_.url()) + " --secrets " + q(pg_env_));
    ASSERT_EQ(r.status, 0) << r.err;
    const auto listed = nlohmann::json::parse(r.out)["subjects"];
    ASSERT_EQ(listed.size(), 2u);
    EXPECT_EQ(listed[0]["station"], "a");
    EXPECT_EQ(listed[0]["captures"], 2);
    r = run(kCli + " fleet show --json --data " + q(dir) + " a/" + std::to_string(listed[1]["id"].get<int>()));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["pseudonym"], listed[1]["pseudonym"]);
    r = run(kCli + " fleet show --data " + q(dir) + " a/999");
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.last_err_line().find("no subject a/999 at the centre"), std::string::npos) << r.err;

    // A rerun sends nothing and changes nothing.
    const int rows_before = central_count(url(), "SELECT count(*) FROM landmarks");
    r = run(sync(dir));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["subjects"], 0);
    EXPECT_EQ(central_count(url(), "SELECT count(*) FROM landmarks"), rows_before);
    // A change (a verdict) makes the subject pending again and travels.
    {
        Catalogue cat(dir);
        const auto caps = cat.records().subject_captures(cat.registry().subjects()[0].id);
        cat.records().set_capture_verdict(caps[0].id, CaptureVerdict::kRejected, "blurred");
    }
    EXPECT_EQ(status(dir)["backlog_subjects"], 1);
    r = run(sync(dir));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(central_count(url(), "SELECT count(*) FROM captures WHERE verdict = 'rejected'"), 1);
    expect_identical(dir, url(), "a");
}

TEST_F(FleetSync, KilledSyncResumesWithoutLossOrDuplicates) {
    const auto dir = tmp_.path() / "a";
    make_station(dir, "a", 12, 1 << 20, 21);
    ASSERT_EQ(run(join(dir, "a")).status, 0);
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        unsetenv("PGPASSFILE");
        const std::string d = dir.string();
        execl(kCli.c_str(), kCli.c_str(), "fleet", "sync", "--once", "--data", d.c_str(), "--json", (char*)nullptr);
        _exit(127);
    }
    // Killed once the first subject is at the centre and before the last (bounded wait).
    bool partial = false;
    for (int i = 0; i < 400 && !partial; ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(25));
        try {
            partial = central_count(url(), "SELECT count(*) FROM subjects") >= 1;
        } catch (const std::exception&) {
        }
    }
    kill(pid, SIGKILL);
    int wstatus = 0;
    waitpid(pid, &wstatus, 0);
    ASSERT_TRUE(partial);
    const int at_kill = central_count(url(), "SELECT count(*) FROM subjects");
    EXPECT_LT(at_kill, 12) << "the sync finished before the kill: make the subjects bigger";
    EXPECT_GT(status(dir)["backlog_subjects"].get<int>(), 0);
    const auto r = run(sync(dir));
    ASSERT_EQ(r.status, 0) << r.err;
    expect_identical(dir, url(), "a");
    EXPECT_EQ(status(dir)["backlog_subjects"], 0);
    EXPECT_EQ(run(kCli + " catalogue check --quick --data " + q(dir)).status, 0);
}

TEST_F(FleetSync, CentreStoppedKeepsTheBacklogAndResumes) {
    const auto dir = tmp_.path() / "a";
    make_station(dir, "a", 2, 4096, 31);
    ASSERT_EQ(run(join(dir, "a")).status, 0);
    pg("stop");
    auto r = run(kCli + " fleet sync --once --data " + q(dir));
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.last_err_line().find("central catalogue"), std::string::npos) << r.err;
    const auto s = status(dir);
    EXPECT_EQ(s["backlog_subjects"], 2);
    EXPECT_NE(s["last_error"].get<std::string>().find("central catalogue"), std::string::npos);
    EXPECT_TRUE(s["last_error_ms"].is_number());
    // The retrying sync waits out the outage: restarted while it backs off.
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        unsetenv("PGPASSFILE");
        const std::string d = dir.string();
        execl(kCli.c_str(), kCli.c_str(), "fleet", "sync", "--retries", "6", "--backoff", "0.5", "--data", d.c_str(),
              (char*)nullptr);
        _exit(127);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1200));
    pg("start");
    int wstatus = 0;
    waitpid(pid, &wstatus, 0);
    EXPECT_TRUE(WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0);
    const auto after = status(dir);
    EXPECT_EQ(after["backlog_subjects"], 0);
    EXPECT_EQ(after["last_error"], "");
    expect_identical(dir, url(), "a");
}

// Another writer holds the catalogue's write lock for the whole pass: the pass fails as busy, the
// code a retry can cure (as every write through the catalogue reports it), not as an I/O error; the
// subject stays pending, and the next pass sends it.
TEST_F(FleetSync, LockedCatalogueIsBusyAndKeepsTheBacklog) {
    const auto dir = tmp_.path() / "a";
    make_station(dir, "a", 1, 4096, 51);
    ASSERT_EQ(run(join(dir, "a")).status, 0);
    sqlite3* writer = nullptr;
    ASSERT_EQ(sqlite3_open((dir / "catalogue.db").c_str(), &writer), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(writer, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr), SQLITE_OK);
    const auto locked = run(kCli + " fleet sync --once --data " + q(dir));
    sqlite3_exec(writer, "ROLLBACK", nullptr, nullptr, nullptr);
    sqlite3_close(writer);
    EXPECT_EQ(locked.status, exit_status(ErrorCode::kBusy)) << locked.err;
    EXPECT_NE(locked.last_err_line().find("facestation: busy: "), std::string::npos) << locked.err;
    EXPECT_NE(locked.last_err_line().find("locked"), std::string::npos) << locked.err;
    EXPECT_EQ(status(dir)["backlog_subjects"], 1);
    const auto r = run(sync(dir));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(status(dir)["backlog_subjects"], 0);
    expect_identical(dir, url(), "a");
}

TEST_F(FleetSync, ErasurePropagatesToTheCentreAndToOtherStations) {
    const auto a = tmp_.path() / "a", b = tmp_.path() / "b";
    make_station(a, "a", 2, 4096, 41);
    make_station(b, "b", 1, 4096, 51);
    ASSERT_EQ(run(join(a, "a")).status, 0);
    ASSERT_EQ(run(join(b, "b")).status, 0);
    ASSERT_EQ(run(sync(a)).status, 0);
    std::int64_t erased_id = 0;
    std::string erased_sha;
    {
        Catalogue cat(a);
        const auto s = cat.registry().subjects()[0];
        erased_id = s.id.value;
        erased_sha = cat.records().subject_captures(s.id)[0].files[0].sha256;
    }
    // Station b holds a copy of a's subject (as a fleet-wide fetch will make: provenance fleet_origin).
    {
        Catalogue cat(b);
        cat.registry().add_subject({"", std::nullopt, SubjectKind::kScanned,
                         nlohmann::json{{"fleet_origin", {{"station", "a"}, {"id", erased_id}}}}.dump()});
    }
    ASSERT_EQ(run(sync(b)).status, 0);
    EXPECT_EQ(central_count(url(), "SELECT count(*) FROM subjects WHERE station = 'b'"), 1);  // the copy stays home
    const ObjectStore store(fleet_test::object_store_config("fleet-sync"));
    EXPECT_TRUE(store.contains(erased_sha));

    auto r = run(kCli + " catalogue erase --yes --data " + q(a) + " " + std::to_string(erased_id));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(status(a)["backlog_tombstones"], 1);
    r = run(sync(a));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["tombstones_sent"], 1);
    EXPECT_EQ(central_count(url(), "SELECT count(*) FROM subjects WHERE station = 'a' AND id = " +
                                       std::to_string(erased_id)),
              0);
    EXPECT_EQ(central_count(url(), "SELECT count(*) FROM subjects WHERE station = 'a'"), 1);
    // The centre's own record of the erasure it did, and the station's (its audit log travels too).
    for (const auto* who : {"central", "a"})
        EXPECT_EQ(central_count(url(), "SELECT count(*) FROM audit_log WHERE action = 'subject.erase' AND station = '" +
                                           std::string(who) + "' AND target_id = " + std::to_string(erased_id)),
                  1)
            << who;
    EXPECT_EQ(central_count(url(), "SELECT count(*) FROM raw_files WHERE sha256 = '" + erased_sha + "'"), 0);
    EXPECT_FALSE(store.contains(erased_sha));
    // No personal data in the tombstone or the audit row: the display name appears nowhere.
    EXPECT_EQ(central_count(url(), "SELECT count(*) FROM audit_log WHERE detail LIKE '%Person%'"), 0);

    r = run(sync(b));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["tombstones_applied"], 1);
    EXPECT_EQ(Catalogue(b).registry().subjects().size(), 1u);
    EXPECT_EQ(status(b)["backlog_tombstones"], 0);  // b's copy's erasure is not sent back
    // Idempotent: again, nothing.
    r = run(sync(b));
    EXPECT_EQ(nlohmann::json::parse(r.out)["tombstones_applied"], 0);
    for (const auto& d : {a, b}) EXPECT_EQ(run(kCli + " catalogue check --data " + q(d)).status, 0);
    expect_identical(a, url(), "a");
}

}  // namespace
}  // namespace facestation::fleet
