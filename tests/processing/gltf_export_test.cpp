// The .glb export: the Khronos glTF validator (scripts/validate-gltf.mjs, installed by scripts/setup)
// must report no errors for a file with morph targets, a texture and an animation; tinygltf must read
// back the names, counts and deltas; bad input gives kInvalidArgument. A missing node or validator is a
// failure that says to run scripts/setup, never a skip.
#include <gtest/gtest.h>

#include "../source_dir.h"
#include <tiny_gltf.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <sys/wait.h>

#include "export_face.h"
#include "facestation/core/error.h"
#include "facestation/processing/gltf_export.h"
#include "test_data.h"

using namespace facestation;
using namespace facestation::processing;
namespace fs = std::filesystem;

namespace {

class GltfExport : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() / ("facestation-gltf-" + std::to_string(std::random_device{}()));
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }
    fs::path dir_;
};

// Runs `node SCRIPT FILE`: exit status (127: no node) and everything it printed.
std::pair<int, std::string> run_node(const fs::path& script, const fs::path& file) {
    const std::string cmd = "node '" + script.string() + "' '" + file.string() + "' 2>&1";
    FILE* p = ::popen(cmd.c_str(), "r");
    if (!p) return {127, "cannot run " + cmd};
    std::string out;
    char buf[4096];
    std::size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
    const int status = ::pclose(p);
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

struct ValidatorRun {
    bool ran = false;       // the validator produced a report
    nlohmann::json report;  // its JSON report
};

// Runs scripts/validate-gltf.mjs on `file`; ADD_FAILURE (not skip) when node or the package is missing.
ValidatorRun run_validator(const fs::path& file) {
    const fs::path script = fs::path(facestation_test_source_dir()) / "scripts" / "validate-gltf.mjs";
    const auto [code, out] = run_node(script, file);
    if (code == 127) {
        ADD_FAILURE() << "node (Node.js) is not installed: run scripts/setup. Output: " << out;
        return {};
    }
    if (code == 3) {
        ADD_FAILURE() << "the npm package gltf-validator is missing: run scripts/setup. Output: " << out;
        return {};
    }
    if (code != 0 && code != 1) {
        ADD_FAILURE() << "validate-gltf.mjs failed (exit " << code << "): " << out;
        return {};
    }
    ValidatorRun run;
    run.report = nlohmann::json::parse(out, nullptr, false);
    if (run.report.is_discarded()) {
        ADD_FAILURE() << "validate-gltf.mjs printed no JSON report: " << out;
        return {};
    }
    run.ran = true;
    return run;
}

std::string error_messages(const nlohmann::json& report) {
    std::string s;
    for (const auto& m : report["issues"]["messages"])
        if (m.value("severity", 9) == 0) s += m.value("code", "") + " at " + m.value("pointer", "") + ": " + m.value("message", "") + "\n";
    return s;
}

// A checkerboard texture and planar UVs from the frontal (x, y) extent, as a frontal camera gives them.
void add_texture(GltfFace& face) {
    ColourImage tex;
    tex.width = 128;
    tex.height = 96;
    tex.rgb.resize(128 * 96 * 3);
    for (int r = 0; r < tex.height; ++r)
        for (int c = 0; c < tex.width; ++c)
            for (int k = 0; k < 3; ++k)
                tex.rgb[static_cast<std::size_t>((r * tex.width + c) * 3 + k)] =
                    static_cast<std::uint8_t>(((r / 8 + c / 8) % 2) ? 200 : 60 + 40 * k);
    face.texture = tex;
    const auto& V = face.neutral.V;
    const Eigen::RowVector3d lo = V.colwise().minCoeff(), hi = V.colwise().maxCoeff();
    face.neutral.uv.resize(V.rows(), 2);
    for (Eigen::Index i = 0; i < V.rows(); ++i) {
        face.neutral.uv(i, 0) = (V(i, 0) - lo.x()) / (hi.x() - lo.x());
        face.neutral.uv(i, 1) = (V(i, 1) - lo.y()) / (hi.y() - lo.y());
    }
}

// 1 s at 30 fps: each pose in turn rises and falls, as a timeline sampled by the animation module would.
WeightTimeline make_timeline(int poses) {
    WeightTimeline t;
    t.name = "all poses";
    const int keys = 31;
    t.times_s = Eigen::VectorXd::LinSpaced(keys, 0.0, 1.0);
    t.weights = Eigen::MatrixXd::Zero(keys, poses);
    for (int k = 0; k < keys; ++k)
        for (int j = 0; j < poses; ++j) t.weights(k, j) = std::max(0.0, 1.0 - std::abs(k / 30.0 * poses - j - 0.5));
    return t;
}

GltfFace full_face(const FaceModel& model) {
    auto ef = facestation::testing::make_export_face(model);
    GltfFace face;
    face.neutral = ef.neutral;
    face.poses = ef.poses;
    add_texture(face);
    face.animations.push_back(make_timeline(static_cast<int>(face.poses.size())));
    return face;
}

}  // namespace

