// The animation commands as users run them (`facestation animate | blend | transfer | caricature |
// export | figures`), on one simulated person enrolled and processed once by `facestation enrol --sim`:
// 0 % is the stored neutral exactly and 100 % neutral + M exactly (bit for bit in the .ply's floats, to
// float rounding in the .glb's metres), blends are the weighted sums, the exported .glb passes the Khronos validator, videos are
// H.264, and bad input gives a non-zero status with one line naming the problem.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <map>
#include <sstream>

#include "../cli_run.h"
#include "../source_dir.h"
#include "facestation/core/image_io.h"
#include "facestation/core/mesh_io.h"
#include "facestation/storage/catalogue.h"
#include "facestation/storage/provenance.h"

namespace facestation {
namespace {

namespace fs = std::filesystem;
using Matrix3f = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;

using testing::CliRun;
using testing::run_shell;
using testing::slurp;

// One person, enrolled and processed once for the whole suite. ctest runs every test in its own
// process, so "once" is kept across processes: the catalogue lives in the build tree beside this binary,
// keyed by the facestation executable's size and modification time (a rebuilt station enrols afresh),
// and an flock serialises the first enrolment when ctest runs tests in parallel.
class AnimationCli : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        std::error_code ec;
        const fs::path here = fs::read_symlink("/proc/self/exe", ec).parent_path();
        struct stat st {};
        ::stat(facestation_test_cli_path(), &st);
        const std::string key = "enrolled-" + std::to_string(st.st_size) + "-" + std::to_string(st.st_mtim.tv_sec) + "-" +
                                std::to_string(st.st_mtim.tv_nsec);
        const fs::path fixture = here / key;
        data_ = fixture / "data";
        const int lock = ::open((here / "enrolled.lock").c_str(), O_CREAT | O_RDWR, 0644);
        ::flock(lock, LOCK_EX);
        if (!fs::exists(fixture / "subject.txt")) {
            for (const auto& e : fs::directory_iterator(here, ec))
                if (e.path().filename().string().rfind("enrolled-", 0) == 0) fs::remove_all(e.path(), ec);
            fs::create_directories(fixture);
            const auto r = run_shell(fixture, std::string(facestation_test_cli_path()) + " enrol --sim --subject-seed 4 --json --data " + data_.string());
            if (r.status == 0) {
                std::istringstream in(r.out);
                std::string line, last;
                while (std::getline(in, line))
                    if (!line.empty()) last = line;
                // A second subject with no matrices at all (enrolment not started), for the error paths.
                storage::Catalogue c(data_);
                storage::NewSubject s;
                s.pseudonym = "S-EMPTY001";
                c.registry().add_subject(s);
                std::ofstream(fixture / "subject.txt") << nlohmann::json::parse(last).at("subject").get<std::string>();
            } else {
                enrol_err_ = "enrol --sim failed (" + std::to_string(r.status) + "): " + r.err;
            }
        }
        subject_ = slurp(fixture / "subject.txt");
        ::flock(lock, LOCK_UN);
        ::close(lock);
    }
    void SetUp() override {
        ASSERT_FALSE(subject_.empty()) << enrol_err_ << "\n(the face model is needed: run scripts/setup, or set FACESTATION_FACEKIT)";
        char tmpl[] = "/tmp/facestation-animcli-XXXXXX";
        dir_ = ::mkdtemp(tmpl);
    }
    void TearDown() override {
        std::error_code ec;
        fs::remove_all(dir_, ec);
    }

    CliRun cli(const std::string& args) const {
        return run_shell(dir_, std::string(facestation_test_cli_path()) + " " + args + " --data " + data_.string());
    }

