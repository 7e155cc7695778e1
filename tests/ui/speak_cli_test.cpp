// `facestation speak` and `facestation visemes build|list` as users run them, on one simulated person
// enrolled once and the viseme set built once: the timeline JSON has a frame per 1/fps over the audio,
// the WAV holds the audio the JSON times, the MP4 carries H.264 video and AAC audio of the same length,
// the .glb animates its morph targets over the audio's duration with the WAV beside it (and passes the
// Khronos validator), text comes from
// standard input with --text -, and bad input fails with one line and writes nothing.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "../cli_run.h"
#include "../source_dir.h"
#include "facestation/storage/catalogue.h"

namespace facestation {
namespace {

namespace fs = std::filesystem;
using testing::CliRun;
using testing::run_shell;
using testing::slurp;

class SpeakCli : public ::testing::Test {
protected:
    // Enrolled and built once across ctest's processes (keyed by the executable, serialised by flock),
    // as the animation suite does.
    static void SetUpTestSuite() {
        std::error_code ec;
        const fs::path here = fs::read_symlink("/proc/self/exe", ec).parent_path();
        struct stat st {};
        ::stat(facestation_test_cli_path(), &st);
        const std::string key = "speak-enrolled-" + std::to_string(st.st_size) + "-" + std::to_string(st.st_mtim.tv_sec) + "-" +
                                std::to_string(st.st_mtim.tv_nsec);
        const fs::path fixture = here / key;
        data_ = fixture / "data";
        const int lock = ::open((here / "speak-enrolled.lock").c_str(), O_CREAT | O_RDWR, 0644);
        ::flock(lock, LOCK_EX);
        if (!fs::exists(fixture / "subject.txt")) {
            for (const auto& e : fs::directory_iterator(here, ec))
                if (e.path().filename().string().rfind("speak-enrolled-", 0) == 0 && e.is_directory()) fs::remove_all(e.path(), ec);
            fs::create_directories(fixture);
            const std::string cli = facestation_test_cli_path();
            const auto r = run_shell(fixture, cli + " enrol --sim --subject-seed 6 --json --data " + data_.string());
            const auto b = run_shell(fixture, cli + " visemes build --json --data " + data_.string());
            if (r.status == 0 && b.status == 0) {
                std::istringstream in(r.out);
                std::string line, last;
                while (std::getline(in, line))
                    if (!line.empty()) last = line;
                storage::Catalogue c(data_);
                c.registry().add_subject(storage::NewSubject("S-EMPTY001"));
                build_json_ = b.out;
                std::ofstream(fixture / "build.json") << b.out;
                std::ofstream(fixture / "subject.txt") << nlohmann::json::parse(last).at("subject").get<std::string>();
            } else {
                setup_err_ = "enrol (" + std::to_string(r.status) + "): " + r.err + "\nvisemes build (" + std::to_string(b.status) + "): " + b.err;
            }
        }
        subject_ = slurp(fixture / "subject.txt");
        build_json_ = slurp(fixture / "build.json");
        ::flock(lock, LOCK_UN);
        ::close(lock);
    }
    void SetUp() override {
        ASSERT_FALSE(subject_.empty()) << setup_err_ << "\n(the face model is needed: run scripts/setup, or set FACESTATION_FACEKIT)";
        char tmpl[] = "/tmp/facestation-speakcli-XXXXXX";
        dir_ = ::mkdtemp(tmpl);
    }
    void TearDown() override {
        std::error_code ec;
        fs::remove_all(dir_, ec);
    }
    CliRun cli(const std::string& args) const {
        return run_shell(dir_, std::string(facestation_test_cli_path()) + " " + args + " --data " + data_.string());
    }
    std::string speak(const std::string& rest) const { return "speak --subject " + subject_ + " " + rest; }

