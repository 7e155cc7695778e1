// The fleet's processing pool end to end against the fixture's PostgreSQL server and Ceph gateway, on
// one simulated subject enrolled once (`enrol --sim --no-process`, two poses): a worker's meshes and
// matrices are byte for byte those of local `facestation process`, and `fleet sync` stores them at the
// station; submitting twice gives one job; a SIGKILLed worker's lease expires and another worker
// finishes the job with one result set; a job that fails every time is dead after max_attempts with
// its error; two workers never hold the same job; SIGTERM finishes or releases a job; an erasure
// removes the subject's jobs and result blobs at the centre, also while a worker runs its job (the
// worker then stores nothing); the station's own queued job for the subject is closed when the pool's
// results arrive; bad arguments give one-line errors. And the lease protocol on the queue alone: a
// taken-over lease cannot commit, an expiry on the last attempt buries the job; and result blobs are
// removed only when no row names them and no completion holds them. Besides, the sync's objects-first
// part on this fixture's station: an object the bucket index lacks is sent again.
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "../cli_run.h"
#include "../storage/test_support.h"
#include "facestation/capture/processing_jobs.h"
#include "facestation/fleet/fleet_jobs.h"
#include "facestation/storage/catalogue.h"
#include "facestation/storage/sha256.h"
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

