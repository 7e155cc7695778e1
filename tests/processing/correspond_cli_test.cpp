// `facestation correspond` end to end through the real binary: good input, and every kind of bad input
// gives a one-line error, a non-zero exit status and no output file.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "facestation/core/mesh_io.h"
#include "facestation/processing/landmark_file.h"
#include "facestation/sim/resampled_face.h"
#include "test_data.h"

using namespace facestation;
namespace fs = std::filesystem;

namespace {

struct CliResult {
    int status;
    std::string out;
};

// Each test runs in its own process under ctest, so the pid keeps parallel tests apart.
std::string stderr_path() { return (fs::temp_directory_path() / ("fs_cli_stderr_" + std::to_string(::getpid()))).string(); }

CliResult run_cli(const std::string& args) {
    const std::string cmd = std::string(FACESTATION_CLI) + " " + args + " 2>" + stderr_path();
    CliResult r{-1, {}};
    FILE* p = popen(cmd.c_str(), "r");
    if (!p) return r;
    char buf[4096];
    std::size_t n;
    while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
    const int st = pclose(p);
    r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    return r;
}

std::string stderr_text() {
    std::ifstream in(stderr_path());
    return std::string((std::istreambuf_iterator<char>(in)), {});
}

void write_text(const fs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }

class CorrespondCli : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() / ("fs_cli_" + std::to_string(::getpid()));
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }

    // A valid scan and landmark file from the model.
    bool make_inputs() {
        const auto* model = facestation::testing::face_model_or_fail();
        if (!model) return false;
        const auto face = sim::make_resampled_face(*model, 5);
        write_ply(dir_ / "scan.ply", face.scan.mesh);
        write_text(dir_ / "lm.json", processing::format_landmarks(face.landmarks));
        landmarks_ = face.landmarks;
        return true;
    }

    // Runs with the given scan and landmark files and checks the failure contract.
    void expect_failure(const fs::path& scan, const fs::path& lm, const std::string& needle) {
        const fs::path out = dir_ / "out.ply";
        const CliResult r = run_cli("correspond --scan " + scan.string() + " --landmarks " + lm.string() + " --out " + out.string());
        const std::string err = stderr_text();
        EXPECT_NE(r.status, 0) << err;
        EXPECT_FALSE(fs::exists(out)) << "output left behind";
        EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
        EXPECT_NE(err.find(needle), std::string::npos) << "stderr: " << err;
    }

    fs::path dir_;
    Positions landmarks_;
};

}  // namespace

TEST_F(CorrespondCli, CorrespondsAScanAndReportsJson) {
    if (!make_inputs()) return;
    const CliResult r = run_cli("correspond --scan " + (dir_ / "scan.ply").string() + " --landmarks " + (dir_ / "lm.json").string() +
                          " --out " + (dir_ / "out.ply").string() + " --json");
    ASSERT_EQ(r.status, 0) << stderr_text();
    const auto j = nlohmann::json::parse(r.out);
    ASSERT_EQ(j["levels"].size(), 5u);
    EXPECT_EQ(j["levels"][4]["vertices"], 9648);
    EXPECT_EQ(j["levels"][4]["triangles"], 18944);
    EXPECT_EQ(read_mesh(dir_ / "out.ply").V.rows(), 9648);
}

TEST_F(CorrespondCli, DemoNeedsNoInput) {
    const CliResult r = run_cli("correspond --demo --json --levels 2");
    ASSERT_EQ(r.status, 0) << stderr_text();
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["levels"].size(), 3u);
    EXPECT_TRUE(j.contains("surface_error_mm"));
    EXPECT_LT(j["surface_error_mm"]["mean"].get<double>(), 0.5);
}

TEST_F(CorrespondCli, MissingScan) {
    if (!make_inputs()) return;
    expect_failure(dir_ / "nope.ply", dir_ / "lm.json", "no such file");
}

TEST_F(CorrespondCli, EmptyScan) {
    if (!make_inputs()) return;
    write_text(dir_ / "empty.ply", "");
    expect_failure(dir_ / "empty.ply", dir_ / "lm.json", "corrupt");
}

TEST_F(CorrespondCli, TruncatedScan) {
    if (!make_inputs()) return;
    fs::copy_file(dir_ / "scan.ply", dir_ / "cut.ply");
    fs::resize_file(dir_ / "cut.ply", fs::file_size(dir_ / "cut.ply") / 2);
    expect_failure(dir_ / "cut.ply", dir_ / "lm.json", "truncated");
}

TEST_F(CorrespondCli, NonManifoldScan) {
    if (!make_inputs()) return;
    Mesh m = read_mesh(dir_ / "scan.ply");
    m.F.conservativeResize(m.F.rows() + 2, 3);
    m.F.row(m.F.rows() - 2) << m.F(0, 0), m.F(0, 1), 7;
    m.F.row(m.F.rows() - 1) << m.F(0, 1), m.F(0, 0), 9;
    write_ply(dir_ / "nm.ply", m);
    expect_failure(dir_ / "nm.ply", dir_ / "lm.json", "non-manifold");
}