TEST_F(GltfExport, KhronosValidatorReportsNoErrors) {
    FACESTATION_REQUIRE_MODEL(model);
    const GltfFace face = full_face(model);
    ASSERT_EQ(face.poses.size(), 7u);
    ASSERT_EQ(face.neutral.V.rows(), 9648);
    for (const bool normals : {false, true}) {
        GltfExportOptions options;
        options.morph_normals = normals;
        const fs::path file = dir_ / (normals ? "face_normals.glb" : "face.glb");
        write_glb(file, face, options);
        const ValidatorRun run = run_validator(file);
        ASSERT_TRUE(run.ran);
        const auto& r = run.report;
        EXPECT_EQ(r["issues"]["numErrors"].get<int>(), 0) << error_messages(r);
        EXPECT_EQ(r["info"]["animationCount"].get<int>(), 1);
        EXPECT_EQ(r["info"]["materialCount"].get<int>(), 1);
        EXPECT_EQ(r["info"]["totalVertexCount"].get<int>(), 9648);
        EXPECT_EQ(r["info"]["totalTriangleCount"].get<int>(), 18944);
    }
}

// The validator in the suite can fail: a file whose POSITION bounds were renamed away must get errors.
// three.js's GLTFLoader (what web viewers use) loads the file: one mesh of the face's vertices with a
// morph target per pose, named as exported, the uv set and the animation.
TEST_F(GltfExport, ThreeJsLoadsTheMeshTargetsAndAnimation) {
    FACESTATION_REQUIRE_MODEL(model);
    const GltfFace face = full_face(model);
    const fs::path file = dir_ / "three.glb";
    write_glb(file, face);
    const fs::path script = fs::path(facestation_test_source_dir()) / "scripts" / "load-gltf-three.mjs";
    const auto [code, out] = run_node(script, file);
    ASSERT_NE(code, 127) << "node (Node.js) is not installed: run scripts/setup. " << out;
    ASSERT_NE(code, 3) << "three.js is not installed: run scripts/setup. " << out;
    ASSERT_EQ(code, 0) << out;
    const auto j = nlohmann::json::parse(out);
    ASSERT_EQ(j["meshes"].size(), 1u) << out;
    const auto& mesh = j["meshes"][0];
    EXPECT_EQ(mesh["vertices"].get<Eigen::Index>(), face.neutral.V.rows());
    EXPECT_EQ(mesh["triangles"].get<Eigen::Index>(), face.neutral.F.rows());
    ASSERT_EQ(mesh["morph_targets"].get<std::size_t>(), face.poses.size());
    for (std::size_t k = 0; k < face.poses.size(); ++k) EXPECT_EQ(mesh["target_names"][k], face.poses[k].first);
    EXPECT_EQ(mesh["has_uv"], face.texture.has_value());
    EXPECT_EQ(j["animations"].size(), face.animations.size());
    EXPECT_EQ(j["textures"].get<int>(), face.texture ? 1 : 0);
}

