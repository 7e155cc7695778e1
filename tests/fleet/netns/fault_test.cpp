// The fleet's faults with several hosts on one machine (tests/fleet/netns/run makes the namespaces and
// runs this inside the ctl host): three stations, each in its own network namespace with its own
// address and an 80 Mbit/s uplink, sync to PostgreSQL and the Ceph cluster, each in theirs, while a
// station's link is cut, PostgreSQL is restarted, or the OSD is stopped and started again. After each:
// nothing acknowledged is lost (each station's subject tables equal its rows at the centre, every
// object's bytes verify and the bucket lists it), nothing is duplicated (the centre's rows per station
// equal the station's; the bucket lists no key that no row names), and `catalogue check` passes on every station and on
// the centre. Every process started is waited for with a bound and killed by its PID past it.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <chrono>
#include <fstream>
#include <set>
#include <sstream>
#include <nlohmann/json.hpp>
#include <iostream>
#include <thread>

#include "../../cli_run.h"
#include "../fleet_compare.h"
#include "../fleet_support.h"
#include "facestation/fleet/object_store.h"
#include "facestation/storage/catalogue.h"

namespace facestation::fleet {
namespace {

using namespace facestation::storage;
namespace testing = facestation::storage::testing;

namespace fs = std::filesystem;
using facestation::testing::CliRun;
using facestation::testing::run_shell;
using Clock = std::chrono::steady_clock;

const std::string kCli = FACESTATION_CLI;
constexpr int kSubjects = 6;                  // per station
constexpr std::size_t kRawBytes = 1536 * 1024;  // per capture (2 a subject): 18 MB a station, ~2 s at 80 Mbit/s

std::string q(const std::string& s) { return "'" + s + "'"; }

// A started command: its PID (ip netns exec execs the command itself, so this is the command's own).
struct Child {
    pid_t pid = -1;
    std::string name;
};

// Starts `argv` without a shell, its output to `log`.
Child spawn(const std::vector<std::string>& argv, const fs::path& log, const std::string& name) {
    const pid_t pid = fork();
    if (pid == 0) {
        const auto fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd >= 0) {
            dup2(fd, 1);
            dup2(fd, 2);
        }
        std::vector<char*> args;
        for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
        args.push_back(nullptr);
        execvp(args[0], args.data());
        _exit(127);
    }
    return {pid, name};
}

// Whether the child is still running (not reaped: wait_for does that).
bool running(const Child& c) {
    siginfo_t info{};
    return waitid(P_PID, static_cast<id_t>(c.pid), &info, WEXITED | WNOHANG | WNOWAIT) == 0 && info.si_pid == 0;
}

// Waits at most `seconds` for the child; past that, SIGKILL by its PID and -1.
int wait_for(const Child& c, double seconds) {
    const auto deadline = Clock::now() + std::chrono::duration<double>(seconds);
    int status = 0;
    while (Clock::now() < deadline) {
        const pid_t r = waitpid(c.pid, &status, WNOHANG);
        if (r == c.pid) return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    kill(c.pid, SIGKILL);
    waitpid(c.pid, &status, 0);
    ADD_FAILURE() << c.name << " (PID " << c.pid << ") did not end within " << seconds << " s; killed";
    return -1;
}

class NetnsFaults : public ::testing::Test {
protected:
    void SetUp() override {
        env_ = fleet_test::cluster();
        if (!env_.count("FACESTATION_NETNS_ID")) GTEST_SKIP() << "not inside tests/fleet/netns/run";
        pg_env_ = env_["FACESTATION_PG_ENV"];
        s3_env_ = env_["FACESTATION_S3_ENV"];
        scripts_ = env_["FACESTATION_FLEET_SCRIPTS"];
        store_url_ = fleet_test::read_env_file(s3_env_).at("FACESTATION_S3_URL");
        bucket_ = "netns-" + std::to_string(getpid()) + "-" + std::to_string(counter_++);
        url_ = db_.url();
        for (int i = 1; i <= 3; ++i) {
            const std::string name = "st" + std::to_string(i);
            const auto dir = tmp_.path() / name;
            make_station(dir, name, i);
            if (::testing::Test::HasFatalFailure()) return;
            const auto r = in(name, kCli + " fleet join --data " + q(dir) + " --central " + q(url_) + " --store " +
                                        q(store_url_) + " --bucket " + bucket_ + " --station " + name + " --secrets " +
                                        q(pg_env_) + " --secrets " + q(s3_env_));
            ASSERT_EQ(r.status, 0) << r.err;
            stations_.push_back({name, dir});
        }
    }
    // A station's catalogue: synthetic subjects with big raw files (the sync faults).
    virtual void make_station(const fs::path& dir, const std::string& name, int i) {
        fleet_compare::make_station(dir, name, kSubjects, kRawBytes, 1000 * counter_ + 100 * i);
    }
    // `cmd` in host `host`'s namespace.
    CliRun in(const std::string& host, const std::string& cmd) {
        return run_shell(tmp_.path(), "ip netns exec " + ns(host) + " env -u PGPASSFILE " + cmd);
    }
    std::string ns(const std::string& host) {
        std::string up = host;
        for (auto& ch : up) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
        return env_.at("FACESTATION_NETNS_" + up);
    }
    // `fleet sync` (retrying) on every station at once.
    std::vector<Child> start_syncs() {
        std::vector<Child> out;
        for (const auto& [name, dir] : stations_)
            out.push_back(spawn({"ip", "netns", "exec", ns(name), "env", "-u", "PGPASSFILE", kCli, "fleet", "sync",
                                 "--retries", "12", "--backoff", "0.5", "--max-backoff", "2", "--data", dir.string()},
                                tmp_.path() / (name + "-sync.log"), name + "'s fleet sync"));
        return out;
    }
    std::int64_t subjects_at_centre(const std::string& station) {
        try {
            return fleet_compare::central_count(url_, "SELECT count(*) FROM subjects WHERE station = '" + station + "'");
        } catch (const std::exception&) {
            return -1;  // the centre is down (the restart test)
        }
    }
    // Waits (bounded) until `station` has at least one subject at the centre; how many then.
    std::int64_t wait_first_subject(const std::string& station) {
        for (int i = 0; i < 1200; ++i) {
            const auto n = subjects_at_centre(station);
            if (n >= 1) return n;
            std::this_thread::sleep_for(std::chrono::milliseconds(25));
        }
        ADD_FAILURE() << "no subject of " << station << " reached the centre within 30 s";
        return 0;
    }
    void script(const std::string& host, const std::string& cmd) {
        const auto r = run_shell(tmp_.path(), "ip netns exec " + ns(host) + " bash " + scripts_ + "/" + cmd);
        ASSERT_EQ(r.status, 0) << cmd << ": " << r.err;
    }
    // Every key of the test's bucket (ListObjectsV2 through curl's SigV4, keys from a 0600 file, never
    // a command line).
    std::set<std::string> list_keys() {
        const auto s3 = fleet_test::read_env_file(s3_env_);
        const auto conf = tmp_.path() / "curl.conf";
        {
            std::ofstream out(conf);
            fs::permissions(conf, fs::perms::owner_read | fs::perms::owner_write);
            out << "user = \"" << s3.at("FACESTATION_S3_ACCESS_KEY") << ":" << s3.at("FACESTATION_S3_SECRET_KEY") << "\"\n";
        }
        std::set<std::string> keys;
        std::string token;
        for (int page = 0; page < 100; ++page) {
            const auto r = run_shell(tmp_.path(), "curl -sf -m 30 -K " + q(conf.string()) +
                                                      " --aws-sigv4 aws:amz:us-east-1:s3 -H 'x-amz-content-sha256: "
                                                      "UNSIGNED-PAYLOAD' " +
                                                      q(store_url_ + "/" + bucket_ + "?list-type=2" + token));
            EXPECT_EQ(r.status, 0) << r.err;
            for (std::size_t at = r.out.find("<Key>"); at != std::string::npos; at = r.out.find("<Key>", at + 5)) {
                const auto end = r.out.find("</Key>", at);
                keys.insert(r.out.substr(at + 5, end - at - 5));
            }
            const auto next = r.out.find("<NextContinuationToken>");
            if (r.status != 0 || next == std::string::npos) break;
            const auto end = r.out.find("</NextContinuationToken>", next);
            std::string t = r.out.substr(next + 23, end - next - 23);
            std::string escaped;
            for (const char ch : t) {
                char buf[4];
                std::snprintf(buf, sizeof buf, "%%%02X", static_cast<unsigned char>(ch));
                escaped += std::isalnum(static_cast<unsigned char>(ch)) ? std::string(1, ch) : std::string(buf);
            }
            token = "&continuation-token=" + escaped;
        }
        fs::remove(conf);
        return keys;
    }
    std::string log(const std::string& station) { return facestation::testing::slurp(tmp_.path() / (station + "-sync.log")); }

    // Nothing lost, nothing duplicated, every catalogue checks.
    void expect_whole() {
        // Raw files are content-addressed: stations holding the same bytes share one row and one object.
        std::set<std::string> local_shas;
        for (const auto& [name, dir] : stations_) {
            SCOPED_TRACE(name);
            // Another pass has nothing left to send.
            auto r = in(name, kCli + " fleet sync --once --json --data " + q(dir));
            ASSERT_EQ(r.status, 0) << r.err;
            EXPECT_EQ(nlohmann::json::parse(r.out)["subjects"], 0) << "a subject was still pending";
            r = in(name, kCli + " fleet status --json --data " + q(dir));
            ASSERT_EQ(r.status, 0) << r.err;
            const auto status = nlohmann::json::parse(r.out);
            EXPECT_EQ(status["backlog_subjects"], 0);
            EXPECT_EQ(status["last_error"], "");
            // Every subject table, row for row (which is also: no row twice, none missing).
            fleet_compare::expect_identical(dir, url_, name);
            EXPECT_EQ(subjects_at_centre(name), static_cast<std::int64_t>(Catalogue(dir).registry().subjects().size()));
            for (const auto& row : fleet_compare::local_rows(dir, catalogue_concepts()[4]))  // raw_files
                local_shas.insert(row[0]);
            r = run_shell(tmp_.path(), kCli + " catalogue check --json --data " + q(dir));
            EXPECT_EQ(r.status, 0) << r.out << r.err;
        }
        const auto local_files = static_cast<std::int64_t>(local_shas.size());
        // Every object's bytes, and exactly as many objects as distinct raw files.
        EXPECT_EQ(fleet_compare::central_count(url_, "SELECT count(*) FROM raw_files"), local_files);
        const ObjectStore store(fleet_test::object_store_config(bucket_));
        pqxx::connection c(url_);
        pqxx::read_transaction tx(c);
        for (const auto& row : tx.exec("SELECT sha256 FROM raw_files"))
            EXPECT_EQ(sha256_hex(store.get(row[0].c_str())), row[0].c_str());
        // Nothing stray, nothing under a second name: every key the bucket lists is a raw file's (or a
        // pool result's). And nothing unlisted: every row's object is in the bucket's listing, not only
        // readable (GET above). A PUT cut by the OSD stop can leave an object written but missing from
        // the bucket index (listings, `bucket stats`, lifecycle and multisite sync would skip it); the
        // uploader decides "already there" by the listing, so its retry PUTs such an object again and
        // the gateway indexes it (ObjectStore::put). The listing here is curl's, not the code's under test.
        std::set<std::string> expected;
        for (const auto& row : tx.exec("SELECT sha256 FROM raw_files")) expected.insert(ObjectStore::key_of(row[0].c_str()));
        // The processing pool's result blobs (meshes, topologies, matrices), when the centre has a pool.
        if (tx.exec1("SELECT to_regclass('public.fleet_job_results') IS NOT NULL")[0].as<bool>())
            for (const auto& row : tx.exec("SELECT object_key, topology_key FROM fleet_job_results"))
                for (int k = 0; k < 2; ++k)
                    if (!row[k].is_null()) expected.insert(ObjectStore::key_of(row[k].c_str()));
        const auto listed = list_keys();
        for (const auto& key : listed) EXPECT_TRUE(expected.count(key)) << key << " is in the bucket but no row names it";
        for (const auto& key : expected)
            EXPECT_TRUE(listed.count(key)) << key << " is readable but missing from the bucket's listing (its index entry)";
        // The centre's own check, with every object read back.
        const auto r = in("ctl", kCli + " catalogue check --json --central " + q(url_) + " --secrets " + q(pg_env_) +
                                     " --secrets " + q(s3_env_) + " --store " + q(store_url_) + " --bucket " + bucket_);
        EXPECT_EQ(r.status, 0) << r.out << r.err;
        if (r.status == 0) {
            EXPECT_EQ(nlohmann::json::parse(r.out)["objects_verified"], local_files);
        }
    }

    static inline int counter_ = 0;
    std::map<std::string, std::string> env_;
    fleet_test::ScratchDatabase db_;
    testing::TempDir tmp_;
    std::vector<std::pair<std::string, fs::path>> stations_;
    std::string pg_env_, s3_env_, scripts_, store_url_, bucket_, url_;
};

TEST_F(NetnsFaults, StationLinkCutMidUpload) {
    auto syncs = start_syncs();
    const auto at_cut = wait_first_subject("st1");
    // The station's end of its link goes down: its routes go, its open connections stall.
    ASSERT_EQ(run_shell(tmp_.path(), "ip -n " + ns("st1") + " link set eth0 down").status, 0);
    EXPECT_LT(at_cut, kSubjects) << "st1 had sent everything before the cut: make its uploads bigger";
    EXPECT_TRUE(running(syncs[0])) << "st1's sync had ended before the cut";
    // While it is cut: a new pass fails at once, its backlog kept, and the other stations carry on.
    const auto cut = in("st1", kCli + " fleet sync --once --data " + q(stations_[0].second));
    EXPECT_NE(cut.status, 0);
    EXPECT_NE(cut.last_err_line().find("unreachable"), std::string::npos) << cut.err;
    std::this_thread::sleep_for(std::chrono::seconds(3));
    const auto during = subjects_at_centre("st1");
    ASSERT_EQ(run_shell(tmp_.path(), "ip -n " + ns("st1") + " link set eth0 up").status, 0);
    EXPECT_LT(during, kSubjects);
    for (const auto& c : syncs) EXPECT_EQ(wait_for(c, 90), 0) << c.name << ":\n" << log(c.name.substr(0, 3));
    std::cout << "st1's sync across the cut:\n" << log("st1");
    expect_whole();
}

TEST_F(NetnsFaults, PostgresRestartedDuringSync) {
    auto syncs = start_syncs();
    wait_first_subject("st1");
    const auto pg_dir = env_["FACESTATION_FLEET_DIR"] + "/pg";
    script("pg", "pg-ctl " + q(pg_dir) + " stop");
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    script("pg", "pg-ctl " + q(pg_dir) + " start");
    for (const auto& c : syncs) EXPECT_EQ(wait_for(c, 90), 0) << c.name << ":\n" << log(c.name.substr(0, 3));
    // At least one station met the outage (a failed pass, retried).
    bool retried = false;
    for (const auto& [name, dir] : stations_) retried |= log(name).find("sync failed, retrying") != std::string::npos;
    EXPECT_TRUE(retried) << "no station noticed the restart";
    expect_whole();
}

TEST_F(NetnsFaults, OsdStoppedAndRestartedDuringSync) {
    auto syncs = start_syncs();
    wait_first_subject("st1");
    const auto ceph_dir = env_["FACESTATION_CEPH_DIR"];
    script("ceph", "ceph-osd " + q(ceph_dir) + " stop");
    std::this_thread::sleep_for(std::chrono::seconds(2));
    script("ceph", "ceph-osd " + q(ceph_dir) + " start");
    for (const auto& c : syncs) EXPECT_EQ(wait_for(c, 120), 0) << c.name << ":\n" << log(c.name.substr(0, 3));
    bool retried = false;
    for (const auto& [name, dir] : stations_) retried |= log(name).find("sync failed, retrying") != std::string::npos;
    EXPECT_TRUE(retried) << "no station noticed the OSD stop";
    expect_whole();
}

// The processing pool across hosts: st1..st3 each hold one simulated enrolment (two poses, the same
// bytes: made once per CLI build and copied), and submit it; worker w1 takes a job and is SIGKILLed
// in the middle of it; its lease expires and w2, on another host, does every job. Each job's effect
// happens exactly once (done, one result set of distinct rows; the killed one in two attempts, by
// w2), every station's next sync applies its results, and everything checks.
class NetnsWorkers : public NetnsFaults {
protected:
    static void SetUpTestSuite() {
        const auto env = fleet_test::read_env_file(std::getenv("FACESTATION_FLEET_ENV") ? std::getenv("FACESTATION_FLEET_ENV") : "");
        if (!env.count("FACESTATION_BUILD_DIR")) return;
        const auto stamp = fs::last_write_time(kCli).time_since_epoch().count();
        enrolled_ = fs::path(env.at("FACESTATION_BUILD_DIR")) / ("fleet-netns-enrolment-" + std::to_string(stamp));
        if (fs::exists(enrolled_ / "catalogue.db")) return;
        for (const auto& e : fs::directory_iterator(enrolled_.parent_path()))  // made by an older CLI
            if (e.path().filename().string().rfind("fleet-netns-enrolment-", 0) == 0) fs::remove_all(e.path());
        const auto building = fs::path(enrolled_.string() + ".tmp-" + std::to_string(getpid()));
        fs::remove_all(building);
        const auto r = run_shell(enrolled_.parent_path(), kCli + " enrol --sim --poses neutral,joy --no-process --behaviour still "
                                                                 "--subject-seed 7 --json --data " + q(building.string()));
        if (r.status != 0) {
            enrol_error_ = "enrol --sim failed: " + r.last_err_line();
            return;
        }
        std::error_code ec;
        fs::rename(building, enrolled_, ec);
        if (ec) fs::remove_all(building);
    }
    void make_station(const fs::path& dir, const std::string&, int) override {
        ASSERT_TRUE(enrol_error_.empty()) << enrol_error_;
        ASSERT_TRUE(fs::exists(enrolled_ / "catalogue.db")) << "no enrolment";
        fs::copy(enrolled_, dir, fs::copy_options::recursive);
    }
    std::string worker_cmd(const std::string& name) {
        return kCli + " worker --central " + url_ + " --store " + store_url_ + " --bucket " + bucket_ + " --secrets " +
               pg_env_ + " --secrets " + s3_env_ + " --name " + name + " --lease-ms 2000 --json";
    }
    Child spawn_worker(const std::string& name, const std::string& extra) {
        std::vector<std::string> argv = {"ip", "netns", "exec", ns(name), "env", "-u", "PGPASSFILE"};
        std::istringstream words(worker_cmd(name) + extra);
        for (std::string w; words >> w;) argv.push_back(w);
        return spawn(argv, tmp_.path() / (name + ".log"), name + "'s worker");
    }
    std::string central_text(const std::string& sql) {
        pqxx::connection c(url_);
        pqxx::read_transaction tx(c);
        const auto r = tx.exec1(sql);
        return r[0].is_null() ? "" : r[0].as<std::string>();
    }
    static inline fs::path enrolled_;
    static inline std::string enrol_error_;
};

TEST_F(NetnsWorkers, WorkerKilledMidJobAndEveryJobRunsOnce) {
    std::vector<std::string> jobs;
    for (const auto& [name, dir] : stations_) {
        const auto code = Catalogue(dir).registry().subjects().at(0).pseudonym;
        const auto r = in(name, kCli + " fleet submit --json --data " + q(dir) + " " + code);
        ASSERT_EQ(r.status, 0) << r.err;
        jobs.push_back(std::to_string(nlohmann::json::parse(r.out)["jobs"][0]["job"].get<std::int64_t>()));
    }
    // w1 takes a job (bounded wait), is killed in the middle of it, by its PID, in its namespace.
    const auto w1 = spawn_worker("w1", "");
    std::string held;
    for (int i = 0; i < 1200 && held.empty(); ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(25));
        try {
            held = central_text("SELECT min(id)::text FROM fleet_jobs WHERE state = 'leased' AND lease_owner = 'w1'");
        } catch (const std::exception&) {
        }
    }
    ASSERT_FALSE(held.empty()) << "w1 took no job within 30 s:\n" << facestation::testing::slurp(tmp_.path() / "w1.log");
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    kill(w1.pid, SIGKILL);
    EXPECT_EQ(wait_for(w1, 10), 128 + SIGKILL);
    EXPECT_EQ(central_text("SELECT state || ' ' || lease_owner FROM fleet_jobs WHERE id = " + held), "leased w1");
    // w2, on its own host, drains the queue: the expired lease's job among them.
    const auto w2 = spawn_worker("w2", " --once");
    EXPECT_EQ(wait_for(w2, 150), 0) << facestation::testing::slurp(tmp_.path() / "w2.log");
    for (const auto& job : jobs) {
        SCOPED_TRACE("job " + job);
        EXPECT_EQ(central_text("SELECT state FROM fleet_jobs WHERE id = " + job), "done");
        // One result set, no row twice: 2 meshes and 1 matrix, each (kind, capture, pose) once.
        EXPECT_EQ(central_text("SELECT count(*)::text FROM fleet_job_results WHERE job_id = " + job), "3");
        EXPECT_EQ(central_text("SELECT count(DISTINCT (kind, coalesce(capture_id, 0), pose))::text FROM fleet_job_results "
                               "WHERE job_id = " + job),
                  "3");
    }
    EXPECT_EQ(central_text("SELECT attempts || ' ' || lease_owner FROM fleet_jobs WHERE id = " + held), "2 w2");
    // Each station applies its results once.
    for (const auto& [name, dir] : stations_) {
        auto r = in(name, kCli + " fleet sync --once --json --data " + q(dir));
        ASSERT_EQ(r.status, 0) << r.err;
        EXPECT_EQ(nlohmann::json::parse(r.out)["results_applied"], 1) << name;
        EXPECT_EQ(Catalogue(dir).info().displacements, 1) << name;
    }
    expect_whole();
}

}  // namespace
}  // namespace facestation::fleet
