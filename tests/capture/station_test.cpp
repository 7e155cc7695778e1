// The station end to end, as its users run it: `facestation enrol --sim` enrols a simulated person
// through the real workflow, the simulated devices' protocol bytes and the quality checks, stores
// everything in a real catalogue and processes it; `facestation eval` scores the result against the
// simulator's truth. Also: SIGKILL at random moments of an enrolment, then --resume: every pose ends
// with exactly one accepted capture, every capture acknowledged before the kill is still there.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <thread>

#include <sqlite3.h>
#include <sys/file.h>
#include <fcntl.h>

#include "../cli_run.h"
#include "facestation/storage/catalogue.h"

namespace facestation::capture {
namespace {

namespace fs = std::filesystem;

struct TempDir {
    fs::path path;
    TempDir() {
        char tmpl[] = "/tmp/facestation-station-XXXXXX";
        path = ::mkdtemp(tmpl);
    }
    ~TempDir() {
        std::error_code ec;
        fs::remove_all(path, ec);
    }
};

using testing::CliRun;
using testing::slurp;

CliRun run_cli(const fs::path& dir, const std::string& args) {
    return testing::run_shell(dir, std::string(facestation_test_cli_path()) + " " + args);
}

nlohmann::json last_json_line(const std::string& out) {
    std::istringstream in(out);
    std::string line, last;
    while (std::getline(in, line))
        if (!line.empty()) last = line;
    return nlohmann::json::parse(last);
}

TEST(Station, EnrolsAndProcessesOnePersonWithinTheAccuracyTargets) {
    TempDir dir;
    const std::string data = (dir.path / "data").string();
    CliRun r = run_cli(dir.path, "enrol --sim --subject-seed 4 --behaviour still --json --data " + data);
    ASSERT_EQ(r.status, 0) << r.err << "\n(the face model is needed: run scripts/setup, or set FACESTATION_FACEKIT)";
    const auto summary = last_json_line(r.out);
    EXPECT_EQ(summary["step"], "processing_queued");
    EXPECT_EQ(summary["processed"], true);
    // Events: prompts in both languages, a sweep progress reaching 100 %, a verdict per capture.
    int prompts = 0, verdicts = 0;
    bool sweep_done = false;
    std::istringstream lines(r.out);
    for (std::string line; std::getline(lines, line);) {
        const auto e = nlohmann::json::parse(line);
        if (!e.contains("event")) continue;
        if (e["event"] == "prompt") {
            ++prompts;
            EXPECT_FALSE(e["detail"]["portuguese"].get<std::string>().empty());
        }
        if (e["event"] == "quality") ++verdicts;
        if (e["event"] == "progress" && e.value("step", "") == "sweep" && e["fraction"].get<double>() >= 1.0) sweep_done = true;
    }
    EXPECT_EQ(prompts, summary["captures"].get<int>());
    EXPECT_EQ(verdicts, summary["captures"].get<int>());
    EXPECT_TRUE(sweep_done);
    {
        storage::CatalogueOptions o;
        o.read_only = true;
        const storage::Catalogue catalogue(data, o);
        const auto subject = catalogue.registry().resolve_subject(summary["subject"].get<std::string>());
        EXPECT_EQ(catalogue.records().displacements(subject.id).size(), 7u);
        for (const auto& m : catalogue.records().displacements(subject.id)) EXPECT_EQ(m.D.rows(), 9648);
        EXPECT_TRUE(catalogue.maintenance().check().ok());
    }

    r = run_cli(dir.path, "eval --json " + data);
    ASSERT_EQ(r.status, 0) << r.err;
    const auto e = nlohmann::json::parse(r.out);
    std::printf("alignment %.3f deg %.3f mm (whole face %.3f deg %.3f mm); matrix RMS %.3f mm (naive %.3f); correspondence %.3f mm; "
                "landmarks %.3f mm\n",
                e["alignment"]["rotation_deg"]["mean"].get<double>(), e["alignment"]["translation_mm"]["mean"].get<double>(),
                e["alignment"]["whole_face"]["rotation_deg"]["mean"].get<double>(),
                e["alignment"]["whole_face"]["translation_mm"]["mean"].get<double>(), e["matrix_rms_mm"]["mean"].get<double>(),
                e["matrix_rms_mm"]["naive"]["mean"].get<double>(), e["correspondence_mm"]["mean"].get<double>(),
                e["landmark_mm"]["mean"].get<double>());
    EXPECT_EQ(e["poses_evaluated"], 7);
    EXPECT_LE(e["alignment"]["rotation_deg"]["mean"].get<double>(), 0.5);
    EXPECT_LE(e["alignment"]["translation_mm"]["mean"].get<double>(), 0.5);
    EXPECT_LT(e["matrix_rms_mm"]["mean"].get<double>(), e["matrix_rms_mm"]["naive"]["mean"].get<double>());
    EXPECT_GT(e["landmark_mm"]["mean"].get<double>(), 0.1) << "the simulated operator clicks with an error";
}

TEST(Station, ResumesAfterSigkillWithoutLosingOrRepeatingCaptures) {
    std::mt19937 rng(20261213);
    for (int round = 0; round < 2; ++round) {
        TempDir dir;
        const std::string data = (dir.path / "data").string();
        const pid_t child = ::fork();
        ASSERT_GE(child, 0);
        if (child == 0) {
            const std::string out = (dir.path / "killed.txt").string();
            ::execl("/bin/sh", "sh", "-c",
                    (std::string(facestation_test_cli_path()) + " enrol --sim --no-process --subject-seed 6 --json --data " + data + " >" +
                     out + " 2>&1")
                        .c_str(),
                    static_cast<char*>(nullptr));
            ::_exit(127);
        }
        // Kill somewhere between the device check and the last pose. The clock starts when the station
        // reports its device check (the enrolment has begun), not at fork: under load the start-up alone
        // can take seconds, and a kill before the enrolment began tests nothing.
        const auto started = std::chrono::steady_clock::now();
        while (slurp(dir.path / "killed.txt").find("\"step\":\"device_check\"") == std::string::npos) {
            ASSERT_LT(std::chrono::steady_clock::now() - started, std::chrono::seconds(60)) << "the station never started";
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(std::uniform_int_distribution<int>(0, 6500)(rng)));
        ::kill(0 - child, 0);  // (no process group: the shell and the station are killed below)
        const std::string pkill = "pkill -KILL -f 'enrol --sim --no-process --subject-seed 6 --json --data " + data + "'";
        (void)std::system(pkill.c_str());
        int status = 0;
        ::waitpid(child, &status, 0);

        // What the catalogue had acknowledged when the station died.
        std::map<std::int64_t, std::string> before;  // accepted capture id -> pose
        {
            storage::CatalogueOptions o;
            o.read_only = true;
            const storage::Catalogue catalogue(data, o);
            for (const auto& s : catalogue.registry().subjects())
                for (const auto& c : catalogue.records().subject_captures(s.id))
                    if (c.verdict == storage::CaptureVerdict::kAccepted) before[c.id.value] = c.pose;
        }
        const CliRun r = run_cli(dir.path, "enrol --sim --resume --no-process --json --data " + data);
        if (r.status != 0 && r.err.find("no enrolment in progress") != std::string::npos) {
            // Killed after the enrolment ended: then it must be complete.
            EXPECT_EQ(before.size(), 8u) << slurp(dir.path / "killed.txt");
            continue;
        }
        ASSERT_EQ(r.status, 0) << r.err;
        EXPECT_EQ(last_json_line(r.out)["step"], "processing_queued");
        storage::CatalogueOptions o;
        o.read_only = true;
        const storage::Catalogue catalogue(data, o);
        ASSERT_EQ(catalogue.registry().subjects().size(), 1u);
        std::map<std::string, int> accepted;
        for (const auto& c : catalogue.records().subject_captures(catalogue.registry().subjects()[0].id))
            if (c.verdict == storage::CaptureVerdict::kAccepted) ++accepted[c.pose];
        EXPECT_EQ(accepted.size(), 8u);
        for (const auto& [pose, n] : accepted) EXPECT_EQ(n, 1) << pose << " accepted more than once";
        for (const auto& [id, pose] : before)
            EXPECT_EQ(catalogue.records().capture(storage::CaptureId(id)).verdict, storage::CaptureVerdict::kAccepted) << pose << " was lost";
        EXPECT_EQ(catalogue.job_queue().jobs().size(), 1u);
        EXPECT_TRUE(catalogue.maintenance().check().ok());
    }
}

// A state file whose acknowledged captures the catalogue lost (as a cut or flipped WAL loses them):
// the resume names the lost poses and takes them again, never reusing their ids; a second resume of
// the same enrolment while one runs is refused with busy before any scan.
TEST(Station, ResumeRetakesPosesTheCatalogueLostAndRefusesASecondRunner) {
    TempDir dir;
    const std::string data = (dir.path / "data").string();
    CliRun r = run_cli(dir.path, "enrol --sim --poses neutral,joy,fear --no-process --behaviour still --subject-seed 3 --json --data " + data);
    ASSERT_EQ(r.status, 0) << r.err;
    std::int64_t subject = 0, session = 0;
    std::map<std::string, std::int64_t> ids;
    {
        storage::CatalogueOptions o;
        o.read_only = true;
        const storage::Catalogue catalogue(data, o);
        subject = catalogue.registry().subjects().at(0).id.value;
        session = catalogue.records().sessions(catalogue.registry().subjects()[0].id).at(0).id.value;
        for (const auto& c : catalogue.records().subject_captures(catalogue.registry().subjects()[0].id))
            if (c.verdict == storage::CaptureVerdict::kAccepted) ids[c.pose] = c.id.value;
    }
    ASSERT_EQ(ids.size(), 3u);
    // The catalogue loses joy and fear (their rows gone; the session open again), while the state file,
    // saved while fear was being taken, still names neutral's and joy's captures.
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open((fs::path(data) / "catalogue.db").c_str(), &db), SQLITE_OK);
    const std::string sql = "PRAGMA foreign_keys = ON; DELETE FROM captures WHERE id IN (" + std::to_string(ids["joy"]) + "," +
                            std::to_string(ids["fear"]) + "); UPDATE sessions SET state = 'open', ended_ms = NULL; DELETE FROM jobs;";
    ASSERT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
    sqlite3_close(db);
    auto pose = [](const std::string& name, const std::string& status, std::int64_t id) {
        return nlohmann::json{{"pose", name}, {"status", status}, {"attempts", id ? 1 : 0}, {"rejections", nlohmann::json::array()},
                              {"capture_id", id ? std::to_string(id) : ""}, {"accepted_by_operator", false}};
    };
    const nlohmann::json enrolment{{"format", "facestation-enrolment"}, {"version", 1}, {"step", "pose"}, {"current", 2},
                                   {"max_attempts", 3}, {"purposes", {"capture", "research"}}, {"operator", "simulated operator"},
                                   {"poses", {pose("neutral", "accepted", ids["neutral"]), pose("joy", "accepted", ids["joy"]), pose("fear", "pending", 0)}}};
    const fs::path state = fs::path(data) / ("enrolment-" + std::to_string(subject) + ".json");
    std::ofstream(state) << nlohmann::json{{"format", "facestation-station-state"}, {"version", 1}, {"subject", subject}, {"session", session},
                                           {"last_capture", ids["joy"]}, {"enrolment", enrolment}}.dump();
    std::ofstream(state.string() + ".sim") << nlohmann::json{{"subject", subject}, {"seed", 3}}.dump();