    // What the catalogue holds for the person: the corresponded neutral and the matrices by pose.
    struct Stored {
        Mesh neutral;
        std::map<std::string, Positions> M;
    };
    static Stored stored() {
        storage::CatalogueOptions o;
        o.read_only = true;
        const storage::Catalogue c(data_, o);
        const auto s = c.registry().resolve_subject(subject_);
        Stored out;
        for (const auto& d : c.records().displacements(s.id)) {
            out.M[d.pose] = d.D.cast<double>();
            if (out.neutral.V.rows() == 0) {
                out.neutral = *c.records().mesh(*storage::decode_provenance(d.provenance_detail).neutral_capture, 4);
            }
        }
        return out;
    }

    static inline fs::path data_;
    static inline std::string subject_, enrol_err_;
    fs::path dir_;
};

// Positions as a .ply stores them (float): what `expected` must equal bit for bit after the round trip.
Matrix3f as_float(const Positions& P) { return P.cast<float>(); }
Matrix3f ply_positions(const fs::path& p) { return read_mesh(p).V.cast<float>(); }

// A minimal .glb reader: the JSON chunk, and float VEC3 accessors out of the binary chunk.
struct Glb {
    nlohmann::json gltf;
    std::string bin;

    explicit Glb(const fs::path& path) {
        const std::string b = slurp(path);
        auto u32 = [&](std::size_t at) {
            std::uint32_t v;
            std::memcpy(&v, b.data() + at, 4);
            return v;
        };
        if (b.size() < 20 || b.compare(0, 4, "glTF") != 0) throw std::runtime_error(path.string() + " is not a .glb");
        const std::uint32_t json_len = u32(12);
        gltf = nlohmann::json::parse(b.substr(20, json_len));
        const std::size_t bin_at = 20 + json_len;
        if (b.size() >= bin_at + 8) bin = b.substr(bin_at + 8, u32(bin_at));
    }
    Matrix3f vec3(int accessor) const {
        const auto& a = gltf["accessors"][static_cast<std::size_t>(accessor)];
        EXPECT_EQ(a["componentType"], 5126);
        EXPECT_EQ(a["type"], "VEC3");
        const auto& v = gltf["bufferViews"][a["bufferView"].get<std::size_t>()];
        const std::size_t offset = v.value("byteOffset", 0u) + a.value("byteOffset", 0u);
        const std::size_t stride = v.value("byteStride", 12u);
        Matrix3f out(a["count"].get<Eigen::Index>(), 3);
        for (Eigen::Index i = 0; i < out.rows(); ++i) std::memcpy(out.row(i).data(), bin.data() + offset + static_cast<std::size_t>(i) * stride, 12);
        return out;
    }
    const nlohmann::json& primitive() const { return gltf["meshes"][0]["primitives"][0]; }
    std::vector<std::string> target_names() const { return gltf["meshes"][0]["extras"]["targetNames"].get<std::vector<std::string>>(); }
};

// Runs scripts/validate-gltf.mjs (node and the npm package come from scripts/setup) and returns its report.
nlohmann::json validate_gltf(const fs::path& dir, const fs::path& file) {
    const fs::path script = fs::path(facestation_test_source_dir()) / "scripts" / "validate-gltf.mjs";
    const auto r = run_shell(dir, "node '" + script.string() + "' '" + file.string() + "'");
    EXPECT_TRUE(r.status == 0 || r.status == 1) << "validate-gltf.mjs exit " << r.status << " (127: node missing, 3: gltf-validator "
                                                   "missing; run scripts/setup): " << r.err;
    return nlohmann::json::parse(r.out, nullptr, false);
}

std::string ffprobe_video(const fs::path& dir, const fs::path& file) {
    return run_shell(dir, "ffprobe -v error -select_streams v:0 -show_entries stream=codec_name,width,height,nb_frames -of json '" + file.string() + "'").out;
}

// PNG width and height from the IHDR chunk (big-endian at bytes 16..23).
std::pair<int, int> png_size(const fs::path& p) {
    const std::string b = slurp(p);
    if (b.size() < 24 || b.compare(1, 3, "PNG") != 0) return {0, 0};
    auto be = [&](std::size_t at) {
        return (static_cast<unsigned char>(b[at]) << 24) | (static_cast<unsigned char>(b[at + 1]) << 16) |
               (static_cast<unsigned char>(b[at + 2]) << 8) | static_cast<unsigned char>(b[at + 3]);
    };
    return {be(16), be(20)};
}