TEST_F(CorrespondCli, NanCoordinate) {
    if (!make_inputs()) return;
    write_text(dir_ / "nan.ply",
               "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
               "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 nan\n0 1 0\n3 0 1 2\n");
    expect_failure(dir_ / "nan.ply", dir_ / "lm.json", "NaN");
}

TEST_F(CorrespondCli, BadLandmarkFiles) {
    if (!make_inputs()) return;
    auto j = nlohmann::json::parse(processing::format_landmarks(landmarks_));
    auto missing = j;
    missing["landmarks"].erase(missing["landmarks"].begin() + 5);
    write_text(dir_ / "missing.json", missing.dump());
    expect_failure(dir_ / "scan.ply", dir_ / "missing.json", "is missing");
    auto duplicated = j;
    duplicated["landmarks"].push_back(j["landmarks"][3]);
    write_text(dir_ / "dup.json", duplicated.dump());
    expect_failure(dir_ / "scan.ply", dir_ / "dup.json", "appears twice");
    auto unknown = j;
    unknown["landmarks"][0]["name"] = "third_eye";
    write_text(dir_ / "unknown.json", unknown.dump());
    expect_failure(dir_ / "scan.ply", dir_ / "unknown.json", "third_eye");
    auto far = j;
    far["landmarks"][37]["position"][2] = far["landmarks"][37]["position"][2].get<double>() + 40.0;
    write_text(dir_ / "far.json", far.dump());
    expect_failure(dir_ / "scan.ply", dir_ / "far.json", "from the scan surface");
    write_text(dir_ / "broken.json", "{\"landmarks\": [");
    expect_failure(dir_ / "scan.ply", dir_ / "broken.json", "not valid JSON");
}

TEST_F(CorrespondCli, UsageErrorsExitNonZero) {
    EXPECT_EQ(run_cli("correspond --levels 7 --demo").status, 2);
    EXPECT_EQ(run_cli("correspond").status, 2);
    EXPECT_EQ(run_cli("no-such-command").status, 2);
    EXPECT_EQ(run_cli("correspond --help").status, 0);
}

TEST_F(CorrespondCli, DegenerateLandmarksAreRefusedWithALandmarkNamed) {
    if (!make_inputs()) return;
    // All 48 on one point (the nose tip): once accepted with 8,226 fallbacks and the mesh 92 mm off.
    auto j = nlohmann::json::parse(processing::format_landmarks(landmarks_));
    auto one_point = j;
    for (auto& l : one_point["landmarks"]) l["position"] = j["landmarks"][20]["position"];
    write_text(dir_ / "point.json", one_point.dump());
    expect_failure(dir_ / "scan.ply", dir_ / "point.json", "is at the same point as \"");
    // All on one line through two of them.
    auto line = j;
    const double x0 = j["landmarks"][0]["position"][0], y0 = j["landmarks"][0]["position"][1], z0 = j["landmarks"][0]["position"][2];
    for (std::size_t i = 0; i < line["landmarks"].size(); ++i) line["landmarks"][i]["position"] = {x0 + 2.0 * static_cast<double>(i), y0, z0};
    write_text(dir_ / "line.json", line.dump());
    expect_failure(dir_ / "scan.ply", dir_ / "line.json", "lie on one line (landmark \"");
}

TEST_F(CorrespondCli, OutputWithAnotherExtensionThanPlyIsRefused) {
    if (!make_inputs()) return;
    const CliResult r = run_cli("correspond --scan " + (dir_ / "scan.ply").string() + " --landmarks " + (dir_ / "lm.json").string() +
                                " --out " + (dir_ / "x.obj").string());
    const std::string err = stderr_text();
    EXPECT_EQ(r.status, 2) << err;
    EXPECT_NE(err.find("invalid_argument: --out"), std::string::npos) << err;
    EXPECT_NE(err.find("give a name ending in .ply"), std::string::npos) << err;
    EXPECT_FALSE(fs::exists(dir_ / "x.obj"));
}

TEST_F(CorrespondCli, TheCraftedPlyThatCorruptedTheHeapIsOneLineOfError) {
    if (!make_inputs()) return;
    std::string ply = "ply\nformat binary_little_endian 1.0\nelement vertex 6148914691236517206\nproperty float x\nproperty float y\n"
                      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
    ply.resize(307, '\x01');
    write_text(dir_ / "wrap.ply", ply);
    expect_failure(dir_ / "wrap.ply", dir_ / "lm.json", "invalid_argument: ");
    // As the neutral of a refinement, too (once "double free or corruption").
    const CliResult r = run_cli("correspond --scan " + (dir_ / "scan.ply").string() + " --landmarks " + (dir_ / "lm.json").string() +
                                " --neutral " + (dir_ / "wrap.ply").string() + " --out " + (dir_ / "out.ply").string());
    EXPECT_EQ(r.status, 2) << stderr_text();
    EXPECT_NE(stderr_text().find("more than the limit of 20000000"), std::string::npos) << stderr_text();
}