    // Another station holds the enrolment: busy, at once, nothing scanned.
    {
        const int fd = ::open((state.string() + ".lock").c_str(), O_RDWR | O_CREAT, 0644);
        ASSERT_EQ(::flock(fd, LOCK_EX), 0);
        r = run_cli(dir.path, "enrol --sim --resume --no-process --behaviour still --data " + data);
        ::close(fd);
        EXPECT_EQ(r.status, 10) << r.err;
        EXPECT_NE(r.err.find("busy: the enrolment in"), std::string::npos) << r.err;
        EXPECT_NE(r.err.find("is being run by process"), std::string::npos) << r.err;
    }
    r = run_cli(dir.path, "enrol --sim --resume --no-process --behaviour still --json --data " + data);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("the catalogue lost 1 acknowledged pose(s): joy (capture " + std::to_string(ids["joy"]) + "); they are taken again"),
              std::string::npos)
        << r.out;
    EXPECT_EQ(last_json_line(r.out)["step"], "processing_queued");
    storage::CatalogueOptions o;
    o.read_only = true;
    const storage::Catalogue catalogue(data, o);
    std::map<std::string, std::int64_t> now;
    for (const auto& c : catalogue.records().subject_captures(storage::SubjectId(subject)))
        if (c.verdict == storage::CaptureVerdict::kAccepted) now[c.pose] = c.id.value;
    ASSERT_EQ(now.size(), 3u);
    EXPECT_EQ(now["neutral"], ids["neutral"]);
    // Retaken under new ids: none of the lost ones is given again.
    EXPECT_GT(now["joy"], ids["fear"]);
    EXPECT_GT(now["fear"], ids["fear"]);
}