TEST_F(AnimationCli, AnimateZeroIsTheNeutralAndOneIsNeutralPlusTheMatrixExactly) {
    const auto s = stored();
    ASSERT_EQ(s.neutral.V.rows(), 9648);
    ASSERT_TRUE(s.M.count("joy"));
    ASSERT_GT(s.M.at("joy").cwiseAbs().maxCoeff(), 1.0) << "joy should move the face";
    for (const char* ease : {"", " --ease"}) {
        auto r = cli("animate --subject " + subject_ + " --pose joy --to 0" + ease + " --out " + (dir_ / "zero.ply").string());
        ASSERT_EQ(r.status, 0) << r.err;
        EXPECT_TRUE(ply_positions(dir_ / "zero.ply") == as_float(s.neutral.V)) << ease;
        EXPECT_EQ(read_mesh(dir_ / "zero.ply").F, s.neutral.F);
        r = cli("animate --subject " + subject_ + " --pose joy --to 1" + ease + " --out " + (dir_ / "one.ply").string());
        ASSERT_EQ(r.status, 0) << r.err;
        EXPECT_TRUE(ply_positions(dir_ / "one.ply") == as_float(s.neutral.V + s.M.at("joy"))) << ease;
    }
    // Between the ends the curve matters: linear 0.25, ease 3 a^2 - 2 a^3 = 0.15625.
    for (const auto& [flag, w] : {std::pair<std::string, double>{"", 0.25}, {" --ease", 0.15625}}) {
        const auto r = cli("animate --subject " + subject_ + " --pose surprise --to 0.25" + flag + " --out " + (dir_ / "q.ply").string());
        ASSERT_EQ(r.status, 0) << r.err;
        EXPECT_TRUE(ply_positions(dir_ / "q.ply") == as_float(s.neutral.V + w * s.M.at("surprise"))) << flag;
    }
}

TEST_F(AnimationCli, AnimateGlbCarriesTheNeutralTheMatricesAndTheRamp) {
    const auto s = stored();
    const fs::path file = dir_ / "joy.glb";
    const auto r = cli("animate --subject " + subject_ + " --pose joy --frames 11 --json --out " + file.string());
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["frames"], 11);
    const Glb glb(file);
    // Metres in the file, millimetres in the catalogue: the same float the exporter computes.
    const Matrix3f V = glb.vec3(glb.primitive()["attributes"]["POSITION"].get<int>());
    ASSERT_EQ(V.rows(), 9648);
    EXPECT_LE((V.cast<double>() - s.neutral.V * 0.001).cwiseAbs().maxCoeff(), 1e-6);
    const auto names = glb.target_names();
    ASSERT_EQ(names.size(), s.M.size());
    for (std::size_t k = 0; k < names.size(); ++k) {
        const Matrix3f D = glb.vec3(glb.primitive()["targets"][k]["POSITION"].get<int>());
        EXPECT_LE((D.cast<double>() - s.M.at(names[k]) * 0.001).cwiseAbs().maxCoeff(), 1e-7) << names[k];
    }
    ASSERT_EQ(glb.gltf["animations"].size(), 1u);
    const auto& sampler = glb.gltf["animations"][0]["samplers"][0];
    EXPECT_EQ(glb.gltf["accessors"][sampler["input"].get<std::size_t>()]["count"], 11);
    EXPECT_EQ(glb.gltf["images"].size(), 1u) << "the neutral's colour image as texture";
    const auto report = validate_gltf(dir_, file);
    EXPECT_EQ(report["issues"]["numErrors"], 0) << report.dump(1);
}