// sha256 of each result blob a station's catalogue holds, by (table, capture or pose, level).
std::map<std::string, std::string> result_blobs(const fs::path& dir) {
    sqlite3* db = nullptr;
    sqlite3_open_v2((dir / "catalogue.db").c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
    std::map<std::string, std::string> out;
    const auto collect = [&](const std::string& sql, const std::string& prefix) {
        sqlite3_stmt* st = nullptr;
        EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sql;
        while (sqlite3_step(st) == SQLITE_ROW) {
            const auto* p = static_cast<const char*>(sqlite3_column_blob(st, 1));
            out[prefix + reinterpret_cast<const char*>(sqlite3_column_text(st, 0))] =
                sha256_hex(std::string(p ? p : "", static_cast<std::size_t>(sqlite3_column_bytes(st, 1))));
        }
        sqlite3_finalize(st);
    };
    collect("SELECT capture_id || '/' || level, vertices FROM meshes", "mesh ");
    collect("SELECT m.capture_id || '/' || m.level, t.blob FROM meshes m JOIN mesh_topologies t ON t.id = m.topology_id", "topology ");
    collect("SELECT pose, blob FROM displacements", "matrix ");
    sqlite3_close(db);
    return out;
}

int central_count(const std::string& url, const std::string& sql) {
    pqxx::connection c(url);
    pqxx::read_transaction tx(c);
    return tx.exec1(sql)[0].as<int>();
}

std::string central_text(const std::string& url, const std::string& sql) {
    pqxx::connection c(url);
    pqxx::read_transaction tx(c);
    const auto r = tx.exec1(sql);
    return r[0].is_null() ? "" : r[0].as<std::string>();
}

class FleetWorker : public ::testing::Test {
protected:
    // One enrolment (the simulator is the slow part) for every test process of this build, kept beside
    // the cluster's settings file under the CLI binary's modification time, made in a temporary folder
    // and renamed into place when complete; each test copies it.
    static void SetUpTestSuite() {
        const char* env = std::getenv("FACESTATION_FLEET_ENV");
        if (!env) return;
        const auto stamp = fs::last_write_time(kCli).time_since_epoch().count();
        enrolled_ = fs::path(env).parent_path() / ("fleet-worker-enrolment-" + std::to_string(stamp));
        if (fs::exists(enrolled_ / "station" / "catalogue.db")) return;
        for (const auto& e : fs::directory_iterator(enrolled_.parent_path()))  // made by an older CLI
            if (e.path().filename().string().rfind("fleet-worker-enrolment-", 0) == 0) fs::remove_all(e.path());
        const auto building = fs::path(enrolled_.string() + ".tmp-" + std::to_string(getpid()));
        fs::remove_all(building);
        fs::create_directories(building);
        const auto r = run_shell(building, kCli + " enrol --sim --poses neutral,joy --no-process --behaviour still "
                                                  "--subject-seed 7 --json --data " + q((building / "station").string()));
        if (r.status != 0) {
            enrol_error_ = "enrol --sim failed: " + r.last_err_line();
            return;
        }
        std::error_code ec;
        fs::rename(building, enrolled_, ec);
        if (ec) fs::remove_all(building);  // another process won the race: its copy is the same
    }

    void SetUp() override {
        ASSERT_TRUE(enrol_error_.empty()) << enrol_error_;
        ASSERT_TRUE(fs::exists(enrolled_ / "station" / "catalogue.db")) << "no enrolment (FACESTATION_FLEET_ENV unset?)";
        auto cluster = fleet_test::cluster();
        pg_env_ = cluster["FACESTATION_PG_ENV"];
        s3_env_ = cluster["FACESTATION_S3_ENV"];
        store_url_ = fleet_test::read_env_file(s3_env_).at("FACESTATION_S3_URL");
        bucket_ = "fleet-work-" + std::to_string(getpid()) + "-" + std::to_string(counter_++);
        station_ = tmp_.path() / "a";
        fs::copy(enrolled_ / "station", station_, fs::copy_options::recursive);
        {
            Catalogue cat(station_);
            code_ = cat.registry().subjects().at(0).pseudonym;
            subject_ = cat.registry().subjects().at(0).id.value;
        }
        const auto r = run(kCli + " fleet join --data " + q(station_) + " --central " + q(db_.url()) + " --store " + q(store_url_) +
                           " --bucket " + bucket_ + " --station a --secrets " + q(pg_env_) + " --secrets " + q(s3_env_));
        ASSERT_EQ(r.status, 0) << r.err;
    }
    CliRun run(const std::string& cmd) { return run_shell(tmp_.path(), "env -u PGPASSFILE " + cmd); }
    std::string worker_args(const std::string& name) const {
        return " worker --central " + q(db_.url()) + " --store " + q(store_url_) + " --bucket " + bucket_ + " --secrets " + q(pg_env_) +
               " --secrets " + q(s3_env_) + " --name " + name;
    }
    nlohmann::json submit(const std::string& extra = "") {
        const auto r = run(kCli + " fleet submit --json --data " + q(station_) + " " + code_ + extra);
        EXPECT_EQ(r.status, 0) << r.err;
        return r.status == 0 ? nlohmann::json::parse(r.out)["jobs"][0] : nlohmann::json{};
    }
    std::string url() {
        setenv("PGPASSFILE", fleet_test::read_env_file(pg_env_).at("PGPASSFILE").c_str(), 1);
        return db_.url();
    }
    // Polls (every 20 ms, at most 30 s) until `sql` gives `expected`; a failed query counts as not yet.
    bool wait_for_central(const std::string& sql, const std::string& expected) {
        for (int i = 0; i < 1500; ++i) {
            try {
                if (central_text(url(), sql) == expected) return true;
            } catch (const std::exception&) {
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
        }
        return false;
    }
    // A worker process started in the background (its JSON report in OUT.json).
    pid_t spawn_worker(const std::string& name, const std::string& extra) {
        const pid_t pid = fork();
        if (pid == 0) {
            const std::string cmd = "exec env -u PGPASSFILE " + kCli + worker_args(name) + extra + " --json >" +
                                    q((tmp_.path() / (name + ".json")).string()) + " 2>" + q((tmp_.path() / (name + ".err")).string());
            execl("/bin/sh", "sh", "-c", cmd.c_str(), (char*)nullptr);
            _exit(127);
        }
        return pid;
    }
    nlohmann::json report_of(const std::string& name) {
        return nlohmann::json::parse(facestation::testing::slurp(tmp_.path() / (name + ".json")), nullptr, false);
    }

    static inline fs::path enrolled_;
    static inline std::string enrol_error_;
    static inline int counter_ = 0;
    fleet_test::ScratchDatabase db_;
    testing::TempDir tmp_;
    fs::path station_;
    std::string pg_env_, s3_env_, store_url_, bucket_, code_;
    std::int64_t subject_ = 0;
};

TEST_F(FleetWorker, ResultsEqualLocalProcessingByteForByteAndReachTheStation) {
    // The same subject processed locally, in a copy of the station.
    const auto local = tmp_.path() / "local";
    fs::copy(station_, local, fs::copy_options::recursive);
    fs::remove(local / "fleet.json");
    auto r = run(kCli + " process --data " + q(local));
    ASSERT_EQ(r.status, 0) << r.err;
    const auto expected = result_blobs(local);
    ASSERT_EQ(expected.size(), 5u);  // 2 meshes, their topologies, 1 matrix
    EXPECT_TRUE(result_blobs(station_).empty());
    // `enrol --no-process` left the station a queued job for the subject.
    const auto queued_here = [&] {
        storage::CatalogueOptions ro;
        ro.read_only = true;
        std::vector<Job> out;
        for (const auto& j : Catalogue(station_, ro).job_queue().jobs())
            if (j.kind == "process_subject" && j.subject == SubjectId(subject_) && j.state == JobState::kQueued) out.push_back(j);
        return out;
    };
    const auto local_jobs = queued_here();
    ASSERT_EQ(local_jobs.size(), 1u);

    // Submitted twice while queued: one job.
    const auto first = submit();
    EXPECT_TRUE(first["created"].get<bool>());
    const auto again = submit();
    EXPECT_FALSE(again["created"].get<bool>());
    EXPECT_EQ(again["job"], first["job"]);
    const auto job = first["job"].get<std::int64_t>();
    EXPECT_EQ(central_count(url(), "SELECT count(*) FROM subjects WHERE station = 'a'"), 1);  // synced first

    r = run(kCli + worker_args("w1") + " --once --json");
    ASSERT_EQ(r.status, 0) << r.err;
    const auto report = nlohmann::json::parse(r.out);
    EXPECT_EQ(report["done"], 1);
    EXPECT_EQ(central_text(url(), "SELECT state FROM fleet_jobs WHERE id = " + std::to_string(job)), "done");
    EXPECT_EQ(central_count(url(), "SELECT count(*) FROM fleet_job_results WHERE job_id = " + std::to_string(job)), 3);

    // The worker's blobs in the object store are the local bytes.
    const ObjectStore store(fleet_test::object_store_config(bucket_));
    std::set<std::string> expected_hashes;
    for (const auto& [key, sha] : expected) expected_hashes.insert(sha);
    {
        pqxx::connection c(url());
        pqxx::read_transaction tx(c);
        for (const auto& row : tx.exec("SELECT object_key, coalesce(topology_key, '') FROM fleet_job_results")) {
            for (int k = 0; k < 2; ++k) {
                const auto key = row[k].as<std::string>();
                if (key.empty()) continue;
                EXPECT_TRUE(expected_hashes.count(key)) << key;
                EXPECT_EQ(sha256_hex(store.get(key)), key);
            }
        }
    }
    // Status shows the job; sync stores its results here, byte for byte the local ones.
    r = run(kCli + " fleet status --json --data " + q(station_));
    ASSERT_EQ(r.status, 0) << r.err;
    const auto status = nlohmann::json::parse(r.out);
    ASSERT_EQ(status["jobs"].size(), 1u);
    EXPECT_EQ(status["jobs"][0]["state"], "done");
    EXPECT_EQ(status["jobs"][0]["results"], 3);
    r = run(kCli + " fleet sync --once --json --data " + q(station_));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["results_applied"], 1);
    EXPECT_EQ(result_blobs(station_), expected);
    // The pool ran the station's queued job: it is done, the audit log says so, and `process` has
    // nothing left to run.
    EXPECT_TRUE(queued_here().empty());
    {
        storage::CatalogueOptions ro;
        ro.read_only = true;
        const Catalogue cat(station_, ro);
        bool done = false;
        for (const auto& j : cat.job_queue().jobs()) done |= j.id == local_jobs[0].id && j.state == JobState::kDone;
        EXPECT_TRUE(done);
        bool audited = false;
        for (const auto& e : cat.audit().audit_log(1000))
            audited |= e.action == "job.done" && e.target_id == local_jobs[0].id.value && e.actor == "fleet:a";
        EXPECT_TRUE(audited) << "no job.done audit entry for job " << local_jobs[0].id.value;
    }
    r = run(kCli + " process --json --data " + q(station_));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(nlohmann::json::parse(r.out)["jobs"].empty()) << r.out;
    // The outbox sent the new results up in the same pass; a second sync applies nothing again.
    EXPECT_EQ(central_count(url(), "SELECT count(*) FROM displacements WHERE station = 'a'"), 1);
    r = run(kCli + " fleet sync --once --json --data " + q(station_));
    EXPECT_EQ(nlohmann::json::parse(r.out)["results_applied"], 0);
    EXPECT_EQ(run(kCli + " catalogue check --quick --data " + q(station_)).status, 0);

    // Erasure: the subject's jobs, results and result blobs leave the centre.
    std::vector<std::string> vertex_keys;
    {
        pqxx::connection c(url());
        pqxx::read_transaction tx(c);
        for (const auto& row : tx.exec("SELECT object_key FROM fleet_job_results")) vertex_keys.push_back(row[0].as<std::string>());
    }
    r = run(kCli + " catalogue erase --yes --data " + q(station_) + " " + std::to_string(subject_));
    ASSERT_EQ(r.status, 0) << r.err;
    ASSERT_EQ(run(kCli + " fleet sync --once --data " + q(station_)).status, 0);
    EXPECT_EQ(central_count(url(), "SELECT count(*) FROM fleet_jobs"), 0);
    EXPECT_EQ(central_count(url(), "SELECT count(*) FROM fleet_job_results"), 0);
    for (const auto& key : vertex_keys) EXPECT_FALSE(store.contains(key)) << key;
}

// The subject erased while a worker runs its job: the worker is frozen (SIGSTOP) in the middle of the
// job while the station erases the subject and sends the tombstone, then resumed. Its completion finds
// the job gone, so it stores no result blob; nothing of the subject stays in the bucket.
TEST_F(FleetWorker, ErasureWhileItsJobRunsLeavesNoResultBlob) {
    const auto job = std::to_string(submit()["job"].get<std::int64_t>());
    const pid_t w = spawn_worker("we", " --once");
    const bool leased = wait_for_central("SELECT state FROM fleet_jobs WHERE id = " + job, "leased");
    if (!leased) kill(w, SIGKILL);
    ASSERT_TRUE(leased) << facestation::testing::slurp(tmp_.path() / "we.err");
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // past the inputs, into the pipeline
    kill(w, SIGSTOP);
    auto r = run(kCli + " catalogue erase --yes --data " + q(station_) + " " + std::to_string(subject_));
    const bool erased = r.status == 0;
    if (erased) r = run(kCli + " fleet sync --once --data " + q(station_));
    kill(w, SIGCONT);
    int wstatus = 0;
    bool ended = false;
    for (int i = 0; i < 1200 && !ended; ++i) {  // bounded: 60 s
        ended = waitpid(w, &wstatus, WNOHANG) == w;
        if (!ended) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    if (!ended) {
        kill(w, SIGKILL);
        waitpid(w, &wstatus, 0);
    }
    ASSERT_TRUE(erased) << r.err;
    ASSERT_EQ(r.status, 0) << r.err;
    ASSERT_TRUE(ended) << "the worker did not end";
    EXPECT_TRUE(WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0) << facestation::testing::slurp(tmp_.path() / "we.err");
    const auto report = report_of("we");
    ASSERT_TRUE(report.is_object()) << facestation::testing::slurp(tmp_.path() / "we.err");
    ASSERT_EQ(report["jobs"].size(), 1u);
    EXPECT_EQ(report["jobs"][0]["outcome"], "lost") << report.dump();
    EXPECT_EQ(central_count(url(), "SELECT count(*) FROM fleet_jobs"), 0);
    EXPECT_EQ(central_count(url(), "SELECT count(*) FROM fleet_job_results"), 0);
    // The tombstone removed the subject's raw files; no result blob came after it.
    const ObjectStore store(fleet_test::object_store_config(bucket_));
    const auto keys = store.list_keys();
    EXPECT_TRUE(keys.empty()) << keys.size() << " object(s) left, the first " << keys.front();
}

// The same, made deterministic at the moment that matters: the worker has run the pipeline and is about
// to complete when its job goes (the test holds the job's row, as an erasure's transaction does, sees
// the worker's completion wait for it, and deletes the job). The completion finds no job and stores no
// blob: the bucket holds the subject's raw files and nothing else; the real erasure then empties it.
TEST_F(FleetWorker, CompletionOfAJobErasedMeanwhileStoresNoBlob) {
    const auto job = std::to_string(submit()["job"].get<std::int64_t>());
    const ObjectStore store(fleet_test::object_store_config(bucket_));
    const auto raw_keys = store.list_keys();  // submit synced the subject: its raw files
    ASSERT_FALSE(raw_keys.empty());
    const pid_t w = spawn_worker("wd", " --once");
    const auto stop_worker = [&] {
        kill(w, SIGKILL);
        waitpid(w, nullptr, 0);
    };
    const bool leased = wait_for_central("SELECT state FROM fleet_jobs WHERE id = " + job, "leased");
    if (!leased) stop_worker();
    ASSERT_TRUE(leased) << facestation::testing::slurp(tmp_.path() / "wd.err");
    {
        pqxx::connection c(url());
        pqxx::work tx(c);
        tx.exec("SELECT id FROM fleet_jobs WHERE id = " + job + " FOR UPDATE");
        bool waiting = false;
        for (int i = 0; i < 1200 && !waiting; ++i) {  // bounded: 60 s for the pipeline
            std::this_thread::sleep_for(std::chrono::milliseconds(50));
            pqxx::connection watch(url());
            pqxx::read_transaction wtx(watch);
            waiting = wtx.exec1("SELECT count(*) FROM pg_stat_activity WHERE datname = current_database() AND "
                                "wait_event_type = 'Lock' AND query LIKE 'SELECT state, coalesce(lease_token%FOR UPDATE'")[0]
                          .as<int>() > 0;
        }
        if (!waiting) stop_worker();
        ASSERT_TRUE(waiting) << "the worker never reached its completion: " << facestation::testing::slurp(tmp_.path() / "wd.err");
        tx.exec("DELETE FROM fleet_jobs WHERE id = " + job);
        tx.commit();
    }
    int wstatus = 0;
    bool ended = false;
    for (int i = 0; i < 600 && !ended; ++i) {  // bounded: 30 s
        ended = waitpid(w, &wstatus, WNOHANG) == w;
        if (!ended) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    if (!ended) stop_worker();
    ASSERT_TRUE(ended) << "the worker did not end";
    const auto report = report_of("wd");
    ASSERT_TRUE(report.is_object()) << facestation::testing::slurp(tmp_.path() / "wd.err");
    ASSERT_EQ(report["jobs"].size(), 1u);
    EXPECT_EQ(report["jobs"][0]["outcome"], "lost") << report.dump();
    EXPECT_GT(report["jobs"][0]["pipeline_ms"].get<double>(), 0.0);
    EXPECT_EQ(store.list_keys(), raw_keys) << "the worker stored result blobs for a job that was gone";
    auto r = run(kCli + " catalogue erase --yes --data " + q(station_) + " " + std::to_string(subject_));
    ASSERT_EQ(r.status, 0) << r.err;
    ASSERT_EQ(run(kCli + " fleet sync --once --data " + q(station_)).status, 0);
    EXPECT_TRUE(store.list_keys().empty());
}

// The objects-first part of `fleet sync` (here for its joined station): a raw file's object readable but
// missing from the bucket's index (what an OSD stopped in the middle of a PUT can leave) is sent again
// when the subject next goes up, and is listed after, instead of being taken as present by HEAD.
TEST_F(FleetWorker, SyncSendsAgainAnObjectTheBucketIndexLacks) {
    auto r = run(kCli + " fleet sync --once --json --data " + q(station_));
    ASSERT_EQ(r.status, 0) << r.err;
    const auto first = nlohmann::json::parse(r.out);
    ASSERT_GT(first["objects"].get<int>(), 0) << r.out;
    std::string sha;
    {
        Catalogue cat(station_);
        sha = cat.records().subject_captures(SubjectId(subject_)).at(0).files.at(0).sha256;
    }
    const ObjectStore store(fleet_test::object_store_config(bucket_));
    const auto key = ObjectStore::key_of(sha);
    ASSERT_TRUE(fleet_test::remove_index_entry(bucket_, key));
    ASSERT_TRUE(store.contains(sha));
    ASSERT_FALSE(store.listed(sha));
    // The subject changes (a new generation in the outbox), so the next pass sends it again.
    {
        sqlite3* db = nullptr;
        ASSERT_EQ(sqlite3_open((station_ / "catalogue.db").c_str(), &db), SQLITE_OK);
        EXPECT_EQ(sqlite3_exec(db, ("UPDATE fleet_outbox SET generation = generation + 1 WHERE subject_id = " +
                                    std::to_string(subject_)).c_str(), nullptr, nullptr, nullptr),
                  SQLITE_OK);
        sqlite3_close(db);
    }
    r = run(kCli + " fleet sync --once --json --data " + q(station_));
    ASSERT_EQ(r.status, 0) << r.err;
    const auto second = nlohmann::json::parse(r.out);
    EXPECT_EQ(second["subjects"], 1);
    EXPECT_EQ(second["objects"], 1) << "the unindexed object alone goes again: " << r.out;
    EXPECT_TRUE(store.listed(sha));
    EXPECT_EQ(sha256_hex(store.get(sha)), sha);
}

TEST_F(FleetWorker, ResultsOfInputsTheStationNoLongerHasAreNotApplied) {
    submit();
    auto r = run(kCli + worker_args("w1") + " --once --json");
    ASSERT_EQ(r.status, 0) << r.err;
    ASSERT_EQ(nlohmann::json::parse(r.out)["done"], 1);
    // Meanwhile the operator corrects the neutral's landmarks at the station: a newer set.
    {
        Catalogue cat(station_);
        for (const auto& capture : cat.records().subject_captures(storage::SubjectId(subject_)))
            if (capture.pose == "neutral") {
                auto set = cat.records().landmarks(capture.id).back();
                set.source = storage::LandmarkSource::kManual;
                cat.records().add_landmarks(set);
            }
    }
    r = run(kCli + " fleet sync --once --data " + q(station_));  // not --json: the progress lines say why
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.err.find("changed since it was submitted"), std::string::npos) << r.err;
    storage::CatalogueOptions ro;
    ro.read_only = true;
    EXPECT_EQ(Catalogue(station_, ro).info().displacements, 0);  // nothing of the old inputs stored
    // Submitted again, the new inputs are a new job, and its results are applied.
    submit();
    r = run(kCli + worker_args("w1") + " --once --json");
    ASSERT_EQ(r.status, 0) << r.err;
    r = run(kCli + " fleet sync --once --json --data " + q(station_));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["results_applied"], 1);
    EXPECT_EQ(Catalogue(station_, ro).info().displacements, 1);
}

TEST_F(FleetWorker, KilledWorkersLeaseExpiresAndAnotherFinishesTheJobOnce) {
    const auto job = std::to_string(submit()["job"].get<std::int64_t>());
    const pid_t a = spawn_worker("wa", " --lease-ms 1500");
    ASSERT_GT(a, 0);
    const bool leased =
        wait_for_central("SELECT coalesce(lease_owner, '') FROM fleet_jobs WHERE id = " + job + " AND state = 'leased'", "wa");
    ASSERT_TRUE(leased) << facestation::testing::slurp(tmp_.path() / "wa.err");
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // in the middle of the job
    kill(a, SIGKILL);
    int wstatus = 0;
    waitpid(a, &wstatus, 0);
    ASSERT_TRUE(WIFSIGNALED(wstatus));
    EXPECT_EQ(central_text(url(), "SELECT state FROM fleet_jobs WHERE id = " + job), "leased");

    const auto r = run(kCli + worker_args("wb") + " --once --lease-ms 1500 --json");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["done"], 1);
    EXPECT_EQ(central_text(url(), "SELECT state || ' ' || attempts || ' ' || lease_owner FROM fleet_jobs WHERE id = " + job), "done 2 wb");
    EXPECT_EQ(central_count(url(), "SELECT count(*) FROM fleet_job_results WHERE job_id = " + job), 3);
    EXPECT_EQ(central_count(url(), "SELECT count(DISTINCT (kind, coalesce(capture_id, 0), pose)) FROM fleet_job_results"), 3);
}

