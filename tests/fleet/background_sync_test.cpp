// The uploader in the background against the fixture's PostgreSQL server and Ceph
// gateway: BackgroundSync backs off (bounded, capped) while the centre does not answer, ignores
// wake-ups meanwhile, stops within its budget and sends the backlog once the centre is back; an
// enrolment on a joined station reaches the centre with no `fleet sync` (and another station animates
// it, textured from the object store, as its own station does); with the centre unreachable
// the enrolment still completes locally, `fleet status` shows the error and the backlog, and the
// live station (`serve`) sends it once the station is joined to a centre that answers.
// The centre is made unreachable by pointing the station at a port nothing listens on, not by
// stopping the shared server.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <nlohmann/json.hpp>
#include <pqxx/pqxx>
#include <thread>

#include "../cli_run.h"
#include "../processing/test_data.h"
#include "../storage/test_support.h"
#include "facestation/core/atomic_file.h"
#include "facestation/fleet/background_sync.h"
#include "facestation/fleet/fleet_sync.h"
#include "facestation/storage/catalogue.h"
#include "fleet_support.h"

namespace facestation::fleet {
namespace {

using namespace facestation::storage;
namespace testing = facestation::storage::testing;

namespace fs = std::filesystem;
using facestation::testing::CliRun;
using facestation::testing::run_shell;
using Clock = std::chrono::steady_clock;

const std::string kCli = FACESTATION_CLI;
const std::string kNowhere = "postgresql://facestation@127.0.0.1:1/fleet";  // nothing listens on port 1
std::string q(const std::string& s) { return "'" + s + "'"; }

nlohmann::json last_json(const std::string& out) {
    std::istringstream in(out);
    std::string line, last;
    while (std::getline(in, line))
        if (!line.empty()) last = line;
    return nlohmann::json::parse(last);
}

class BackgroundSyncTest : public ::testing::Test {
protected:
    void SetUp() override {
        std::tie(pg_env_, s3_env_, store_url_) = fleet_test::cluster_files();
    }
    CliRun run(const std::string& cmd) { return run_shell(tmp_.path(), "env -u PGPASSFILE " + cmd); }
    FleetConfig config(const std::string& station) {
        FleetConfig c;
        c.central = db_.url();
        c.store = store_url_;
        c.bucket = "fleet-background";
        c.station = station;
        c.secrets = {pg_env_, s3_env_};
        return c;
    }
    std::string join(const fs::path& dir, const std::string& station) {
        const auto c = config(station);
        return kCli + " fleet join --data " + q(dir) + " --central " + q(c.central) + " --store " + q(c.store) + " --bucket " +
               c.bucket + " --station " + station + " --secrets " + q(pg_env_) + " --secrets " + q(s3_env_);
    }
    // The station keeps its configuration but its centre stops answering (a cut link, a wrong address).
    static void point_at_nowhere(const fs::path& dir) {
        auto j = nlohmann::json::parse(testing::slurp(fleet_config_path(dir)));
        j["central"] = kNowhere;
        write_file_atomically(fleet_config_path(dir), j.dump(2) + "\n");
    }
    int central_count(const std::string& sql) {
        setenv("PGPASSFILE", fleet_test::read_env_file(pg_env_).at("PGPASSFILE").c_str(), 1);
        pqxx::connection c(db_.url());
        pqxx::read_transaction tx(c);
        return tx.exec1(sql)[0].as<int>();
    }
    // Polls `done` every 200 ms for at most `limit`.
    static bool wait_for(std::chrono::seconds limit, const std::function<bool()>& done) {
        const auto end = Clock::now() + limit;
        while (Clock::now() < end) {
            if (done()) return true;
            std::this_thread::sleep_for(std::chrono::milliseconds(200));
        }
        return done();
    }

