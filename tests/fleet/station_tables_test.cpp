// The station-level tables at the centre (fleet_sync.cpp send_station_tables): a station's models with
// their blobs and training sets, its jobs with their state and its audit log (without the names of
// people) arrive through `fleet sync`, survive a resync of a training subject's tree, follow an
// erasure (membership gone, model stale) and a job's state change, and an idle pass sends nothing.
#include <sqlite3.h>

#include <nlohmann/json.hpp>

#include "../cli_run.h"
#include "../storage/test_support.h"
#include "facestation/fleet/central_catalogue.h"
#include "facestation/fleet/schema_concepts.h"
#include "facestation/storage/catalogue.h"
#include "fleet_compare.h"
#include "fleet_support.h"

namespace facestation::fleet {
namespace {

using namespace facestation::storage;
namespace testing = facestation::storage::testing;

namespace fs = std::filesystem;
using facestation::testing::CliRun;
using facestation::testing::run_shell;
using fleet_compare::central_count;
using fleet_compare::central_rows;
using fleet_compare::local_rows;

const std::string kCli = FACESTATION_CLI;

std::string q(const std::string& s) { return "'" + s + "'"; }

const TableConcept& table(std::string_view name) {
    for (const auto& t : catalogue_concepts())
        if (t.name == name) return t;
    throw std::runtime_error("no concept " + std::string(name));
}

class FleetStationTables : public ::testing::Test {
protected:
    void SetUp() override {
        std::tie(pg_env_, s3_env_, store_url_) = fleet_test::cluster_files();
        setenv("PGPASSFILE", fleet_test::read_env_file(pg_env_).at("PGPASSFILE").c_str(), 1);
    }
    CliRun run(const std::string& cmd) { return run_shell(tmp_.path(), cmd); }
    nlohmann::json sync(const fs::path& dir) {
        const auto r = run(kCli + " fleet sync --once --json --data " + q(dir));
        EXPECT_EQ(r.status, 0) << r.err;
        return r.status == 0 ? nlohmann::json::parse(r.out) : nlohmann::json::object();
    }
    // The station's models, training sets and jobs equal the centre's rows of station a (blobs by hash).
    void expect_tables_identical(const fs::path& dir) {
        for (const auto* name : {"models", "model_training_set", "jobs"})
            EXPECT_EQ(central_rows(db_.url(), table(name), "a"), local_rows(dir, table(name))) << name;
    }
    std::int64_t count(const std::string& sql) { return central_count(db_.url(), sql); }