TEST_F(FleetWorker, JobFailingEveryTimeIsDeadAfterMaxAttemptsWithItsError) {
    const auto job = std::to_string(submit(" --max-attempts 3")["job"].get<std::int64_t>());
    // The store loses the neutral scan: every attempt fails the same way.
    std::string range_sha;
    {
        Catalogue cat(station_);
        for (const auto& c : cat.records().subject_captures(SubjectId(subject_)))
            if (c.pose == "neutral")
                for (const auto& f : c.files)
                    if (f.role == "range") range_sha = f.sha256;
    }
    ASSERT_FALSE(range_sha.empty());
    ObjectStore(fleet_test::object_store_config(bucket_)).remove(range_sha);
    const auto started = std::chrono::steady_clock::now();
    auto r = run(kCli + worker_args("wf") + " --once --backoff-ms 100 --json");
    EXPECT_EQ(r.status, 0) << r.err;
    const auto report = nlohmann::json::parse(r.out);
    ASSERT_EQ(report["jobs"].size(), 3u);
    EXPECT_EQ(report["jobs"][0]["outcome"], "failed");
    EXPECT_EQ(report["jobs"][1]["outcome"], "failed");
    EXPECT_EQ(report["jobs"][2]["outcome"], "dead");
    // The backoff was waited out: 100 ms, then 200 ms.
    EXPECT_GE(std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count(), 0.3);
    EXPECT_GE(report["jobs"][1]["claimed_ms"].get<std::int64_t>() - report["jobs"][0]["finished_ms"].get<std::int64_t>(), 90);
    EXPECT_EQ(central_text(url(), "SELECT state || ' ' || attempts FROM fleet_jobs WHERE id = " + job), "dead 3");
    const auto error = central_text(url(), "SELECT last_error FROM fleet_jobs WHERE id = " + job);
    EXPECT_NE(error.find(range_sha.substr(0, 12)), std::string::npos) << error;
    EXPECT_EQ(central_count(url(), "SELECT count(*) FROM fleet_job_results"), 0);
    r = run(kCli + " fleet status --data " + q(station_));
    EXPECT_NE(r.out.find("1 dead"), std::string::npos) << r.out;
    // A dead job does not hold the subject: a new submit queues a new one.
    const auto fresh = submit(" --max-attempts 1");
    EXPECT_TRUE(fresh["created"].get<bool>());
    EXPECT_NE(std::to_string(fresh["job"].get<std::int64_t>()), job);
}