    fleet_test::ScratchDatabase db_;
    testing::TempDir tmp_;
    std::string pg_env_, s3_env_, store_url_;
};

TEST_F(BackgroundSyncTest, BacksOffWhileTheCentreIsAwayAndSendsWhenItIsBack) {
    const auto dir = tmp_.path() / "a";
    {
        Catalogue cat(dir, testing::create_options());
        const auto s = cat.registry().add_subject({"", "Person 1"});
        const auto session = cat.records().open_session({s, "a", "op", SessionMode::kOperator, std::nullopt});
        cat.records().add_capture(testing::synthetic_capture(session, "neutral", 1, 5, 2048));
    }
    join_fleet(dir, config("a"));
    point_at_nowhere(dir);

    BackgroundSyncOptions o;
    o.first_backoff = std::chrono::milliseconds(50);
    o.max_backoff = std::chrono::milliseconds(400);
    o.final_pass_budget = std::chrono::seconds(15);
    std::vector<std::string> lines;
    std::mutex lines_mutex;
    o.log = [&](const std::string& l) {
        std::lock_guard lock(lines_mutex);
        lines.push_back(l);
    };
    const auto start = Clock::now();
    BackgroundSync sync(dir, o);
    ASSERT_TRUE(sync.active());
    // Wake-ups during the backoff (a station capturing fast) add no passes.
    for (int i = 0; i < 2000; ++i) {
        sync.wake();
        std::this_thread::sleep_for(std::chrono::microseconds(1000));
    }
    const auto state = sync.state();
    const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
    // 50 + 100 + 200 + 400 ms, then every 400 ms (the cap): about 4 + (s - 0.75) / 0.4 passes.
    const double most = 4 + (seconds - 0.75) / 0.4 + 2;
    EXPECT_GE(state.failures, 4) << seconds << " s";
    EXPECT_LE(state.failures, most) << seconds << " s";
    EXPECT_EQ(state.consecutive_failures, state.failures);
    EXPECT_NE(state.last_error.find("central catalogue"), std::string::npos) << state.last_error;
    EXPECT_GT(state.next_retry_ms, 0);
    {
        std::lock_guard lock(lines_mutex);
        EXPECT_EQ(lines.size(), 1u) << "one line per distinct failure, not one per pass";
    }
    // The failure is where `fleet status` looks; the backlog is kept.
    const auto status = fleet_status(dir);
    EXPECT_EQ(status.backlog_subjects, 1);
    EXPECT_NE(status.last_error.find("central catalogue"), std::string::npos);
    // stop(): one final attempt, bounded.
    const auto stop_start = Clock::now();
    sync.stop();
    EXPECT_LT(Clock::now() - stop_start, o.final_pass_budget + std::chrono::seconds(1));
    EXPECT_FALSE(sync.state().running);

    // The centre back (the station joined again to the right address): the backlog drains on its own.
    join_fleet(dir, config("a"));
    BackgroundSync again(dir);
    EXPECT_TRUE(wait_for(std::chrono::seconds(30), [&] { return fleet_status(dir).backlog_subjects == 0; }));
    again.stop();
    EXPECT_EQ(central_count("SELECT count(*) FROM captures WHERE station = 'a'"), 1);
    EXPECT_EQ(fleet_status(dir).last_error, "");
    EXPECT_GE(again.state().passes, 1);

    // Not joined, or turned off: no thread.
    EXPECT_FALSE(BackgroundSync(tmp_.path() / "nowhere").active());
    BackgroundSyncOptions off;
    off.enabled = false;
    EXPECT_FALSE(BackgroundSync(dir, off).active());
}

TEST_F(BackgroundSyncTest, EnrolmentReachesTheCentreWithoutFleetSync) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto dir = tmp_.path() / "st";
    ASSERT_EQ(run(kCli + " catalogue init --data " + q(dir)).status, 0);
    ASSERT_EQ(run(join(dir, "st-1")).status, 0);
    const auto r = run(kCli + " enrol --sim --subject-seed 3 --poses neutral,joy --json --data " + q(dir));
    ASSERT_EQ(r.status, 0) << r.err;
    const auto summary = last_json(r.out);
    EXPECT_EQ(summary["processed"], true);
    EXPECT_GE(summary["fleet_sync"]["passes"].get<int>(), 1);
    EXPECT_EQ(summary["fleet_sync"]["last_error"], "");
    // Nothing else runs after enrol: its own passes (the final one at exit) put the subject there,
    // captures and the processing's matrices.
    EXPECT_TRUE(wait_for(std::chrono::seconds(20), [&] {
        return central_count("SELECT count(*) FROM captures WHERE station = 'st-1' AND verdict = 'accepted'") >= 2 &&
               central_count("SELECT count(*) FROM displacements WHERE station = 'st-1' AND pose = 'joy'") == 1;
    }));
    const auto status = run(kCli + " fleet status --json --data " + q(dir));
    ASSERT_EQ(status.status, 0);
    EXPECT_EQ(nlohmann::json::parse(status.out)["backlog_subjects"], 0);

    // Another station of the fleet animates it, textured from the object store: the same picture as
    // the enrolling station's own (the images verified by their SHA-256 on the way).
    const auto other = tmp_.path() / "other";
    ASSERT_EQ(run(kCli + " catalogue init --data " + q(other)).status, 0);
    ASSERT_EQ(run(join(other, "st-other")).status, 0);
    const auto id = summary["subject_id"].get<std::int64_t>();
    auto a = run(kCli + " animate --subject st-1/" + std::to_string(id) + " --pose joy --to 0.7 --out " + q(tmp_.path() / "centre.png") +
                 " --json --data " + q(other));
    ASSERT_EQ(a.status, 0) << a.err;
    EXPECT_EQ(last_json(a.out)["fleet_origin"]["station"], "st-1");
    a = run(kCli + " animate --subject " + std::to_string(id) + " --pose joy --to 0.7 --out " + q(tmp_.path() / "local.png") + " --data " + q(dir));
    ASSERT_EQ(a.status, 0) << a.err;
    // Equal bytes: an untextured render (no images from the store) would differ in every face pixel.
    EXPECT_EQ(testing::slurp(tmp_.path() / "centre.png"), testing::slurp(tmp_.path() / "local.png"));