TEST_F(GltfExport, KhronosValidatorFlagsMissingPositionBounds) {
    FACESTATION_REQUIRE_MODEL(model);
    const GltfFace face = full_face(model);
    std::string bytes = encode_glb(face);
    // Same-length renames keep the GLB chunk lengths valid; only the JSON meaning changes.
    for (std::size_t p = 0; (p = bytes.find("\"max\":", p)) != std::string::npos; p += 6) bytes.replace(p, 6, "\"mxx\":");
    const fs::path file = dir_ / "broken.glb";
    std::ofstream(file, std::ios::binary) << bytes;
    const ValidatorRun run = run_validator(file);
    ASSERT_TRUE(run.ran);
    EXPECT_GT(run.report["issues"]["numErrors"].get<int>(), 0);
    EXPECT_NE(run.report.dump().find("MESH_PRIMITIVE_POSITION_ACCESSOR_WITHOUT_BOUNDS"), std::string::npos);
}

TEST_F(GltfExport, TinygltfReadsBackNamesCountsAndDeltas) {
    FACESTATION_REQUIRE_MODEL(model);
    const GltfFace face = full_face(model);
    const fs::path file = dir_ / "face.glb";
    write_glb(file, face);

    tinygltf::Model m;
    tinygltf::TinyGLTF loader;
    std::string err, warn;
    ASSERT_TRUE(loader.LoadBinaryFromFile(&m, &err, &warn, file.string())) << err;
    ASSERT_EQ(m.meshes.size(), 1u);
    const auto& mesh = m.meshes[0];
    ASSERT_EQ(mesh.primitives.size(), 1u);
    const auto& prim = mesh.primitives[0];
    ASSERT_EQ(prim.targets.size(), face.poses.size());
    ASSERT_EQ(mesh.weights.size(), face.poses.size());

    const auto& names = mesh.extras.Get("targetNames");
    ASSERT_TRUE(names.IsArray());
    ASSERT_EQ(names.ArrayLen(), face.poses.size());

    auto floats = [&](int accessor) {
        const auto& a = m.accessors[static_cast<std::size_t>(accessor)];
        const auto& v = m.bufferViews[static_cast<std::size_t>(a.bufferView)];
        const auto* p = reinterpret_cast<const float*>(m.buffers[0].data.data() + v.byteOffset + a.byteOffset);
        return std::vector<float>(p, p + a.count * static_cast<std::size_t>(tinygltf::GetNumComponentsInType(static_cast<std::uint32_t>(a.type))));
    };
    const auto pos = floats(prim.attributes.at("POSITION"));
    ASSERT_EQ(pos.size(), static_cast<std::size_t>(face.neutral.V.size()));
    for (Eigen::Index i = 0; i < face.neutral.V.rows(); i += 97)
        for (int k = 0; k < 3; ++k) EXPECT_NEAR(pos[static_cast<std::size_t>(3 * i + k)], face.neutral.V(i, k) * 0.001, 1e-6);

    for (std::size_t t = 0; t < face.poses.size(); ++t) {
        EXPECT_EQ(names.Get(static_cast<int>(t)).Get<std::string>(), face.poses[t].first);
        const int acc = prim.targets[t].at("POSITION");
        const auto d = floats(acc);
        const Positions& D = face.poses[t].second;
        ASSERT_EQ(d.size(), static_cast<std::size_t>(D.size()));
        double max_err = 0;
        for (Eigen::Index i = 0; i < D.rows(); ++i)
            for (int k = 0; k < 3; ++k) max_err = std::max(max_err, std::abs(d[static_cast<std::size_t>(3 * i + k)] - D(i, k) * 0.001));
        EXPECT_LT(max_err, 1e-7) << face.poses[t].first;
        EXPECT_GT(D.cwiseAbs().maxCoeff(), 0.5) << "pose " << face.poses[t].first << " should move the face";
        // min/max are the bounds of the stored deltas.
        const auto& a = m.accessors[static_cast<std::size_t>(acc)];
        ASSERT_EQ(a.minValues.size(), 3u);
        for (int k = 0; k < 3; ++k) {
            float lo = d[static_cast<std::size_t>(k)], hi = lo;
            for (std::size_t i = static_cast<std::size_t>(k); i < d.size(); i += 3) lo = std::min(lo, d[i]), hi = std::max(hi, d[i]);
            EXPECT_EQ(static_cast<float>(a.minValues[static_cast<std::size_t>(k)]), lo);
            EXPECT_EQ(static_cast<float>(a.maxValues[static_cast<std::size_t>(k)]), hi);
        }
    }

    ASSERT_EQ(m.animations.size(), 1u);
    const auto& anim = m.animations[0];
    EXPECT_EQ(anim.name, "all poses");
    ASSERT_EQ(anim.channels.size(), 1u);
    EXPECT_EQ(anim.channels[0].target_path, "weights");
    const auto& sampler = anim.samplers[static_cast<std::size_t>(anim.channels[0].sampler)];
    const auto times = floats(sampler.input);
    const auto weights = floats(sampler.output);
    const auto& tl = face.animations[0];
    ASSERT_EQ(times.size(), static_cast<std::size_t>(tl.times_s.size()));
    ASSERT_EQ(weights.size(), times.size() * face.poses.size());
    EXPECT_FLOAT_EQ(times.back(), static_cast<float>(tl.times_s(tl.times_s.size() - 1)));
    EXPECT_FLOAT_EQ(weights[5 * face.poses.size() + 1], static_cast<float>(tl.weights(5, 1)));

    ASSERT_EQ(m.images.size(), 1u);
    EXPECT_EQ(m.images[0].mimeType, "image/png");
    EXPECT_EQ(m.images[0].width, face.texture->width);
    EXPECT_EQ(m.images[0].height, face.texture->height);
    ASSERT_EQ(prim.attributes.count("TEXCOORD_0"), 1u);
    const auto uv = floats(prim.attributes.at("TEXCOORD_0"));
    EXPECT_NEAR(uv[1], 1.0 - face.neutral.uv(0, 1), 1e-6);  // v flipped to glTF's top-left origin
}

