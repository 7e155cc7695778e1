// `facestation catalogue ...` end to end: the built binary on a real data directory; --json prints
// one object, errors are one line with a non-zero exit status per code.
#include <sys/wait.h>

#include <nlohmann/json.hpp>

#include "test_support.h"

namespace facestation::storage {
namespace {

using namespace testing;

struct CliRun {
    int status = -1;
    std::string out, err;
};

CliRun run_cli(const TempDir& dir, const std::string& args) {
    const auto out = dir / "stdout.txt", err = dir / "stderr.txt";
    const std::string cmd = std::string("env -u FACESTATION_DATA ") + FACESTATION_CLI + " " + args + " >" +
                            out.string() + " 2>" + err.string();
    const int rc = std::system(cmd.c_str());
    return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, slurp(out), slurp(err)};
}

TEST(CatalogueCli, InitInfoSubjectsShowCheckBackupEraseRoundTrip) {
    TempDir dir;
    const std::string data = " --data " + (dir / "data").string();
    CliRun r = run_cli(dir, "catalogue init" + data);
    ASSERT_EQ(r.status, 0) << r.err;
    SubjectId id;
    {
        Catalogue cat(dir / "data");
        id = cat.registry().add_subject({"S-CLI00001", std::string("Cli Person")});
        const SessionId s = cat.records().open_session({id, "st", "op", SessionMode::kOperator, {}});
        const CaptureId c = cat.records().add_capture(synthetic_capture(s, "neutral", 1, 1));
        cat.records().put_displacements({id, "neutral", c, Provenance::kOwn, "", random_displacements(1, 100)});
    }
    r = run_cli(dir, "catalogue info --json" + data);
    ASSERT_EQ(r.status, 0) << r.err;
    auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["subjects"], 1);
    EXPECT_EQ(j["captures"], 1);
    EXPECT_EQ(j["schema_version"], kSchemaVersion);

    r = run_cli(dir, "catalogue subjects --json --search cli" + data);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["subjects"][0]["pseudonym"], "S-CLI00001");

    r = run_cli(dir, "catalogue show S-CLI00001 --json" + data);
    ASSERT_EQ(r.status, 0) << r.err;
    j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["sessions"][0]["captures"][0]["pose"], "neutral");
    EXPECT_EQ(j["displacements"][0]["rows"], 100);

    r = run_cli(dir, "catalogue check --json" + data);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["ok"], true);

    r = run_cli(dir, "catalogue export S-CLI00001 " + (dir / "exported").string() + data);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(std::filesystem::exists(dir / "exported" / "manifest.json"));

    r = run_cli(dir, "catalogue backup " + (dir / "backup.db").string() + data);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(std::filesystem::exists(dir / "backup.db"));

    r = run_cli(dir, "catalogue erase S-CLI00001" + data);
    EXPECT_EQ(r.status, 2);  // invalid_argument: --yes missing
    EXPECT_NE(r.err.find("--yes"), std::string::npos) << r.err;

    // The simulator's truth records of the person go with the erasure.
    std::filesystem::create_directories(dir / "data" / "sim-truth" / "S-CLI00001");
    std::ofstream(dir / "data" / "sim-truth" / "S-CLI00001" / "neutral-1.json") << "{}";
    r = run_cli(dir, "catalogue erase S-CLI00001 --yes --json" + data);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["captures"], 1);
    EXPECT_FALSE(std::filesystem::exists(dir / "data" / "sim-truth" / "S-CLI00001"));
    EXPECT_FALSE(std::filesystem::exists(dir / "data" / ".erasure-pending.json"));

    r = run_cli(dir, "catalogue import " + (dir / "exported").string() + " --json" + data);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["subject"]["pseudonym"], "S-CLI00001");
}