    static inline fs::path data_;
    static inline std::string subject_, setup_err_, build_json_;
    fs::path dir_;
};

const char* kSentence = "\"Please buy me a map of old Rome.\"";

TEST_F(SpeakCli, VisemesBuildAndListDescribeTheArtificialSet) {
    const auto b = nlohmann::json::parse(build_json_);
    EXPECT_NEAR(b["head_vertices"].get<double>(), 6000.0, 60.0);
    EXPECT_EQ(b["corresponded_vertices"], 9648);
    EXPECT_EQ(b["poses"].size(), 15u);
    const auto r = cli("visemes list --json");
    ASSERT_EQ(r.status, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    ASSERT_EQ(j["sets"].size(), 1u);
    EXPECT_EQ(j["sets"][0]["name"], "VISEMES-ICT");
    EXPECT_EQ(j["sets"][0]["poses"].size(), 15u);
}

TEST_F(SpeakCli, TimelineJsonHasAFramePerStepOverTheAudio) {
    const auto out = dir_ / "talk.json";
    const auto r = cli(speak("--text " + std::string(kSentence) + " --fps 25 --expression joy=0.4 --json --out " + out.string()));
    ASSERT_EQ(r.status, 0) << r.err;
    const auto res = nlohmann::json::parse(r.out);
    const auto tl = nlohmann::json::parse(slurp(out));
    const double dur = res["duration_s"];
    EXPECT_GT(dur, 1.0);
    EXPECT_EQ(tl["frames"].size(), static_cast<std::size_t>(std::ceil(dur * 25 - 1e-9)) + 1);
    EXPECT_NEAR(tl["frames"].back()["t"].get<double>(), dur, 1.0 / 25);
    EXPECT_TRUE(res["unmapped_phonemes"].empty());
    // The bilabials of "please buy me a map" show as pp, the open vowels as aa; joy is held mid-sentence.
    bool pp = false, aa = false;
    for (const auto& s : tl["segments"]) {
        pp |= s["name"] == "pp";
        aa |= s["name"] == "aa";
    }
    EXPECT_TRUE(pp && aa);
    EXPECT_NEAR(tl["frames"][tl["frames"].size() / 2]["expression"]["joy"].get<double>(), 0.4, 1e-9);
    // The same words from a file give the same timeline.
    std::ofstream(dir_ / "words.txt") << "Please buy me a map of old Rome.";
    const auto out2 = dir_ / "file.json";
    const auto r2 = cli(speak("--text-file " + (dir_ / "words.txt").string() + " --fps 25 --expression joy=0.4 --out " + out2.string()));
    ASSERT_EQ(r2.status, 0) << r2.err;
    EXPECT_EQ(nlohmann::json::parse(slurp(out2))["frames"], tl["frames"]);
}

TEST_F(SpeakCli, WavFromStandardInputHoldsTheTimedAudio) {
    const auto out = dir_ / "talk.wav";
    const auto r = run_shell(dir_, "echo 'Olá, tudo bem?' | " + std::string(facestation_test_cli_path()) + " " +
                                       speak("--text - --lang pt --json --out " + out.string()) + " --data " + data_.string());
    ASSERT_EQ(r.status, 0) << r.err;
    const auto res = nlohmann::json::parse(r.out);
    EXPECT_EQ(res["voice"], "pt-br");
    const std::string w = slurp(out);
    ASSERT_GT(w.size(), 44u);
    EXPECT_EQ(w.substr(0, 4), "RIFF");
    std::uint32_t data_bytes = 0;
    std::memcpy(&data_bytes, w.data() + 40, 4);
    EXPECT_EQ(data_bytes, w.size() - 44);
    EXPECT_NEAR(data_bytes / 2.0 / res["sample_rate"].get<double>(), res["duration_s"].get<double>(), 1e-6);
}

TEST_F(SpeakCli, Mp4CarriesH264AndAacOfTheSameLength) {
    const auto out = dir_ / "talk.mp4";
    const auto r = cli(speak("--text " + std::string(kSentence) + " --json --out " + out.string()));
    ASSERT_EQ(r.status, 0) << r.err;
    const double dur = nlohmann::json::parse(r.out)["duration_s"];
    const auto p = run_shell(dir_, "ffprobe -v error -show_entries stream=codec_name,duration -of json '" + out.string() + "'");
    ASSERT_EQ(p.status, 0) << p.err;
    const auto streams = nlohmann::json::parse(p.out)["streams"];
    ASSERT_EQ(streams.size(), 2u);
    std::map<std::string, double> d;
    for (const auto& s : streams) d[s["codec_name"]] = std::stod(s["duration"].get<std::string>());
    ASSERT_TRUE(d.count("h264") && d.count("aac")) << p.out;
    EXPECT_NEAR(d["aac"], dur, 0.05);
    EXPECT_NEAR(d["h264"], dur, 2.0 / 30);
    // No temporary WAV is left beside it.
    int files = 0;
    for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir_)) files += e.path().extension() == ".wav";
    EXPECT_EQ(files, 0);
}

TEST_F(SpeakCli, GlbAnimatesOverTheAudioWithTheWavBesideIt) {
    const auto out = dir_ / "talk.glb";
    const auto r = cli(speak("--text " + std::string(kSentence) + " --json --out " + out.string()));
    ASSERT_EQ(r.status, 0) << r.err;
    const auto res = nlohmann::json::parse(r.out);
    EXPECT_TRUE(fs::exists(dir_ / "talk.wav"));
    const std::string b = slurp(out);
    ASSERT_EQ(b.compare(0, 4, "glTF"), 0);
    std::uint32_t json_len = 0;
    std::memcpy(&json_len, b.data() + 12, 4);
    const auto g = nlohmann::json::parse(b.substr(20, json_len));
    ASSERT_EQ(g["animations"].size(), 1u);
    const auto& names = g["meshes"][0]["extras"]["targetNames"];
    EXPECT_EQ(names.size(), 15u);  // 14 visemes + eyes closed
    // The face, then the face model's eyes and inner mouth, each animated by the same targets.
    ASSERT_GT(g["meshes"].size(), 1u);
    for (const auto& m : g["meshes"]) EXPECT_EQ(m["extras"]["targetNames"], names) << m.value("name", "");
    // The animation's input accessor ends at the last frame, which covers the audio.
    const int input = g["animations"][0]["samplers"][0]["input"];
    const double t_max = g["accessors"][input]["max"][0];
    EXPECT_NEAR(t_max, res["duration_s"].get<double>(), 1.0 / 30 + 1e-6);
    // The Khronos validator (scripts/validate-gltf.mjs; node and the npm package come from scripts/setup).
    const fs::path script = fs::path(facestation_test_source_dir()) / "scripts" / "validate-gltf.mjs";
    const auto v = run_shell(dir_, "node '" + script.string() + "' '" + out.string() + "'");
    ASSERT_TRUE(v.status == 0 || v.status == 1) << "validate-gltf.mjs exit " << v.status << " (run scripts/setup): " << v.err;
    const auto report = nlohmann::json::parse(v.out, nullptr, false);
    EXPECT_EQ(report["issues"]["numErrors"], 0) << report.dump(1);
}

TEST_F(SpeakCli, BareGlbHoldsTheFaceMeshAlone) {
    const auto out = dir_ / "bare.glb";
    const auto r = cli(speak("--text " + std::string(kSentence) + " --bare --out " + out.string()));
    ASSERT_EQ(r.status, 0) << r.err;
    const std::string b = slurp(out);
    ASSERT_EQ(b.compare(0, 4, "glTF"), 0);
    std::uint32_t json_len = 0;
    std::memcpy(&json_len, b.data() + 12, 4);
    const auto g = nlohmann::json::parse(b.substr(20, json_len));
    ASSERT_EQ(g["meshes"].size(), 1u);
    EXPECT_EQ(g["meshes"][0]["extras"]["targetNames"].size(), 15u);
    EXPECT_EQ(g["animations"].size(), 1u);
}

TEST_F(SpeakCli, BadInputFailsWithOneLineAndWritesNothing) {
    const auto out = dir_ / "bad.json";
    const std::vector<std::pair<std::string, std::string>> cases = {
        {speak("--text '   ' --out " + out.string()), "empty"},
        {speak("--text hello --lang fr --out " + out.string()), "unknown language"},
        {speak("--text hello --voice xx-nope --out " + out.string()), "unknown voice"},
        {"speak --subject S-EMPTY001 --text hello --out " + out.string(), "S-EMPTY001"},
        {speak("--text hello --expression nope=0.5 --out " + out.string()), "nope"},
        {speak("--text hello --visemes NOPE --out " + out.string()), "visemes build"},
        {speak("--text hello --out " + (dir_ / "bad.txt").string()), ".mp4"},
        {speak("--text hello --fps 0 --out " + out.string()), "--fps"},
        {speak("--text-file " + (dir_ / "missing.txt").string() + " --out " + out.string()), "missing.txt"},
        {speak("--text hello --text-file " + (dir_ / "missing.txt").string() + " --out " + out.string()), "not both"},
        {speak("--out " + out.string()), "--text"},
        // 1 MB of text once took gigabytes and ended in std::bad_alloc; the web API's limit holds here too.
        {speak("--text-file " + (dir_ / "long.txt").string() + " --out " + out.string()), "too long (2000 characters at most)"},
        {speak("--text " + std::string(2001, 'a') + " --out " + out.string()), "too long"},
    };
    std::ofstream(dir_ / "long.txt") << std::string(1u << 20, 'a');
    for (const auto& [args, needle] : cases) {
        const auto r = cli(args);
        EXPECT_NE(r.status, 0) << args;
        EXPECT_NE(r.last_err_line().find(needle), std::string::npos) << args << "\n" << r.err;
        EXPECT_FALSE(fs::exists(out)) << args;
    }
    fs::remove(dir_ / "long.txt");
    int entries = 0;
    for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir_)) entries += e.path().filename() != "stdout.txt" && e.path().filename() != "stderr.txt";
    EXPECT_EQ(entries, 0);
}

}  // namespace
}  // namespace facestation