TEST_F(GltfExport, WithoutPosesOrTextureIsAPlainMesh) {
    FACESTATION_REQUIRE_MODEL(model);
    GltfFace face;
    face.neutral = facestation::testing::make_export_face(model).neutral;
    const fs::path file = dir_ / "plain.glb";
    write_glb(file, face);
    const ValidatorRun run = run_validator(file);
    ASSERT_TRUE(run.ran);
    EXPECT_EQ(run.report["issues"]["numErrors"].get<int>(), 0) << error_messages(run.report);
    tinygltf::Model m;
    tinygltf::TinyGLTF loader;
    std::string err, warn;
    ASSERT_TRUE(loader.LoadBinaryFromFile(&m, &err, &warn, file.string())) << err;
    EXPECT_TRUE(m.meshes[0].primitives[0].targets.empty());
    EXPECT_TRUE(m.images.empty());
    EXPECT_TRUE(m.animations.empty());
}

TEST_F(GltfExport, BadInputIsRejectedWithoutWritingAFile) {
    FACESTATION_REQUIRE_MODEL(model);
    const GltfFace good = full_face(model);
    auto expect_invalid = [&](GltfFace face, const std::string& what) {
        const fs::path file = dir_ / "bad.glb";
        try {
            write_glb(file, face);
            ADD_FAILURE() << what << ": no error";
        } catch (const Error& e) {
            EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument) << what << ": " << e.what();
        }
        EXPECT_FALSE(fs::exists(file)) << what;
    };
    {
        GltfFace f = good;
        f.poses[2].second.conservativeResize(100, 3);
        expect_invalid(f, "pose with wrong row count");
    }
    {
        GltfFace f = good;
        f.poses[3].first = f.poses[0].first;
        expect_invalid(f, "duplicate pose name");
    }
    {
        GltfFace f = good;
        f.poses[1].first.clear();
        expect_invalid(f, "empty pose name");
    }
    {
        GltfFace f = good;
        f.animations[0].weights.conservativeResize(Eigen::NoChange, 3);
        expect_invalid(f, "timeline with the wrong number of columns");
    }
    {
        GltfFace f = good;
        f.animations[0].times_s(4) = f.animations[0].times_s(3);
        expect_invalid(f, "times not strictly increasing");
    }
    {
        GltfFace f = good;
        f.neutral.uv.resize(0, 2);
        expect_invalid(f, "texture without uv");
    }
    {
        GltfFace f = good;
        f.neutral.F(10, 1) = static_cast<int>(f.neutral.V.rows());
        expect_invalid(f, "triangle index out of range");
    }
    {
        GltfFace f = good;
        f.poses[0].second(7, 2) = std::numeric_limits<double>::quiet_NaN();
        expect_invalid(f, "NaN displacement");
    }
    {
        GltfFace f = good;
        f.poses.clear();
        expect_invalid(f, "animation without poses");
    }
}