    fleet_test::ScratchDatabase db_;
    testing::TempDir tmp_;
    std::string pg_env_, s3_env_, store_url_;
};

TEST_F(FleetStationTables, ModelsJobsAndAuditTravelAndFollowErasure) {
    const auto dir = tmp_.path() / "a";
    fleet_compare::make_station(dir, "a", 3, 2048, 61);
    std::vector<SubjectId> subjects;
    ModelId landmarks_model, average_model;
    JobId claimed, capture_job;
    {
        Catalogue cat(dir);
        for (const auto& s : cat.registry().subjects()) subjects.push_back(s.id);
        ASSERT_EQ(subjects.size(), 3u);
        std::string blob(300000, '\0');
        for (std::size_t i = 0; i < blob.size(); ++i) blob[i] = static_cast<char>((i * 7919) % 251);
        landmarks_model = cat.records().add_model(NewModel(ModelKind::kPca, "lm", blob, {subjects[0], subjects[1]}, "landmarks", 1));
        average_model = cat.records().add_model(NewModel(ModelKind::kAverageFace, "avg", "average-bytes", {subjects[1], subjects[2]}));
        const auto capture = cat.records().subject_captures(subjects[2])[0].id;
        cat.job_queue().enqueue_job("process", subjects[0], std::nullopt);
        capture_job = cat.job_queue().enqueue_job("process", std::nullopt, capture);
        const auto job = cat.job_queue().claim_job();
        ASSERT_TRUE(job.has_value());
        claimed = job->id;
        cat.job_queue().finish_job(claimed, false, "no landmarks");
        cat.job_queue().enqueue_job("process", subjects[1], std::nullopt);
    }
    {
        // An operator's action: their name in the actor, a free-text note in the detail.
        CatalogueOptions o;
        o.actor = "operator:Alice Example";
        Catalogue(dir, o).audit().record_action("operator.decision", "subject", subjects[1].value,
                                        nlohmann::json{{"decision", "retake"}, {"moved", 3}, {"note", "Alice saw a rash"}}.dump());
    }
    auto r = run(kCli + " fleet join --data " + q(dir) + " --central " + q(db_.url()) + " --store " + q(store_url_) +
                 " --bucket fleet-tables --station a --secrets " + q(pg_env_) + " --secrets " + q(s3_env_));
    ASSERT_EQ(r.status, 0) << r.err;

    // fleet status counts the audit entries waiting (all of them before the first pass, none after).
    const auto audit_backlog = [&] {
        const auto st = run(kCli + " fleet status --json --data " + q(dir));
        EXPECT_EQ(st.status, 0) << st.err;
        return st.status == 0 ? nlohmann::json::parse(st.out)["backlog_audit_rows"].get<std::int64_t>() : -1;
    };
    EXPECT_EQ(audit_backlog(), static_cast<std::int64_t>(local_rows(dir, table("audit_log")).size()));
    auto report = sync(dir);
    EXPECT_EQ(audit_backlog(), 0);
    EXPECT_EQ(report["subjects"], 3);
    EXPECT_EQ(report["models"], 2);
    EXPECT_EQ(report["training_rows"], 4);
    EXPECT_EQ(report["jobs"], 3);
    expect_tables_identical(dir);  // the 300 kB blob compared by its SHA-256
    EXPECT_EQ(count("SELECT count(*) FROM jobs WHERE station = 'a' AND state = 'failed' AND last_error = 'no landmarks'"), 1);
    // Every audit row of the station, once, with the person's name stripped and the rest kept.
    const auto local_audit = static_cast<std::int64_t>(local_rows(dir, table("audit_log")).size());
    EXPECT_EQ(report["audit"], local_audit);
    EXPECT_EQ(count("SELECT count(*) FROM audit_log WHERE station = 'a'"), local_audit);
    EXPECT_EQ(count("SELECT count(*) FROM audit_log WHERE actor LIKE '%Alice%' OR detail LIKE '%Alice%' OR "
                    "detail LIKE '%rash%' OR detail LIKE '%Person%'"),
              0);
    EXPECT_EQ(count("SELECT count(*) FROM audit_log WHERE station = 'a' AND action = 'operator.decision' AND actor = "
                    "'operator' AND detail::jsonb = '{\"decision\":\"retake\",\"moved\":3,\"stripped\":1}'::jsonb"),
              1);

    // Idle: nothing at all.
    report = sync(dir);
    for (const auto* key : {"subjects", "objects", "models", "training_rows", "jobs", "audit"}) EXPECT_EQ(report[key], 0) << key;

    // A training subject's tree sent again (a verdict) leaves the memberships alone; a job's state travels.
    {
        Catalogue cat(dir);
        cat.records().set_capture_verdict(cat.records().subject_captures(subjects[1])[0].id, CaptureVerdict::kRejected, "blurred");
        const auto job = cat.job_queue().claim_job();
        ASSERT_TRUE(job.has_value());
        EXPECT_EQ(job->id, capture_job);
    }
    report = sync(dir);
    EXPECT_EQ(report["subjects"], 1);
    EXPECT_EQ(report["jobs"], 1);
    EXPECT_EQ(report["training_rows"], 0);
    EXPECT_EQ(count("SELECT count(*) FROM model_training_set WHERE station = 'a'"), 4);
    EXPECT_EQ(count("SELECT count(*) FROM jobs WHERE station = 'a' AND state = 'running' AND id = " +
                    std::to_string(capture_job.value)),
              1);
    expect_tables_identical(dir);

    // A job the station no longer has and a model flagged stale there outside an erasure (written
    // directly, as no catalogue call does either alone): the centre follows.
    {
        sqlite3* db = nullptr;
        ASSERT_EQ(sqlite3_open_v2((dir / "catalogue.db").c_str(), &db, SQLITE_OPEN_READWRITE, nullptr), SQLITE_OK);
        const std::string sql = "DELETE FROM jobs WHERE id = " + std::to_string(claimed.value) +
                                "; UPDATE models SET stale = 1 WHERE id = " + std::to_string(average_model.value);
        EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK);
        sqlite3_close(db);
    }
    report = sync(dir);
    EXPECT_EQ(report["jobs"], 1);
    EXPECT_EQ(report["models"], 1);
    EXPECT_EQ(count("SELECT count(*) FROM jobs WHERE station = 'a' AND id = " + std::to_string(claimed.value)), 0);
    EXPECT_EQ(count("SELECT stale FROM models WHERE station = 'a' AND id = " + std::to_string(average_model.value)), 1);
    expect_tables_identical(dir);