TEST_F(FleetWorker, TwoWorkersNeverHoldTheSameJob) {
    std::set<std::int64_t> jobs = {submit()["job"].get<std::int64_t>()};  // syncs the subject
    // Three more jobs of the subject, with options that differ only by a tag the pipeline ignores: the
    // digest covers the options' text, so each is a job of its own and the worker's check passes.
    {
        auto queue = FleetJobQueue::open(url());
        const Catalogue cat(station_);
        const auto inputs = capture::select_subject_inputs(cat, SubjectId(subject_));
        for (int i = 1; i <= 3; ++i) {
            FleetJobSubmit s;
            s.station = "a";
            s.subject_id = subject_;
            s.options_json = "{\"refine\":\"none\",\"tag\":" + std::to_string(i) + "}";
            s.inputs_sha256 = capture::subject_inputs_digest(inputs, s.options_json);
            const auto outcome = queue.submit(s);
            EXPECT_TRUE(outcome.created);
            jobs.insert(outcome.job);
        }
    }
    ASSERT_EQ(jobs.size(), 4u);
    // A lease shorter than a job under load: the heartbeats must hold it (each job done in 1 attempt).
    const pid_t a = spawn_worker("c1", " --once --lease-ms 1500");
    const pid_t b = spawn_worker("c2", " --once --lease-ms 1500");
    int sa = 0, sb = 0;
    waitpid(a, &sa, 0);
    waitpid(b, &sb, 0);
    ASSERT_TRUE(WIFEXITED(sa) && WEXITSTATUS(sa) == 0) << facestation::testing::slurp(tmp_.path() / "c1.err");
    ASSERT_TRUE(WIFEXITED(sb) && WEXITSTATUS(sb) == 0) << facestation::testing::slurp(tmp_.path() / "c2.err");
    std::map<std::int64_t, std::vector<std::string>> claimed_by;
    for (const std::string w : {"c1", "c2"}) {
        const auto report = report_of(w);
        ASSERT_TRUE(report.is_object()) << w;
        EXPECT_GE(report["done"].get<int>(), 1) << w << " did nothing: the jobs were not shared";
        for (const auto& j : report["jobs"]) {
            EXPECT_EQ(j["outcome"], "done");
            claimed_by[j["job"].get<std::int64_t>()].push_back(w);
        }
    }
    for (const auto id : jobs) {
        ASSERT_EQ(claimed_by[id].size(), 1u) << "job " << id << " claimed by " << claimed_by[id].size() << " workers";
        const auto sid = std::to_string(id);
        EXPECT_EQ(central_text(url(), "SELECT state || ' ' || attempts || ' ' || lease_owner FROM fleet_jobs WHERE id = " + sid),
                  "done 1 " + claimed_by[id][0]);
        EXPECT_EQ(central_count(url(), "SELECT count(*) FROM fleet_job_results WHERE job_id = " + sid), 3);
    }
}