namespace {

// An extra mesh for the face: an octahedron (6 vertices, 8 triangles) in two coloured pieces, every pose
// moving it by the pose's index in mm along y.
GltfPart octahedron_part(const std::string& name, std::size_t poses, double x) {
    GltfPart part;
    part.name = name;
    part.V.resize(6, 3);
    part.V << x + 5, 0, 0, x - 5, 0, 0, x, 5, 0, x, -5, 0, x, 0, 5, x, 0, -5;
    Triangles upper(4, 3), lower(4, 3);
    upper << 0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4;
    lower << 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5;
    part.pieces.push_back({name + "_upper", upper, {0.9, 0.9, 0.85}, 0.4});
    part.pieces.push_back({name + "_lower", lower, {0.2, 0.05, 0.05}, 0.8});
    for (std::size_t k = 0; k < poses; ++k) {
        Positions D = Positions::Zero(6, 3);
        D.col(1).setConstant(static_cast<double>(k));
        part.poses.push_back(D);
    }
    return part;
}

}  // namespace

// Extra meshes beside the face (eyes, an inner mouth): the validator reports no errors, three.js loads
// the face unchanged and each part's pieces with the face's target names.
TEST_F(GltfExport, PartsPassTheValidatorAndLoadInThreeJsBesideTheFace) {
    FACESTATION_REQUIRE_MODEL(model);
    GltfFace face = full_face(model);
    face.parts.push_back(octahedron_part("eye_l", face.poses.size(), 30));
    face.parts.push_back(octahedron_part("eye_r", face.poses.size(), -30));
    const fs::path file = dir_ / "parts.glb";
    write_glb(file, face);
    const ValidatorRun run = run_validator(file);
    ASSERT_TRUE(run.ran);
    EXPECT_EQ(run.report["issues"]["numErrors"].get<int>(), 0) << error_messages(run.report);
    EXPECT_EQ(run.report["info"]["materialCount"].get<int>(), 5);
    EXPECT_EQ(run.report["info"]["totalVertexCount"].get<int>(), 9648 + 4 * 6);  // counted per primitive

    const fs::path script = fs::path(facestation_test_source_dir()) / "scripts" / "load-gltf-three.mjs";
    const auto [code, out] = run_node(script, file);
    ASSERT_EQ(code, 0) << out;
    const auto j = nlohmann::json::parse(out);
    ASSERT_EQ(j["meshes"].size(), 5u) << out;  // the face, then two primitives per part
    EXPECT_EQ(j["meshes"][0]["vertices"].get<Eigen::Index>(), 9648);
    EXPECT_EQ(j["meshes"][0]["triangles"].get<Eigen::Index>(), face.neutral.F.rows());
    for (std::size_t m = 1; m < 5; ++m) {
        EXPECT_EQ(j["meshes"][m]["vertices"].get<int>(), 6) << out;
        EXPECT_EQ(j["meshes"][m]["target_names"], j["meshes"][0]["target_names"]) << out;
    }
}

TEST_F(GltfExport, BadPartsAreRejected) {
    FACESTATION_REQUIRE_MODEL(model);
    const GltfFace good = full_face(model);
    auto expect_invalid = [&](const GltfPart& part, const std::string& fragment) {
        GltfFace f = good;
        f.parts.push_back(part);
        try {
            (void)encode_glb(f);
            ADD_FAILURE() << fragment << ": no error";
        } catch (const Error& e) {
            EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument) << e.what();
            EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
        }
    };
    GltfPart p = octahedron_part("teeth", good.poses.size(), 0);
    p.poses.pop_back();
    expect_invalid(p, "poses for the face's");
    p = octahedron_part("face", good.poses.size(), 0);
    expect_invalid(p, "used twice");
    p = octahedron_part("teeth", good.poses.size(), 0);
    p.pieces[1].F(0, 0) = 6;
    expect_invalid(p, "index out of range");
}
