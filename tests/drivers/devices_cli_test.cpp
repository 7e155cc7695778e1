// `facestation devices ...` end to end on simulated devices: list, scan (with --json and each
// --fault), lights, camera.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

namespace {

struct Run {
    int status = -1;
    std::string out;
};

Run run(const std::string& args) {
    Run r;
    const std::string command = std::string(FACESTATION_CLI) + " " + args + " 2>/dev/null";
    FILE* p = ::popen(command.c_str(), "r");
    if (!p) return r;
    std::array<char, 4096> buf{};
    while (const auto n = std::fread(buf.data(), 1, buf.size(), p)) r.out.append(buf.data(), n);
    const int st = ::pclose(p);
    r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    return r;
}

std::filesystem::path temp_dir(const std::string& name) {
    auto d = std::filesystem::temp_directory_path() / ("facestation_devices_" + name + "_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
}

TEST(DevicesCli, ListsTheSimulatedDevices) {
    const auto r = run("devices list --sim");
    EXPECT_EQ(r.status, 0);
    EXPECT_NE(r.out.find("scanner"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("lights"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("camera"), std::string::npos) << r.out;
}

TEST(DevicesCli, ScanPrintsTheFiguresAndWritesTheImages) {
    const auto dir = temp_dir("scan");
    const auto r = run("devices scan --sim --time-scale 0.01 --out " + dir.string() + " --json");
    ASSERT_EQ(r.status, 0) << r.out;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_GT(j.at("valid_vertices").get<int>(), 30000);
    EXPECT_GE(j.at("payload_bytes").get<double>() / j.at("bus_bytes").get<double>(), 0.98);
    EXPECT_GT(j.at("seconds").get<double>(), 0.0);
    EXPECT_TRUE(std::filesystem::exists(dir / "colour.png"));
    EXPECT_TRUE(std::filesystem::exists(dir / "range.fsr"));
    std::filesystem::remove_all(dir);
}

TEST(DevicesCli, EachFaultGivesItsErrorCodeOrIsCured) {
    const auto dir = temp_dir("fault");
    // Persistent faults: the exit status is the code's (README: timeout 6, disconnected 7, protocol 8, device 9).
    const std::pair<const char*, int> expected[] = {{"unplug", 7}, {"stall", 9},  {"timeout", 6}, {"corrupt", 8},
                                                    {"drop", 6},   {"duplicate", 0}, {"reset", 9}};
    for (const auto& [fault, status] : expected) {
        const auto r = run("devices scan --sim --time-scale 0.01 --out " + dir.string() + " --fault " + fault + " --json");
        EXPECT_EQ(r.status, status) << fault << ": " << r.out;
        const auto j = nlohmann::json::parse(r.out, nullptr, false);
        ASSERT_FALSE(j.is_discarded()) << fault << ": " << r.out;
        if (status != 0) {
            EXPECT_TRUE(j.contains("error")) << fault << ": " << r.out;
        }
    }
    std::filesystem::remove_all(dir);
}

TEST(DevicesCli, SetsTheLights) {
    const auto r = run("devices lights --sim --time-scale 0.01 --level 0.8");
    EXPECT_EQ(r.status, 0) << r.out;
    EXPECT_NE(r.out.find("0.8"), std::string::npos) << r.out;
}

TEST(DevicesCli, TakesACameraSnapshot) {
    const auto dir = temp_dir("camera");
    const auto png = dir / "snap.png";
    const auto r = run("devices camera --sim --time-scale 0.01 --snapshot " + png.string());
    EXPECT_EQ(r.status, 0) << r.out;
    EXPECT_GT(std::filesystem::file_size(png), 1000u);
    std::filesystem::remove_all(dir);
}

TEST(DevicesCli, ARecordedScanReplaysToTheSameFigures) {
    const auto dir = temp_dir("replay");
    const auto rec = (dir / "session.rec").string();
    const auto recorded = run("devices scan --sim --time-scale 0.01 --mode fast --out " + dir.string() + " --record " + rec + " --json");
    ASSERT_EQ(recorded.status, 0) << recorded.out;
    const auto replayed = run("devices scan --replay " + rec + " --mode fast --out " + (dir / "again").string() + " --json");
    ASSERT_EQ(replayed.status, 0) << replayed.out;
    EXPECT_EQ(nlohmann::json::parse(recorded.out).at("valid_vertices"), nlohmann::json::parse(replayed.out).at("valid_vertices"));
    std::filesystem::remove_all(dir);
}

TEST(DevicesCli, RejectsAnUnknownFault) {
    EXPECT_EQ(run("devices scan --sim --out /tmp --fault fire").status, 2);
}

}  // namespace