TEST_F(AnimationCli, BlendIsTheWeightedSumOfTheMatrices) {
    const auto s = stored();
    auto r = cli("blend --subject " + subject_ + " --weights 'joy=0.6, surprise=0.3' --out " + (dir_ / "b.ply").string());
    ASSERT_EQ(r.status, 0) << r.err;
    const Matrix3f both = ply_positions(dir_ / "b.ply");
    EXPECT_TRUE(both == as_float(s.neutral.V + 0.6 * s.M.at("joy") + 0.3 * s.M.at("surprise")));
    // Linear: the two parts' offsets from the neutral add up to the blend's (to float rounding).
    r = cli("blend --subject " + subject_ + " --weights joy=0.6 --out " + (dir_ / "j.ply").string());
    ASSERT_EQ(r.status, 0) << r.err;
    r = cli("blend --subject " + subject_ + " --weights surprise=0.3 --out " + (dir_ / "s.ply").string());
    ASSERT_EQ(r.status, 0) << r.err;
    const Eigen::MatrixXd N = as_float(s.neutral.V).cast<double>();
    const Eigen::MatrixXd sum = ply_positions(dir_ / "j.ply").cast<double>() + ply_positions(dir_ / "s.ply").cast<double>() - N;
    EXPECT_LE((both.cast<double>() - sum).cwiseAbs().maxCoeff(), 1e-3);
    EXPECT_GT((both.cast<double>() - ply_positions(dir_ / "j.ply").cast<double>()).cwiseAbs().maxCoeff(), 0.3) << "surprise adds something";
    r = cli("blend --subject " + subject_ + " --weights joy=0.6,surprise=0.3 --out " + (dir_ / "b.png").string());
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(png_size(dir_ / "b.png"), std::make_pair(640, 480));
}

TEST_F(AnimationCli, ExportWritesAValidGlbAndAPlyPerPose) {
    const auto s = stored();
    const fs::path out = dir_ / "export";
    const auto r = cli("export --subject " + subject_ + " --json --out " + out.string());
    ASSERT_EQ(r.status, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["textured"], true);
    const auto report = validate_gltf(dir_, out / "face.glb");
    EXPECT_EQ(report["issues"]["numErrors"], 0) << report.dump(1);
    // The face (9,648 vertices, its skin material) and the eyes and inner mouth beside it: two eyeballs
    // of sclera, iris and pupil, the mouth's cavity and gums, the teeth (faces/face_parts.h).
    EXPECT_GT(report["info"]["totalVertexCount"].get<int>(), 9648);
    EXPECT_EQ(report["info"]["animationCount"], 1);
    EXPECT_EQ(report["info"]["materialCount"], 1 + 3 + 3 + 2 + 1);
    const Glb glb(out / "face.glb");
    EXPECT_EQ(glb.gltf["accessors"][glb.primitive()["attributes"]["POSITION"].get<std::size_t>()]["count"], 9648);
    EXPECT_EQ(glb.gltf["meshes"].size(), 5u);
    // --bare: the face alone, as before the parts.
    const auto bare = cli("export --subject " + subject_ + " --bare --out " + (dir_ / "bare").string());
    ASSERT_EQ(bare.status, 0) << bare.err;
    const auto bare_report = validate_gltf(dir_, dir_ / "bare" / "face.glb");
    EXPECT_EQ(bare_report["issues"]["numErrors"], 0) << bare_report.dump(1);
    EXPECT_EQ(bare_report["info"]["totalVertexCount"], 9648);
    EXPECT_EQ(bare_report["info"]["totalTriangleCount"], 18944);
    EXPECT_EQ(bare_report["info"]["materialCount"], 1);
    auto names = glb.target_names();
    std::sort(names.begin(), names.end());
    std::vector<std::string> stored_names;
    for (const auto& [pose, M] : s.M) stored_names.push_back(pose);
    EXPECT_EQ(names, stored_names);
    EXPECT_TRUE(glb.primitive()["attributes"].contains("TEXCOORD_0"));
    EXPECT_TRUE(ply_positions(out / "neutral.ply") == as_float(s.neutral.V));
    for (const auto& [pose, M] : s.M) EXPECT_TRUE(ply_positions(out / (pose + ".ply")) == as_float(s.neutral.V + M)) << pose;
    // Texture coordinates point into the colour image: inside 0..1 and spread over the face, not one texel.
    const Mesh n = read_mesh(out / "neutral.ply");
    ASSERT_EQ(n.uv.rows(), 9648);
    EXPECT_GE(n.uv.minCoeff(), 0.0);
    EXPECT_LE(n.uv.maxCoeff(), 1.0);
    EXPECT_GT(n.uv.col(0).maxCoeff() - n.uv.col(0).minCoeff(), 0.1);
}