// A kill inside the transaction that creates the subject, its consent, its session and the state file
// leaves a state file naming a subject the catalogue never committed: the resume says so, removes the
// leftovers, and nothing is stranded (check finds no subject without consent, no open session).
TEST(Station, AnEnrolmentKilledAsItBeganIsReportedAsNeverRecordedAndLeavesNothing) {
    TempDir dir;
    const std::string data = (dir.path / "data").string();
    ASSERT_EQ(run_cli(dir.path, "catalogue init --data " + data).status, 0);
    const nlohmann::json enrolment{{"format", "facestation-enrolment"}, {"version", 1}, {"step", "device_check"}, {"current", -1},
                                   {"max_attempts", 3}, {"purposes", {"capture", "research"}}, {"operator", "simulated operator"},
                                   {"poses", {{{"pose", "neutral"}, {"status", "pending"}, {"attempts", 0}, {"rejections", nlohmann::json::array()},
                                               {"capture_id", ""}, {"accepted_by_operator", false}}}}};
    const fs::path state = fs::path(data) / "enrolment-1.json";
    std::ofstream(state) << nlohmann::json{{"format", "facestation-station-state"}, {"version", 1}, {"subject", 1}, {"session", 1},
                                           {"last_capture", 0}, {"enrolment", enrolment}}.dump();
    std::ofstream(state.string() + ".sim") << nlohmann::json{{"subject", 1}, {"seed", 3}}.dump();
    CliRun r = run_cli(dir.path, "enrol --sim --resume --no-process --data " + data);
    EXPECT_EQ(r.status, 3) << r.err;
    EXPECT_NE(r.err.find("stopped as it began and was never recorded"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(state));
    EXPECT_FALSE(fs::exists(state.string() + ".sim"));
    r = run_cli(dir.path, "catalogue check --json --data " + data);
    ASSERT_EQ(r.status, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_TRUE(j["stranded_subjects"].empty());
    EXPECT_TRUE(j["open_sessions"].empty());
}

}  // namespace
}  // namespace facestation::capture
