// `facestation sim dataset` and `sim contact-sheet` through the built binary: the files and the JSON,
// same seed same bytes, and bad parameters failing with a clear error and nothing written.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;

struct CliRun {
    int status;
    std::string out;
};

CliRun run(const std::string& args) {
    const std::string cmd = std::string(FACESTATION_CLI) + " " + args + " 2>/dev/null";
    FILE* p = popen(cmd.c_str(), "r");
    std::string out;
    char buf[4096];
    while (p && fgets(buf, sizeof buf, p)) out += buf;
    const int status = p ? pclose(p) : -1;
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

fs::path scratch(const std::string& name) {
    const fs::path dir = fs::temp_directory_path() / ("facestation_sim_test_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    fs::remove_all(dir / name);
    return dir / name;
}

TEST(SimCli, DatasetWritesEveryScanAndReportsItInJson) {
    const fs::path out = scratch("ds");
    const CliRun r = run("sim dataset --subjects 1 --seed 3 --mode fast --out " + out.string() + " --json");
    ASSERT_EQ(r.status, 0) << r.out;
    const auto j = nlohmann::json::parse(r.out);
    ASSERT_EQ(j["subjects"].size(), 1u);
    const auto& scans = j["subjects"][0]["scans"];
    ASSERT_EQ(scans.size(), 8u);
    EXPECT_EQ(scans[0]["pose"], "neutral");
    for (const auto& s : scans) {
        EXPECT_GT(s["valid_vertices"].get<int>(), 5000);
        for (const char* role : {"mesh", "colour", "range", "landmarks", "truth", "truth_vertices"})
            EXPECT_TRUE(fs::exists(out / s["files"][role].get<std::string>())) << role;
    }
    EXPECT_TRUE(fs::exists(out / "subject_000" / "truth" / "person.json"));
    // Same seed, same bytes.
    const fs::path again = scratch("ds2");
    ASSERT_EQ(run("sim dataset --subjects 1 --seed 3 --mode fast --out " + again.string()).status, 0);
    for (const char* f : {"subject_000/scans/joy.ply", "subject_000/scans/joy_range.fsr", "subject_000/scans/joy_colour.png"})
        EXPECT_EQ(slurp(out / f), slurp(again / f)) << f;
    const fs::path sheet = out.parent_path() / "sheet.png";
    EXPECT_EQ(run("sim contact-sheet " + out.string() + " --out " + sheet.string()).status, 0);
    EXPECT_GT(fs::file_size(sheet), 10000u);
}

TEST(SimCli, BadParametersFailClearlyAndWriteNothing) {
    const fs::path out = scratch("bad");
    for (const char* args : {"--distance 3000", "--lens fisheye", "--subjects 0", "--mode slow"}) {
        const CliRun r = run("sim dataset --out " + out.string() + " --json " + std::string(args));
        EXPECT_EQ(r.status, 2) << args;
        const auto j = nlohmann::json::parse(r.out);
        EXPECT_EQ(j["error"]["code"], "invalid_argument") << args;
        EXPECT_FALSE(fs::exists(out)) << args;
    }
    const CliRun r = run("sim dataset --subjects 1 --mode fast --json --out /proc/facestation_cannot_write/ds");
    EXPECT_NE(r.status, 0);
    EXPECT_TRUE(nlohmann::json::parse(r.out).contains("error"));
    EXPECT_FALSE(fs::exists(out.string() + ".partial"));
}

}  // namespace