TEST_F(AnimationCli, VideosAreH264WithTheFramesAsked) {
    auto r = cli("animate --subject " + subject_ + " --pose joy --ease --frames 12 --out " + (dir_ / "joy.mp4").string());
    ASSERT_EQ(r.status, 0) << r.err;
    auto probe = nlohmann::json::parse(ffprobe_video(dir_, dir_ / "joy.mp4"), nullptr, false);
    ASSERT_FALSE(probe.is_discarded());
    EXPECT_EQ(probe["streams"][0]["codec_name"], "h264");
    EXPECT_EQ(probe["streams"][0]["width"], 640);
    EXPECT_EQ(probe["streams"][0]["nb_frames"], "12");
    // A timeline file: 0.5 s at 20 fps gives frames 0..10.
    std::ofstream(dir_ / "t.json") << R"({"fps": 20, "curve": "ease", "keys": [{"t": 0, "weights": {"joy": 0}}, {"t": 0.5, "weights": {"joy": 1, "surprise": 0.5}}]})";
    r = cli("animate --subject " + subject_ + " --timeline " + (dir_ / "t.json").string() + " --fps 20 --out " + (dir_ / "t.mp4").string());
    ASSERT_EQ(r.status, 0) << r.err;
    probe = nlohmann::json::parse(ffprobe_video(dir_, dir_ / "t.mp4"), nullptr, false);
    EXPECT_EQ(probe["streams"][0]["codec_name"], "h264");
    EXPECT_EQ(probe["streams"][0]["nb_frames"], "11");
}

TEST_F(AnimationCli, TransferToItselfGivesBackItsOwnPosesAndCaricatureOneTheSubject) {
    const auto s = stored();
    auto r = cli("transfer --base " + subject_ + " --to " + subject_ + " --pose joy --out " + (dir_ / "t.ply").string());
    ASSERT_EQ(r.status, 0) << r.err;
    // Same face: the rigid fit is the identity and the box ratio 1, up to the fit's rounding.
    EXPECT_LE((ply_positions(dir_ / "t.ply").cast<double>() - (s.neutral.V + s.M.at("joy"))).cwiseAbs().maxCoeff(), 1e-3);
    // Deformation transfer onto itself: its own pose again (the sliver guard lets it differ by microns
    // to a few hundredths of a millimetre on average), and the result says which method made it.
    r = cli("transfer --base " + subject_ + " --to " + subject_ + " --method deformation --pose joy --json --out " + (dir_ / "d.ply").string());
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out).at("method"), "deformation");
    EXPECT_LE((ply_positions(dir_ / "d.ply").cast<double>() - (s.neutral.V + s.M.at("joy"))).rowwise().norm().mean(), 0.1);
    r = cli("caricature --subject " + subject_ + " --factor 1 --out " + (dir_ / "c.ply").string());
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_LE((ply_positions(dir_ / "c.ply").cast<double>() - s.neutral.V).cwiseAbs().maxCoeff(), 1e-3);
    r = cli("caricature --subject " + subject_ + " --factor 1.5 --out " + (dir_ / "c.png").string());
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(png_size(dir_ / "c.png"), std::make_pair(640, 480));
}

