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
        id = cat.add_subject({"S-CLI00001", std::string("Cli Person")});
        const SessionId s = cat.open_session({id, "st", "op", SessionMode::kOperator, {}});
        const CaptureId c = cat.add_capture(synthetic_capture(s, "neutral", 1, 1));
        cat.put_displacements({id, "neutral", c, Provenance::kOwn, "", random_displacements(1, 100)});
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

    r = run_cli(dir, "catalogue erase S-CLI00001 --yes --json" + data);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["captures"], 1);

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
    for (const char* sub : {"init", "info", "subjects", "show", "export", "import", "erase", "check", "gc", "backup"}) {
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
        const SessionId s = cat.open_session({cat.add_subject({}), "st", "op", SessionMode::kOperator, {}});
        const CaptureId c = cat.add_capture(synthetic_capture(s, "neutral", 1, 1));
        std::filesystem::remove(cat.files().path_of(cat.capture(c).files[0].sha256));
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

TEST(CatalogueCli, DataDirectoryDefaultsToTheEnvironment) {
    TempDir dir;
    const std::string cmd =
        "FACESTATION_DATA=" + (dir / "envdata").string() + " " + FACESTATION_CLI + " catalogue init >/dev/null 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0);
    EXPECT_TRUE(std::filesystem::exists(dir / "envdata" / "catalogue.db"));
}

}  // namespace
}  // namespace facestation::storage