TEST_F(FleetWorker, SigtermFinishesOrReleasesTheJobNeverLeavesItLeased) {
    const auto job = std::to_string(submit()["job"].get<std::int64_t>());
    const pid_t w = spawn_worker("wt", "");  // no --once: only the signal ends it
    const bool leased = wait_for_central("SELECT state FROM fleet_jobs WHERE id = " + job, "leased");
    ASSERT_TRUE(leased) << facestation::testing::slurp(tmp_.path() / "wt.err");
    kill(w, SIGTERM);
    int wstatus = 0;
    waitpid(w, &wstatus, 0);
    EXPECT_TRUE(WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0) << facestation::testing::slurp(tmp_.path() / "wt.err");
    EXPECT_TRUE(report_of("wt")["stopped"].get<bool>());
    // Finished and committed (the pipeline had started), or given back uncounted (it had not).
    const auto state = central_text(url(), "SELECT state || ' ' || attempts FROM fleet_jobs WHERE id = " + job);
    EXPECT_TRUE(state == "done 1" || state == "queued 0") << state;
}

TEST_F(FleetWorker, BadArgumentsAreOneLineErrors) {
    auto r = run(kCli + " worker --store " + q(store_url_));
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.last_err_line().find("--central is required"), std::string::npos) << r.err;
    r = run(kCli + " worker --central postgresql://u@127.0.0.1:1/x --store " + q(store_url_) + " --secrets " + q(s3_env_) + " --once");
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.last_err_line().find("cannot connect to the central catalogue"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;  // one line
    r = run(kCli + " worker --central postgresql://u:secret@127.0.0.1:1/x --store " + q(store_url_));
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.last_err_line().find("must not contain a password"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("secret@"), std::string::npos);
    r = run(kCli + worker_args("w") + " --lease-ms 10");
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.last_err_line().find("--lease-ms must be at least"), std::string::npos) << r.err;
    r = run(kCli + " worker --central " + q(db_.url()) + " --store ftp://x --secrets " + q(pg_env_));
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.last_err_line().find("--store must be"), std::string::npos) << r.err;
    r = run(kCli + " fleet submit --data " + q(station_) + " NO-SUCH-SUBJECT");
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.last_err_line().find("NO-SUCH-SUBJECT"), std::string::npos) << r.err;
    r = run(kCli + " fleet submit --refine sideways --data " + q(station_) + " " + code_);
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.last_err_line().find("--refine takes"), std::string::npos) << r.err;
    r = run(kCli + " worker --help");
    EXPECT_EQ(r.status, 0);
    EXPECT_NE(r.out.find("--lease-ms"), std::string::npos);
}