TEST_F(AnimationCli, FiguresWritesTheDemoOutputs) {
    const fs::path out = dir_ / "figures";
    const auto r = cli("figures --out " + out.string());
    ASSERT_EQ(r.status, 0) << r.err;
    for (const char* f : {"fig3-heatmaps.png", "fig3-vectors.png", "fig4-poses.png", "fig8-caricature.png"})
        EXPECT_GT(png_size(out / f).first, 300) << f;
    const auto figures = nlohmann::json::parse(slurp(out / "figures.json"));
    // Fig. 4: six rows (the expressions) of five 256 x 320 columns with 4 px gaps, below a title and the
    // column names, right of the row names.
    const auto& L = figures["fig4"]["layout"];
    const int title = L["title_px"], header = L["header_px"], names = L["row_names_px"];
    EXPECT_GT(title, 0);
    EXPECT_GT(header, 0);
    EXPECT_GT(names, 0);
    EXPECT_EQ(png_size(out / "fig4-poses.png"), std::make_pair(names + 5 * 256 + 6 * 4, title + header + 6 * 320 + 7 * 4));
    EXPECT_EQ(L["labels"], 1 + 5 + 6) << "a title, five column names and six row names";
    // Every figure's title names the subject by pseudonym.
    for (const auto& f : {figures["fig4"], figures["fig3"]["heatmaps"], figures["fig3"]["vectors"], figures["fig8"]})
        EXPECT_NE(f["layout"]["title"].get<std::string>().find(subject_), std::string::npos) << f.dump();
    // The labels are drawn: dark text pixels in the title band, above every column and beside every row.
    const ColourImage fig4 = read_png(out / "fig4-poses.png");
    const auto dark = [](const ColourImage& im, int x0, int y0, int x1, int y1) {
        int n = 0;
        for (int y = y0; y < y1; ++y)
            for (int x = x0; x < x1; ++x) {
                const auto* p = &im.rgb[(static_cast<std::size_t>(y) * static_cast<std::size_t>(im.width) + static_cast<std::size_t>(x)) * 3];
                n += p[0] < 90 && p[1] < 90 && p[2] < 90;
            }
        return n;
    };
    EXPECT_GT(dark(fig4, 0, 0, fig4.width, title), 100) << "title";
    for (int c = 0; c < 5; ++c) {
        const int x0 = names + 4 + c * (256 + 4);
        EXPECT_GT(dark(fig4, x0, title, x0 + 256, title + header), 20) << "column " << c;
    }
    for (int r = 0; r < 6; ++r) {
        const int y0 = title + header + 4 + r * (320 + 4);
        EXPECT_GT(dark(fig4, 0, y0, names, y0 + 320), 20) << "row " << r;
    }
    // Fig. 3's heat maps carry a colour bar: red (the largest displacement) at its top, blue (0 mm) at
    // its bottom, labelled in mm.
    const auto& bar = figures["fig3"]["heatmaps"]["colour_bar"];
    EXPECT_EQ(bar["unit"], "mm");
    const ColourImage heat = read_png(out / "fig3-heatmaps.png");
    const int bx = bar["x"].get<int>() + bar["width"].get<int>() / 2, top = bar["y_top"], bottom = bar["y_bottom"];
    const auto* hi = &heat.rgb[(static_cast<std::size_t>(top + 1) * static_cast<std::size_t>(heat.width) + static_cast<std::size_t>(bx)) * 3];
    // (Turbo's very bottom is a dark violet: look a sixth of the way up.)
    const int low_row = bottom - 1 - (bottom - top) / 6;
    const auto* lo = &heat.rgb[(static_cast<std::size_t>(low_row) * static_cast<std::size_t>(heat.width) + static_cast<std::size_t>(bx)) * 3];
    EXPECT_GT(hi[0], hi[2] + 50) << "the bar's top should be red";
    EXPECT_GT(lo[2], lo[0] + 50) << "the bar's bottom should be blue";
    EXPECT_GT(dark(heat, bx + bar["width"].get<int>(), top, heat.width, bottom), 50) << "tick values beside the bar";
    EXPECT_EQ(figures["fig3"]["vectors"]["arrowheads"], figures["fig3"]["vectors"]["vectors"]);
    const auto report = validate_gltf(dir_, out / subject_ / "face.glb");
    EXPECT_EQ(report["issues"]["numErrors"], 0) << report.dump(1);
    const auto probe = nlohmann::json::parse(ffprobe_video(dir_, out / "animation-joy-surprise.mp4"), nullptr, false);
    EXPECT_EQ(probe["streams"][0]["codec_name"], "h264");
    EXPECT_EQ(probe["streams"][0]["nb_frames"], "91");
    EXPECT_TRUE(figures["fig5"].contains("skipped")) << "one person: nobody to transfer to";
}

