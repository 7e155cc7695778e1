// `facestation eval-correspondence` end to end through the real binary: --help documents every
// simulator setting, bad settings are one-line errors, a reference-conditions run scores a scan with
// the alignment and fold figures, and a scan the station would retake (the tele lens cannot hold the
// face) is counted as rejected with its reason instead of being scored.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "../cli_run.h"
#include "test_data.h"

namespace fs = std::filesystem;

namespace facestation {
namespace {

struct EvalCli : ::testing::Test {
    fs::path dir = fs::temp_directory_path() / ("fs_eval_corr_cli_" + std::to_string(::getpid()));
    std::string cli = std::string(FACESTATION_CLI) + " eval-correspondence";
    void SetUp() override { fs::create_directories(dir); }
    void TearDown() override { fs::remove_all(dir); }
};

TEST_F(EvalCli, HelpDocumentsEverySimulatorSetting) {
    const testing::CliRun r = testing::run_shell(dir, cli + " --help");
    ASSERT_EQ(r.status, 0) << r.err;
    for (const char* option : {"--depth-noise", "--colour-noise", "--drift", "--drift-rotation", "--click-sigma", "--distance", "--lenses",
                               "--mode", "--expressions", "--landmarks", "--auto-training", "--checks", "--reference", "--seeds"})
        EXPECT_NE(r.out.find(option), std::string::npos) << option << " missing from --help";
}

TEST_F(EvalCli, BadSettingsAreOneLineErrors) {
    for (const auto& [args, message] : std::vector<std::pair<std::string, std::string>>{
             {"--expressions odd", "--expressions takes personal or plain"},
             {"--seeds 7301-x", "--seeds takes seeds and ranges"},
             {"--landmarks guess", "--landmarks takes exact, clicks and/or auto"},
             {"--checks maybe", "--checks takes on or off"},
             {"--depth-noise -1", "must be >= 0"},
             {"--distance 100", "distance"},
             {"--landmarks auto --seeds 5001", "overlap"}}) {
        const testing::CliRun r = testing::run_shell(dir, cli + " " + args + " --poses joy");
        EXPECT_NE(r.status, 0) << args;
        EXPECT_NE(r.last_err_line().find("facestation: invalid_argument: "), std::string::npos) << args << ": " << r.err;
        EXPECT_NE(r.last_err_line().find(message), std::string::npos) << args << ": " << r.err;
    }
}

TEST_F(EvalCli, ScoresAReferenceScanAndRejectsWhatTheStationWouldRetake) {
    FACESTATION_REQUIRE_MODEL(model);
    const testing::CliRun ok = testing::run_shell(dir, cli + " --reference --seeds 7302 --poses joy --lenses middle --json");
    ASSERT_EQ(ok.status, 0) << ok.err;
    const auto j = nlohmann::json::parse(ok.out);
    EXPECT_EQ(j["simulator"]["depth_noise"], 0.0);
    EXPECT_EQ(j["simulator"]["expressions"], "plain");
    ASSERT_TRUE(j["results"].contains("none/exact/middle")) << ok.out;
    const auto& r = j["results"]["none/exact/middle"];
    EXPECT_EQ(j["scored_scans"]["exact/middle"], 1);
    EXPECT_GT(r["correspondence_mm"]["mean"].get<double>(), 0.2);
    EXPECT_LT(r["correspondence_mm"]["mean"].get<double>(), 2.0);
    EXPECT_LT(r["alignment"]["rotation_deg"]["mean"].get<double>(), 2.0);
    EXPECT_TRUE(r["folded_triangles"]["stored"].contains("mean"));
    EXPECT_TRUE(r["per_region"].contains("brows"));
    // The tele lens does not hold the face at 1.2 m: the station retakes it, so nothing is scored.
    const testing::CliRun tele = testing::run_shell(dir, cli + " --reference --seeds 7302 --poses joy --lenses tele --json");
    ASSERT_EQ(tele.status, 0) << tele.err;
    const auto t = nlohmann::json::parse(tele.out);
    ASSERT_FALSE(t["skipped"].empty()) << tele.out;
    EXPECT_EQ(t["skipped"][0]["pose"], "neutral");
    // The station's check ("retake: ...") or landmarks the scan does not hold (off the view).
    const std::string reason = t["skipped"][0]["reason"].get<std::string>();
    EXPECT_TRUE(reason.find("retake") != std::string::npos || reason.find("from the scan surface") != std::string::npos) << tele.out;
    EXPECT_FALSE(t.contains("results") && t["results"].contains("none/exact/tele")) << tele.out;
}

}  // namespace
}  // namespace facestation