// The lease protocol on the queue itself, without a pipeline: a worker whose lease was taken over cannot
// commit, and a lease that expires on the last attempt buries the job.
TEST(FleetJobQueueLease, TakenOverLeaseCannotCommitAndOnlyTheNewHoldersResultsExist) {
    fleet_test::ScratchDatabase db;
    fleet_test::pg_admin_url();  // PGPASSFILE for libpq
    auto a = FleetJobQueue::open(db.url()), b = FleetJobQueue::open(db.url());
    FleetJobSubmit s;
    s.station = "a";
    s.subject_id = 1;
    s.inputs_sha256 = "x";
    s.max_attempts = 2;
    const auto id = a.submit(s).job;
    const auto first = a.claim("A", 300);
    ASSERT_TRUE(first);
    EXPECT_FALSE(b.claim("B", 300)) << "a live lease was claimed";
    std::this_thread::sleep_for(std::chrono::milliseconds(450));
    const auto second = b.claim("B", 5000);
    ASSERT_TRUE(second);
    EXPECT_EQ(second->id, id);
    EXPECT_EQ(second->attempts, 2);
    EXPECT_NE(second->lease_token, first->lease_token);
    FleetJobResult r;
    r.kind = "matrix";
    r.pose = "joy";
    r.capture_id = 7;
    r.object_key = std::string(64, 'a');
    EXPECT_FALSE(a.heartbeat(id, first->lease_token, 300));
    EXPECT_FALSE(a.complete(id, first->lease_token, {r, r}));
    EXPECT_FALSE(a.fail(id, first->lease_token, "late", 0).applied);
    r.object_key = std::string(64, 'b');
    EXPECT_TRUE(b.complete(id, second->lease_token, {r}));
    EXPECT_FALSE(b.complete(id, second->lease_token, {r})) << "a done job completed twice";
    const auto results = a.results(id);
    ASSERT_EQ(results.size(), 1u);
    EXPECT_EQ(results[0].object_key, std::string(64, 'b'));
    EXPECT_EQ(a.job(id).state, FleetJobState::kDone);
}