TEST_F(AnimationCli, BadInputGivesOneLineNamingTheProblem) {
    const std::string out = " --out " + (dir_ / "x.ply").string();
    const std::string png = " --out " + (dir_ / "x.png").string();
    struct Case {
        std::string args, needle;
    };
    const std::vector<Case> cases{
        {"animate --subject " + subject_ + " --pose smirk" + out, "unknown pose 'smirk'"},
        {"animate --subject " + subject_ + " --pose joy --to 1.5" + out, "--to must be between 0 and 1"},
        {"animate --subject " + subject_ + " --pose joy --out " + (dir_ / "x.obj").string(), "must end in .glb, .mp4, .png, .ply"},
        {"animate --subject S-NOBODY99 --pose joy" + out, "unknown subject \"S-NOBODY99\""},
        {"animate --subject S-EMPTY001 --pose joy" + out, "subject S-EMPTY001 has no displacement matrices: enrol and process it first"},
        {"blend --subject " + subject_ + " --weights joy=lots" + out, "joy=lots"},
        {"blend --subject " + subject_ + " --weights joy0.6" + out, "joy0.6"},
        {"blend --subject " + subject_ + " --weights smirk=0.5" + out, "smirk"},
        {"caricature --subject " + subject_ + " --factor abc" + out, "--factor must be a finite number, got 'abc'"},
        {"caricature --subject " + subject_ + " --factor 40" + png, "--factor must be between -5 and 5"},
        {"caricature --subject " + subject_ + " --factor 1 --region lips=2" + out, "unknown face region 'lips'"},
        {"transfer --base average --to " + subject_ + out + " --pose joy", "besides " + subject_},
        {"transfer --base S-EMPTY001 --to " + subject_ + out + " --pose joy", "S-EMPTY001 has no displacement matrices"},
        {"transfer --base " + subject_ + " --to " + subject_ + out + " --pose joy --method rubber", "--method must be box or deformation, got 'rubber'"},
        {"export --subject S-EMPTY001 --out " + (dir_ / "e").string(), "S-EMPTY001 has no displacement matrices"},
        // A folder that cannot be made (under a file): io, the user's to fix, not internal.
        {"export --subject " + subject_ + " --out " + (dir_ / "a-file" / "e").string(), "facestation: io: "},
    };
    std::ofstream(dir_ / "a-file") << "x";
    for (const auto& c : cases) {
        const auto r = cli(c.args);
        EXPECT_NE(r.status, 0) << c.args;
        const std::string line = r.last_err_line();
        EXPECT_EQ(line.rfind("facestation: ", 0), 0u) << c.args << "\n" << r.err;
        EXPECT_NE(line.find(c.needle), std::string::npos) << c.args << "\nstderr: " << r.err;
        EXPECT_TRUE(r.out.empty()) << c.args << ": " << r.out;
    }
    // --json: the error as one JSON object on stdout, nothing half-written.
    const auto r = cli("animate --json --subject " + subject_ + " --pose smirk" + out);
    EXPECT_EQ(r.status, 2);
    const auto e = nlohmann::json::parse(r.out);
    EXPECT_EQ(e["error"]["code"], "invalid_argument");
    EXPECT_FALSE(fs::exists(dir_ / "x.ply"));
}

}  // namespace
}  // namespace facestation