    // Erasure of a training subject: its membership gone at the centre, the model stale, its jobs gone, the station's erase audit row there with counts only.
    r = run(kCli + " catalogue erase --yes --data " + q(dir) + " " + std::to_string(subjects[0].value));
    ASSERT_EQ(r.status, 0) << r.err;
    report = sync(dir);
    EXPECT_EQ(report["tombstones_sent"], 1);
    const std::string s0 = std::to_string(subjects[0].value);
    EXPECT_EQ(count("SELECT count(*) FROM model_training_set WHERE station = 'a' AND subject_id = " + s0), 0);
    EXPECT_EQ(count("SELECT count(*) FROM jobs WHERE station = 'a' AND subject_id = " + s0), 0);
    EXPECT_EQ(count("SELECT stale FROM models WHERE station = 'a' AND id = " + std::to_string(landmarks_model.value)), 1);
    EXPECT_EQ(count("SELECT count(*) FROM audit_log WHERE station = 'a' AND action = 'subject.erase' AND target_id = " + s0 +
                    " AND (detail::jsonb) ? 'models_marked_stale'"),
              1);
    expect_tables_identical(dir);
    EXPECT_EQ(count("SELECT count(*) FROM audit_log WHERE station = 'a'"),
              static_cast<std::int64_t>(local_rows(dir, table("audit_log")).size()));

    report = sync(dir);
    for (const auto* key : {"subjects", "objects", "tombstones_sent", "models", "training_rows", "jobs", "audit"})
        EXPECT_EQ(report[key], 0) << key;

    r = run(kCli + " catalogue check --json --central " + q(db_.url()) + " --secrets " + q(pg_env_) + " --secrets " +
            q(s3_env_) + " --store " + q(store_url_) + " --bucket fleet-tables");
    ASSERT_EQ(r.status, 0) << r.out << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["ok"], true);
    EXPECT_EQ(run(kCli + " catalogue check --data " + q(dir)).status, 0);
}

// Central step 5 on a centre that has rows: the memberships and jobs stay, and a subject's tree
// deleted (as every sync of it does) no longer takes them with it.
TEST(FleetCentralStep5, KeepsTheRowsAndEndsTheCascades) {
    fleet_test::ScratchDatabase db;
    CentralOptions at4;
    at4.schema_version = 4;
    { CentralCatalogue::open(db.url(), at4); }
    const auto exec = [&](const std::string& sql) {
        pqxx::connection c(db.url());
        pqxx::work tx(c);
        tx.exec(sql);
        tx.commit();
    };
    exec("INSERT INTO subjects(station, id, pseudonym, created_ms) VALUES ('a', 1, 'S-1', 0);"
         "INSERT INTO models(station, id, kind, name, created_ms, blob) VALUES ('a', 7, 'pca', 'm', 0, '\\x00');"
         "INSERT INTO model_training_set VALUES ('a', 7, 1);"
         "INSERT INTO jobs(station, id, kind, subject_id, state, created_ms, updated_ms) VALUES ('a', 3, 'process', 1, 'done', 0, 0)");
    { EXPECT_EQ(CentralCatalogue::open(db.url()).schema_version(), kCentralSchemaVersion); }
    EXPECT_EQ(central_count(db.url(), "SELECT count(*) FROM model_training_set"), 1);
    exec("DELETE FROM subjects WHERE station = 'a' AND id = 1");
    EXPECT_EQ(central_count(db.url(), "SELECT count(*) FROM model_training_set"), 1);
    EXPECT_EQ(central_count(db.url(), "SELECT count(*) FROM jobs"), 1);
    // The membership's key to its model stays.
    exec("DELETE FROM models WHERE station = 'a' AND id = 7");
    EXPECT_EQ(central_count(db.url(), "SELECT count(*) FROM model_training_set"), 0);
    EXPECT_EQ(central_count(db.url(), "SELECT count(*) FROM pg_constraint WHERE contype = 'f' AND conrelid IN "
                                      "('jobs'::regclass, 'model_training_set'::regclass)"),
              1);
}

}  // namespace
}  // namespace facestation::fleet
