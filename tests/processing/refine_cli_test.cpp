// `facestation correspond --refine` end to end through the real binary: each method name is accepted
// (none, nicp, flow, both) on a simulated expression against its corresponded neutral, and an unknown
// method or flow without the colour images gives a one-line error and a non-zero exit status.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "../cli_run.h"
#include "facestation/core/image_io.h"
#include "facestation/core/mesh_io.h"
#include "facestation/processing/landmark_file.h"
#include "facestation/processing/pipeline.h"
#include "facestation/sim/person_scan.h"
#include "test_data.h"

namespace fs = std::filesystem;

namespace facestation {
namespace {

TEST(RefineCli, EveryMethodNameIsAcceptedAndAnUnknownOneIsAOneLineError) {
    FACESTATION_REQUIRE_MODEL(model);
    const fs::path dir = fs::temp_directory_path() / ("fs_refine_cli_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const sim::Person person = sim::make_person(model, 4);
    const sim::AlbedoTexture albedo = sim::paint_albedo(model, person);
    for (const auto& [name, pose] : {std::pair{"neutral", Pose::kNeutral}, std::pair{"joy", Pose::kJoy}}) {
        const sim::PersonScan s = sim::scan_person(model, person, albedo, pose, 0);
        write_ply(dir / (std::string(name) + "_raw.ply"), s.scan.scan.raw);
        write_png(dir / (std::string(name) + ".png"), s.scan.scan.colour);
        std::ofstream(dir / (std::string(name) + ".json")) << processing::format_landmarks(s.truth.landmarks);
    }
    const std::string cli = FACESTATION_CLI;
    const auto d = [&](const char* f) { return "'" + (dir / f).string() + "'"; };
    const testing::CliRun neutral =
        testing::run_shell(dir, cli + " correspond --scan " + d("neutral_raw.ply") + " --landmarks " + d("neutral.json") + " --out " + d("neutral.ply"));
    ASSERT_EQ(neutral.status, 0) << neutral.err;
    const std::string joy = cli + " correspond --scan " + d("joy_raw.ply") + " --landmarks " + d("joy.json") + " --neutral " + d("neutral.ply") +
                            " --colour " + d("joy.png") + " --neutral-scan " + d("neutral_raw.ply") + " --neutral-colour " + d("neutral.png");
    // The default: nicp when a neutral is given (the station's default, PipelineOptions::refine).
    const testing::CliRun by_default = testing::run_shell(dir, joy + " --json --out " + d("joy_default.ply"));
    EXPECT_EQ(by_default.status, 0) << by_default.err;
    EXPECT_NE(by_default.out.find("\"method\":\"nicp\""), std::string::npos) << by_default.out;
    EXPECT_EQ(processing::PipelineOptions{}.refine, processing::RefineMethod::kNicp);
    for (const std::string method : {"none", "nicp", "flow", "both"}) {
        const auto out = dir / ("joy_" + method + ".ply");
        const testing::CliRun r = testing::run_shell(dir, joy + " --json --refine " + method + " --out '" + out.string() + "'");
        EXPECT_EQ(r.status, 0) << method << ": " << r.err;
        EXPECT_TRUE(fs::exists(out)) << method;
        EXPECT_NE(r.out.find("\"method\":\"" + method + "\""), std::string::npos) << r.out;
        if (method == "flow" || method == "both") {
            EXPECT_NE(r.out.find("\"flow\""), std::string::npos) << r.out;
        }
    }
    const testing::CliRun unknown = testing::run_shell(dir, joy + " --refine optical --out " + d("joy_bad.ply"));
    EXPECT_NE(unknown.status, 0);
    EXPECT_NE(unknown.last_err_line().find("--refine takes none, nicp, flow or both"), std::string::npos) << unknown.err;
    EXPECT_EQ(std::count(unknown.err.begin(), unknown.err.end(), '\n'), 1) << unknown.err;
    EXPECT_FALSE(fs::exists(dir / "joy_bad.ply"));
    const testing::CliRun colourless = testing::run_shell(dir, cli + " correspond --scan " + d("joy_raw.ply") + " --landmarks " + d("joy.json") +
                                                                   " --neutral " + d("neutral.ply") + " --refine flow --out " + d("joy_bad.ply"));
    EXPECT_NE(colourless.status, 0);
    EXPECT_NE(colourless.last_err_line().find("needs --colour"), std::string::npos) << colourless.err;
    EXPECT_FALSE(fs::exists(dir / "joy_bad.ply"));
    // Every command that processes takes the same choice, and refuses a bad one before doing anything.
    for (const std::string command : {"process", "enrol --sim", "serve --sim --port 0", "fleet submit S-X"}) {
        const testing::CliRun r = testing::run_shell(dir, cli + " " + command + " --refine optical --data " + d("station"));
        EXPECT_NE(r.status, 0) << command;
        EXPECT_NE(r.last_err_line().find("--refine takes none, nicp, flow or both"), std::string::npos) << command << ": " << r.err;
    }
    EXPECT_FALSE(fs::exists(dir / "station" / "catalogue.db"));
    fs::remove_all(dir);
}

}  // namespace
}  // namespace facestation
