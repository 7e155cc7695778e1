// The ICT face model loader: sizes, units (mm), linear evaluation, cached reload.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>

#include "facestation/processing/face_model.h"
#include "test_data.h"

using namespace facestation;
using processing::FaceModel;

TEST(FaceModel, LoadsEveryModeInMillimetres) {
    FACESTATION_REQUIRE_MODEL(model);
    EXPECT_EQ(model.neutral.rows(), FaceModel::kVertexCount);
    EXPECT_EQ(model.identity_count(), 100);
    EXPECT_EQ(model.expression_count(), 53);
    EXPECT_EQ(model.multipie68.size(), 68u);
    EXPECT_TRUE(model.expression_index("jawOpen").has_value());
    // Nose tip (vertex 4857) is 13.07 cm in front of the origin: 130.7 mm.
    EXPECT_NEAR(model.neutral(4857, 2), 130.7, 0.1);
    // The face area is one chart of quads: two triangles per polygon.
    EXPECT_EQ(model.triangles_of(FaceModel::kFacePolygons, FaceModel::kFaceVertices).rows(), 2 * 9230);
}

TEST(FaceModel, EvaluatesLinearly) {
    FACESTATION_REQUIRE_MODEL(model);
    const Positions neutral = model.evaluate(Eigen::VectorXd(), Eigen::VectorXd());
    EXPECT_LT((neutral - model.neutral).cwiseAbs().maxCoeff(), 1e-4);
    Eigen::VectorXd a = Eigen::VectorXd::Zero(100), b = Eigen::VectorXd::Zero(53);
    a(0) = 1.0;
    b(*model.expression_index("jawOpen")) = 1.0;
    const Positions both = model.evaluate(a, b), id = model.evaluate(a, Eigen::VectorXd()), ex = model.evaluate(Eigen::VectorXd(), b);
    EXPECT_LT(((both - neutral) - (id - neutral) - (ex - neutral)).cwiseAbs().maxCoeff(), 1e-3);
    // A region evaluates the same vertices as the whole.
    const Positions face = model.evaluate(a, b, FaceModel::kFaceVertices);
    EXPECT_LT((face - both.topRows(FaceModel::kFaceVertices.size())).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_THROW(model.evaluate(Eigen::VectorXd::Zero(101), Eigen::VectorXd()), Error);
}

TEST(FaceModel, CacheRoundTripsExactly) {
    FACESTATION_REQUIRE_MODEL(model);
    // A fresh cache folder: the first load parses the OBJ files and writes it, the second reads it.
    const auto dir = std::filesystem::temp_directory_path() / ("fs-cache-test-" + std::to_string(::getpid()));
    const FaceModel parsed = processing::load_face_model(processing::locate_face_model_dir(), dir);
    ASSERT_TRUE(std::filesystem::exists(dir / "ict-face-model.bin"));
    const FaceModel cached = processing::load_face_model(processing::locate_face_model_dir(), dir);
    EXPECT_EQ(parsed.identity_deltas, cached.identity_deltas);
    EXPECT_EQ(parsed.expression_deltas, cached.expression_deltas);
    EXPECT_EQ(parsed.triangles, cached.triangles);
    EXPECT_EQ(parsed.expression_names, cached.expression_names);
    EXPECT_EQ(parsed.identity_deltas, model.identity_deltas);
    // A damaged cache is ignored, not trusted: the loader re-parses.
    std::filesystem::resize_file(dir / "ict-face-model.bin", 1000);
    const FaceModel repaired = processing::load_face_model(processing::locate_face_model_dir(), dir);
    EXPECT_EQ(repaired.identity_deltas, parsed.identity_deltas);
    std::filesystem::remove_all(dir);
}

TEST(FaceModel, MissingFolderSaysHowToGetTheData) {
    try {
        processing::load_face_model("/nonexistent/facekit");
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::kNotFound);
        EXPECT_NE(std::string(e.what()).find("vertex_indices.json"), std::string::npos);
    }
}