TEST(FleetJobQueueLease, LeaseExpiringOnTheLastAttemptMakesTheJobDead) {
    fleet_test::ScratchDatabase db;
    fleet_test::pg_admin_url();
    auto q = FleetJobQueue::open(db.url());
    FleetJobSubmit s;
    s.station = "a";
    s.subject_id = 1;
    s.inputs_sha256 = "y";
    s.max_attempts = 1;
    const auto id = q.submit(s).job;
    ASSERT_TRUE(q.claim("A", 300));
    std::this_thread::sleep_for(std::chrono::milliseconds(450));
    EXPECT_FALSE(q.claim("B", 300));
    const auto job = q.job(id);
    EXPECT_EQ(job.state, FleetJobState::kDead);
    EXPECT_NE(job.last_error.find("lease expired after attempt 1 (worker A lost)"), std::string::npos) << job.last_error;
    EXPECT_EQ(q.pending_jobs(), 0);
    // Dead, it no longer holds the subject's inputs: the same submit queues a new job.
    EXPECT_TRUE(q.submit(s).created);
}

// Result blobs on the queue alone: a completion stores its blobs only once its lease is known to be
// ours (a lost one stores nothing), and stores one again that a removal took meanwhile; a removal takes
// only blobs no row names and no completion holds (the blob lock, fleet_jobs.h).
TEST(FleetJobQueueBlobs, RemovedOnlyWhenNoRowNamesThemAndNoCompletionHoldsThem) {
    fleet_test::ScratchDatabase db;
    fleet_test::pg_admin_url();
    auto queue = FleetJobQueue::open(db.url());
    const ObjectStore store(fleet_test::object_store_config("fleet-blobs-" + std::to_string(getpid())));
    store.ensure_bucket();
    std::map<std::string, std::string> bytes;
    std::vector<std::string> keys;  // a: named by a result, b: nothing, c: held by a completion, d: below
    for (const std::string name : {"a", "b", "c", "d"}) {
        std::string blob = "result blob " + name + " " + std::to_string(getpid()) + " " +
                           std::to_string(std::chrono::steady_clock::now().time_since_epoch().count());
        keys.push_back(sha256_hex(blob));
        bytes[keys.back()] = blob;
        store.put(blob);
    }
    const auto claim = [&](const std::string& inputs) {
        FleetJobSubmit s;
        s.station = "a";
        s.subject_id = 1;
        s.inputs_sha256 = inputs;
        queue.submit(s);
        return *queue.claim("A", 30000);
    };
    const auto result_naming = [](const std::string& key) {
        FleetJobResult r;
        r.kind = "matrix";
        r.pose = "joy";
        r.object_key = key;
        return r;
    };
    const auto put_blobs = [&](const FleetJobResult& r) { store.put(bytes.at(r.object_key)); };
    // A completion whose lease is not ours stores nothing.
    const auto first = claim("1");
    bool called = false;
    EXPECT_FALSE(queue.complete(first.id, "not-the-token", {result_naming(keys[0])}, [&](const FleetJobResult&) { called = true; }));
    EXPECT_FALSE(called);
    ASSERT_TRUE(queue.complete(first.id, first.lease_token, {result_naming(keys[0])}, put_blobs));
    {
        // A completion in progress holding c (the lock complete() takes for each key it stores).
        pqxx::connection other(db.url());
        pqxx::work holding(other);
        holding.exec_params("SELECT pg_advisory_xact_lock_shared(1179861553, ('x' || substr($1, 1, 8))::bit(32)::int)", keys[2]);
        EXPECT_EQ(queue.remove_unreferenced_blobs(store, {keys[0], keys[1], keys[2], keys[1]}), 1);
        EXPECT_TRUE(store.listed(keys[0])) << "a blob a result names was removed";
        EXPECT_FALSE(store.contains(keys[1])) << "a blob nothing names stayed";
        EXPECT_TRUE(store.contains(keys[2])) << "a blob a completion holds was removed";
        holding.commit();
    }
    EXPECT_EQ(queue.remove_unreferenced_blobs(store, {keys[2]}), 1);
    EXPECT_FALSE(store.contains(keys[2]));
    // A blob removed between its upload and its completion is stored again by the completion.
    EXPECT_EQ(queue.remove_unreferenced_blobs(store, {keys[3]}), 1);
    ASSERT_FALSE(store.contains(keys[3]));
    const auto second = claim("2");
    ASSERT_TRUE(queue.complete(second.id, second.lease_token, {result_naming(keys[3])}, put_blobs));
    EXPECT_EQ(store.get(keys[3]), bytes[keys[3]]);
    EXPECT_EQ(queue.remove_unreferenced_blobs(store, {keys[3]}), 0);
}

}  // namespace
}  // namespace facestation::fleet