    // A station that has not joined: --central alone gives an untextured picture and says why;
    // with --store and --bucket (and the store's keys in --secrets) the same picture again.
    const auto loose = tmp_.path() / "loose";
    ASSERT_EQ(run(kCli + " catalogue init --data " + q(loose)).status, 0);
    const std::string from_centre = " --subject st-1/" + std::to_string(id) + " --pose joy --to 0.7 --data " + q(loose) +
                                    " --central " + q(db_.url()) + " --secrets " + q(pg_env_);
    a = run(kCli + " animate" + from_centre + " --out " + q(tmp_.path() / "bare.png"));
    ASSERT_EQ(a.status, 0) << a.err;
    EXPECT_NE(a.err.find("no texture for"), std::string::npos) << a.err;
    EXPECT_NE(testing::slurp(tmp_.path() / "bare.png"), testing::slurp(tmp_.path() / "local.png"));
    a = run(kCli + " animate" + from_centre + " --secrets " + q(s3_env_) + " --store " + q(store_url_) +
            " --bucket fleet-background --out " + q(tmp_.path() / "loose.png"));
    ASSERT_EQ(a.status, 0) << a.err;
    EXPECT_EQ(testing::slurp(tmp_.path() / "loose.png"), testing::slurp(tmp_.path() / "local.png"));
    a = run(kCli + " animate" + from_centre + " --store ftp://x --out " + q(tmp_.path() / "bad.png"));
    EXPECT_NE(a.status, 0);
    EXPECT_NE(a.last_err_line().find("--store must be an http:// or https:// URL"), std::string::npos) << a.err;
}

TEST_F(BackgroundSyncTest, EnrolmentWithTheCentreDownCompletesAndServeSendsItLater) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto dir = tmp_.path() / "st";
    ASSERT_EQ(run(kCli + " catalogue init --data " + q(dir)).status, 0);
    ASSERT_EQ(run(join(dir, "st-2")).status, 0);
    point_at_nowhere(dir);
    auto r = run(kCli + " enrol --sim --subject-seed 5 --poses neutral --no-process --json --data " + q(dir));
    ASSERT_EQ(r.status, 0) << r.err;
    const auto summary = last_json(r.out);
    EXPECT_EQ(summary["step"], "processing_queued");
    EXPECT_NE(summary["fleet_sync"]["last_error"].get<std::string>().find("central catalogue"), std::string::npos);
    EXPECT_NE(r.err.find("fleet sync failed"), std::string::npos) << r.err;
    auto s = run(kCli + " fleet status --json --data " + q(dir));
    auto status = nlohmann::json::parse(s.out);
    EXPECT_EQ(status["backlog_subjects"], 1);
    EXPECT_NE(status["last_error"].get<std::string>().find("central catalogue"), std::string::npos);

    // --no-fleet-sync: the live station leaves the backlog alone even with the centre back.
    ASSERT_EQ(run(join(dir, "st-2")).status, 0);
    const auto serve = [&](bool sync) {
        const pid_t pid = fork();
        if (pid == 0) {
            unsetenv("PGPASSFILE");
            const std::string d = dir.string(), log = (tmp_.path() / (sync ? "serve.log" : "serve-off.log")).string();
            const int fd = ::open(log.c_str(), O_CREAT | O_WRONLY | O_TRUNC, 0644);
            dup2(fd, 1);
            dup2(fd, 2);
            if (sync) execl(kCli.c_str(), kCli.c_str(), "serve", "--sim", "--port", "0", "--data", d.c_str(), (char*)nullptr);
            else execl(kCli.c_str(), kCli.c_str(), "serve", "--sim", "--port", "0", "--no-fleet-sync", "--data", d.c_str(), (char*)nullptr);
            _exit(127);
        }
        return pid;
    };
    const auto stop = [](pid_t pid) {
        kill(pid, SIGTERM);
        int wstatus = 0;
        waitpid(pid, &wstatus, 0);
        return WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : -1;
    };
    const auto captures = [&] { return central_count("SELECT count(*) FROM captures WHERE station = 'st-2'"); };
    pid_t pid = serve(false);
    ASSERT_GT(pid, 0);
    std::this_thread::sleep_for(std::chrono::seconds(3));
    EXPECT_EQ(captures(), 0);
    EXPECT_EQ(stop(pid), 0);
    // With the uploader: the backlog reaches the centre while the station idles.
    pid = serve(true);
    ASSERT_GT(pid, 0);
    EXPECT_TRUE(wait_for(std::chrono::seconds(60), [&] { return captures() >= 1; })) << testing::slurp(tmp_.path() / "serve.log");
    EXPECT_EQ(stop(pid), 0);
    s = run(kCli + " fleet status --json --data " + q(dir));
    status = nlohmann::json::parse(s.out);
    EXPECT_EQ(status["backlog_subjects"], 0);
    EXPECT_EQ(status["last_error"], "");
}

}  // namespace
}  // namespace facestation::fleet