TEST(CatalogueCli, ErrorsAreOneLineWithTheCodesExitStatus) {
    TempDir dir;
    const std::string data = " --data " + (dir / "data").string();
    CliRun r = run_cli(dir, "catalogue info" + data);
    EXPECT_EQ(r.status, 3);  // not_found: no catalogue yet
    EXPECT_EQ(r.err.rfind("facestation: not_found: no catalogue", 0), 0u) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1);
    ASSERT_EQ(run_cli(dir, "catalogue init" + data).status, 0);
    r = run_cli(dir, "catalogue show S-NOBODY --json" + data);
    EXPECT_EQ(r.status, 3);
    EXPECT_EQ(nlohmann::json::parse(r.out)["error"]["code"], "not_found");
    r = run_cli(dir, "catalogue show" + data);  // missing ID: usage error
    EXPECT_EQ(r.status, 2);
    r = run_cli(dir, "catalogue import " + (dir / "nowhere").string() + data);
    EXPECT_EQ(r.status, 3);
    for (const char* sub : {"init", "info", "subjects", "show", "export", "import", "erase", "check", "gc", "backup", "jobs"}) {
        r = run_cli(dir, std::string("catalogue ") + sub + " --help");
        EXPECT_EQ(r.status, 0) << sub;
        EXPECT_NE(r.out.find("--data"), std::string::npos) << sub;
    }
}

TEST(CatalogueCli, CheckOfADamagedCatalogueExitsCorruptWithOneJsonObject) {
    TempDir dir;
    const std::string data = " --data " + (dir / "data").string();
    {
        Catalogue cat(dir / "data", create_options());
        const SessionId s = cat.records().open_session({cat.registry().add_subject({}), "st", "op", SessionMode::kOperator, {}});
        const CaptureId c = cat.records().add_capture(synthetic_capture(s, "neutral", 1, 1));
        std::filesystem::remove(cat.files().path_of(cat.records().capture(c).files[0].sha256));
    }
    CliRun r = run_cli(dir, "catalogue check --json" + data);
    EXPECT_EQ(r.status, 4);
    const auto j = nlohmann::json::parse(r.out);  // throws if there were two objects
    EXPECT_EQ(j["ok"], false);
    EXPECT_EQ(j["error"]["code"], "corrupt");
    r = run_cli(dir, "catalogue check" + data);
    EXPECT_EQ(r.status, 4);
    EXPECT_EQ(r.err.rfind("facestation: corrupt: catalogue check found 1 problem", 0), 0u) << r.err;
}

TEST(CatalogueCli, AnEmptiedCatalogueIsNeverTakenForANewOneByCheckGcOrInit) {
    TempDir dir;
    const std::string data = " --data " + (dir / "data").string();
    {
        Catalogue cat(dir / "data", create_options());
        const SessionId s = cat.records().open_session({cat.registry().add_subject({}), "st", "op", SessionMode::kOperator, {}});
        for (int k = 0; k < 3; ++k) cat.records().add_capture(synthetic_capture(s, "pose" + std::to_string(k), 1, 40 + k));
    }
    // truncate -s 0 catalogue.db: once migrated by check into an empty catalogue, all scans then removed by gc.
    std::filesystem::resize_file(dir / "data" / "catalogue.db", 0);
    std::filesystem::remove(dir / "data" / "catalogue.db-wal");
    for (const char* sub : {"check --json", "gc", "init", "info"}) {
        const CliRun r = run_cli(dir, std::string("catalogue ") + sub + data);
        EXPECT_EQ(r.status, 4) << sub << ": " << r.err;
        const std::string text = std::string(sub) == "check --json" ? nlohmann::json::parse(r.out)["error"]["message"].get<std::string>() : r.err;
        EXPECT_NE(text.find("catalogue.db is empty (0 bytes) but the file store"), std::string::npos) << sub << ": " << text;
        EXPECT_NE(text.find("holds 3 files"), std::string::npos) << text;
    }
    EXPECT_EQ(std::filesystem::file_size(dir / "data" / "catalogue.db"), 0u);
    std::size_t stored = 0;
    for (const auto& e : std::filesystem::recursive_directory_iterator(dir / "data" / "files")) stored += e.is_regular_file();
    EXPECT_EQ(stored, 3u);
}

