// The one export path (face_export.h) written to real files and read back: .glb with its morph
// targets and animation, .ply per frame, .png renders, a face folder, and the one-line refusals.
#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <sstream>

#include "faces_test_support.h"
#include "facestation/core/image_io.h"
#include "facestation/core/mesh_io.h"
#include "facestation/faces/face_edits.h"
#include "facestation/faces/face_export.h"

namespace facestation::faces {
namespace {

using testing::grid_face;
using testing::TempDir;

std::string slurp(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

TEST(OutputFormat, ChosenByExtensionCaseInsensitiveAndRefusedWithTheAllowedList) {
    EXPECT_EQ(output_format("a/face.GLB", {OutputFormat::kGlb, OutputFormat::kPly}), OutputFormat::kGlb);
    EXPECT_EQ(output_format("x.ply", {OutputFormat::kGlb, OutputFormat::kPly}), OutputFormat::kPly);
    EXPECT_FACES_ERROR(output_format("x.obj", {OutputFormat::kGlb, OutputFormat::kPly}), ErrorCode::kInvalidArgument,
                       "--out x.obj: the file must end in .glb, .ply");
    EXPECT_FACES_ERROR(output_format("noext", {OutputFormat::kPng}), ErrorCode::kInvalidArgument, "must end in .png");
}

TEST(EveryPoseInTurn, PeaksEachPoseOnceAtHalfASecondIntervals) {
    const Face face = grid_face();
    const Animation a = default_animation(face);
    ASSERT_EQ(a.frames.weights.cols(), 2);
    // 2 poses x 1 s at 30 fps: 61 frames; joy peaks at 0.5 s, surprise at 1.5 s, never together.
    ASSERT_EQ(a.frames.weights.rows(), 61);
    EXPECT_NEAR(a.frames.weights(15, 0), 1.0, 1e-9);
    EXPECT_NEAR(a.frames.weights(15, 1), 0.0, 1e-9);
    EXPECT_NEAR(a.frames.weights(45, 1), 1.0, 1e-9);
    EXPECT_NEAR(a.frames.weights(60, 0) + a.frames.weights(60, 1), 0.0, 1e-9);
    EXPECT_EQ(a.name, kEveryPoseInTurn);
}

TEST(WriteFace, GlbCarriesTheMorphTargetsTextureAndAnimation) {
    TempDir dir;
    const Face face = grid_face();
    const auto files = write_face(dir / "out/face.glb", OutputFormat::kGlb, face, default_animation(face));
    ASSERT_EQ(files.size(), 1u);
    const std::string glb = slurp(files[0]);
    ASSERT_GT(glb.size(), 20u);
    EXPECT_EQ(glb.substr(0, 4), "glTF");
    // The JSON chunk names both morph targets, the animation, the texture's image and uv.
    for (const char* s : {"\"joy\"", "\"surprise\"", "every pose in turn", "image/png", "TEXCOORD_0", "weights"})
        EXPECT_NE(glb.find(s), std::string::npos) << s;
    EXPECT_EQ(encode_face_glb(face, default_animation(face)), glb);
}

TEST(WriteFace, GlbOfAnUntexturedFaceHasNoImage) {
    TempDir dir;
    Face face = grid_face();
    face.texture.reset();
    write_face(dir / "face.glb", OutputFormat::kGlb, face, default_animation(face));
    const std::string glb = slurp(dir / "face.glb");
    EXPECT_EQ(glb.find("image/png"), std::string::npos);
    EXPECT_NE(glb.find("\"joy\""), std::string::npos);
}

TEST(WriteFace, PlyWritesOneFilePerFrameWithTheBlendedPositionsAndUv) {
    TempDir dir;
    const Face face = grid_face();
    Animation a;
    a.basis = face.basis;
    a.frames.times_s = {0.0, 0.1, 0.2};
    a.frames.weights = Eigen::MatrixXd::Zero(3, 2);
    a.frames.weights(1, 0) = 0.5;
    a.frames.weights(2, 0) = 1.0;
    a.frames.weights(2, 1) = 1.0;
    const auto files = write_face(dir / "talk.ply", OutputFormat::kPly, face, a);
    ASSERT_EQ(files.size(), 3u);
    EXPECT_EQ(files[1].filename(), "talk-0001.ply");
    const Mesh m1 = read_mesh(files[1]), m2 = read_mesh(files[2]);
    EXPECT_NEAR(m1.V(0, 2), 2.5, 1e-4);
    EXPECT_NEAR(m2.V(0, 2), 5.0, 1e-4);
    EXPECT_NEAR(m2.V(0, 1), face.mesh.V(0, 1) + 3.0, 1e-4);
    EXPECT_EQ(m2.F.rows(), face.mesh.F.rows());
    EXPECT_EQ(m2.uv.rows(), face.mesh.V.rows());
}

TEST(WriteFace, PngRendersTheTextureAndMp4IsRefusedForAShape) {
    TempDir dir;
    const Face face = grid_face();
    write_face_shape(dir / "still.png", OutputFormat::kPng, face, face.mesh.V);
    const ColourImage img = read_png(dir / "still.png");
    EXPECT_EQ(img.width, 640);
    EXPECT_EQ(img.height, 480);
    // Both halves of the texture show: reddish and bluish pixels.
    int red = 0, blue = 0;
    for (std::size_t p = 0; p + 2 < img.rgb.size(); p += 3) {
        red += img.rgb[p] > 120 && img.rgb[p + 2] < 80;
        blue += img.rgb[p + 2] > 120 && img.rgb[p] < 80;
    }
    EXPECT_GT(red, 1000);
    EXPECT_GT(blue, 1000);
    EXPECT_FACES_ERROR(write_face_shape(dir / "x.mp4", OutputFormat::kMp4, face, face.mesh.V), ErrorCode::kInvalidArgument, ".glb, .ply or .png");
}

TEST(WriteFaceFolder, WritesTheGlbAndAPlyPerPoseWithTheGlbsUv) {
    TempDir dir;
    const Face face = grid_face();
    const auto files = write_face_folder(dir / "export", face, default_animation(face));
    const std::vector<std::string> expected{"face.glb", "neutral.ply", "joy.ply", "surprise.ply", "texture.png"};
    EXPECT_EQ(files, expected);
    // Blender's importer reads s, t as texture coordinates and MeshLab's TextureFile comment names the image.
    const std::string header = slurp(dir / "export/joy.ply").substr(0, 400);
    EXPECT_NE(header.find("comment TextureFile texture.png\n"), std::string::npos) << header;
    EXPECT_NE(header.find("property float s\nproperty float t\n"), std::string::npos) << header;
    EXPECT_EQ(read_png(dir / "export/texture.png").width, 64);
    const Mesh joy = read_mesh(dir / "export/joy.ply");
    EXPECT_NEAR(joy.V(7, 2), face.mesh.V(7, 2) + 5.0, 1e-4);
    EXPECT_NEAR(joy.uv(7, 0), face.mesh.uv(7, 0), 1e-6);
}

// The edits fit faces on the corresponded mesh's stable regions, so they need its 9,648 rows; the
// geometry of those rows does not matter here.
Face random_corresponded_face(unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-80.0, 80.0);
    Face f;
    f.mesh.V.resize(9648, 3);
    for (Eigen::Index i = 0; i < f.mesh.V.size(); ++i) f.mesh.V.data()[i] = u(rng);
    f.basis.neutral = f.mesh.V;
    f.basis.names = {"joy"};
    f.basis.displacements = {Positions::Constant(9648, 3, 2.0)};
    return f;
}

TEST(FaceEdits, TransferOntoItselfGivesBackItsPosesAndCaricatureKeepsThePoses) {
    const Face face = random_corresponded_face(7);
    processing::TransferResult fit;
    const Face self = transferred(face.basis, face, &fit);
    ASSERT_EQ(self.basis.names, face.basis.names);
    EXPECT_LT((self.basis.displacements[0] - face.basis.displacements[0]).cwiseAbs().maxCoeff(), 1e-6);
    EXPECT_NEAR(fit.scale.x(), 1.0, 1e-9);
    EXPECT_EQ(self.mesh.V, face.mesh.V);

    const Face other = random_corresponded_face(8);
    const Face same = caricatured(face, other.mesh.V, 1.0);
    EXPECT_LT((same.mesh.V - face.mesh.V).cwiseAbs().maxCoeff(), 1e-9);
    const Face towards = caricatured(face, other.mesh.V, 0.0);
    EXPECT_GT((towards.mesh.V - face.mesh.V).rowwise().norm().mean(), 10.0);
    EXPECT_EQ(towards.basis.neutral, towards.mesh.V);
    EXPECT_EQ(towards.basis.displacements[0], face.basis.displacements[0]);
}

}  // namespace
}  // namespace facestation::faces