TEST(CatalogueCli, GcRefusesWhileAnEnrolmentStateFileNamesACaptureTheCatalogueLacks) {
    TempDir dir;
    const std::string data = " --data " + (dir / "data").string();
    CaptureId kept;
    {
        Catalogue cat(dir / "data", create_options());
        const SessionId s = cat.records().open_session({cat.registry().add_subject({}), "st", "op", SessionMode::kOperator, {}});
        kept = cat.records().add_capture(synthetic_capture(s, "neutral", 1, 50));
        cat.files().put(random_bytes(51, 500));  // the lost joy capture's file, now an "orphan"
    }
    const nlohmann::json state{{"format", "facestation-station-state"}, {"version", 1}, {"subject", 1}, {"session", 1}, {"last_capture", kept.value + 1},
                               {"enrolment", {{"poses", {{{"pose", "neutral"}, {"capture_id", std::to_string(kept.value)}},
                                                          {{"pose", "joy"}, {"capture_id", std::to_string(kept.value + 1)}}}}}}};
    std::ofstream(dir / "data" / "enrolment-1.json") << state.dump();
    CliRun r = run_cli(dir, "catalogue gc" + data);
    EXPECT_EQ(r.status, 4) << r.err;
    EXPECT_NE(r.err.find("gc refused: capture " + std::to_string(kept.value + 1) + " acknowledged in enrolment-1.json (pose joy)"), std::string::npos)
        << r.err;
    r = run_cli(dir, "catalogue check --json" + data);
    EXPECT_EQ(r.status, 4);
    EXPECT_NE(nlohmann::json::parse(r.out)["errors"][0].get<std::string>().find("is missing from the catalogue"), std::string::npos) << r.out;
    std::filesystem::remove(dir / "data" / "enrolment-1.json");
    r = run_cli(dir, "catalogue gc --json" + data);
    ASSERT_EQ(r.status, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["files_removed"], 1);
    EXPECT_EQ(j["quarantine_days"], 7);
    EXPECT_TRUE(std::filesystem::exists(j["quarantine"].get<std::string>()));
}

TEST(CatalogueCli, AFailedJobCarriesItsCodeAndIsRetriedUpToThreeAttempts) {
    TempDir dir;
    const std::string data = " --data " + (dir / "data").string();
    {
        Catalogue cat(dir / "data", create_options());
        cat.job_queue().enqueue_job("process_subject", cat.registry().add_subject({}), std::nullopt);  // no captures: nothing to process
    }
    for (int attempt = 1; attempt <= 3; ++attempt) {
        const CliRun r = run_cli(dir, "process" + data);
        EXPECT_EQ(r.status, 3) << r.err;  // not_found's, not internal's
        EXPECT_NE(r.err.find("facestation: not_found: 1 processing job(s) failed; job 1 (subject 1, attempt " + std::to_string(attempt) + " of 3)"),
                  std::string::npos)
            << r.err;
        EXPECT_NE(r.err.find("`facestation catalogue jobs` lists the jobs"), std::string::npos) << r.err;
    }
    const CliRun r = run_cli(dir, "process" + data);
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.err.find("job 1 (subject 1) failed 3 times and is not retried; the last error: not_found: "), std::string::npos) << r.err;
    const auto jobs = nlohmann::json::parse(run_cli(dir, "catalogue jobs --json" + data).out)["jobs"];
    ASSERT_EQ(jobs.size(), 1u);
    EXPECT_EQ(jobs[0]["state"], "failed");
    EXPECT_EQ(jobs[0]["attempts"], 3);
    EXPECT_EQ(jobs[0]["error"].get<std::string>().rfind("not_found: ", 0), 0u) << jobs[0];
}

TEST(CatalogueCli, DataDirectoryDefaultsToTheEnvironment) {
    TempDir dir;
    const std::string cmd =
        "FACESTATION_DATA=" + (dir / "envdata").string() + " " + FACESTATION_CLI + " catalogue init >/dev/null 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0);
    EXPECT_TRUE(std::filesystem::exists(dir / "envdata" / "catalogue.db"));
}

}  // namespace
}  // namespace facestation::storage
