// The photo-to-3D reconstruction (processing/reconstruction.h) on simulated people: a model trained
// on 10 people x 7 poses (scanned and corresponded directly, sim/reconstruction_data.h), both methods
// on people outside the training set against the mean face, the landmark fit inside the model's span,
// serialisation, and bad input.
#include "facestation/processing/reconstruction.h"

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <random>

#include "facestation/core/error.h"
#include "facestation/core/image_io.h"
#include "facestation/processing/face_landmarks_2d.h"
#include "facestation/processing/rigid_alignment.h"
#include "facestation/sim/reconstruction_data.h"
#include "test_data.h"

namespace facestation {
namespace {

using processing::ReconstructionMethod;

constexpr int kTrainingPeople = 10;
constexpr std::uint64_t kFirstTrainingSeed = 9100;
constexpr std::uint64_t kFirstHeldOutSeed = 9500;

struct Trained {
    processing::ReconstructionModel model;
    std::vector<sim::SimulatedPhoto> held_out;
};

// Built once for the whole binary (about 25 s): 70 scans and 4 held-out photos, with 320 x 240
// photos (a quarter of the station's pixels) to render fast.
const sim::ScannerOptions& scanner() {
    static const sim::ScannerOptions o = sim::photo_scanner_options(320);
    return o;
}

const Trained& trained(const processing::FaceModel& face_model) {
    static const Trained t = [&] {
        Trained out;
        std::vector<processing::TrainingFace> faces;
        Triangles F;
        for (int p = 0; p < kTrainingPeople; ++p) {
            auto person = sim::simulated_training_faces(face_model, kFirstTrainingSeed + static_cast<std::uint64_t>(p), sim::paper_poses(), &F, scanner());
            faces.insert(faces.end(), person.begin(), person.end());
        }
        out.model = processing::train_reconstruction_model(faces, F);
        for (std::uint64_t s = 0; s < 4; ++s) out.held_out.push_back(sim::simulated_photo(face_model, kFirstHeldOutSeed + s, 0, scanner()));
        return out;
    }();
    return t;
}

// A small model (5 people x 3 poses) for the tests that need a model but not its accuracy: each
// ctest process builds its own fixture, so only one test pays for the 70-face model.
const Trained& small(const processing::FaceModel& face_model) {
    static const Trained t = [&] {
        Trained out;
        std::vector<processing::TrainingFace> faces;
        Triangles F;
        for (int p = 0; p < 5; ++p) {
            auto person = sim::simulated_training_faces(face_model, kFirstTrainingSeed + 50 + static_cast<std::uint64_t>(p),
                                                        {Pose::kNeutral, Pose::kJoy, Pose::kSurprise}, &F, scanner());
            faces.insert(faces.end(), person.begin(), person.end());
        }
        out.model = processing::train_reconstruction_model(faces, F);
        out.held_out.push_back(sim::simulated_photo(face_model, kFirstHeldOutSeed, 0, scanner()));
        return out;
    }();
    return t;
}

Positions aligned_to(const Positions& estimate, const Positions& truth) {
    const Eigen::Isometry3d T = processing::rigid_fit(estimate, truth);
    return (estimate * T.linear().transpose()).rowwise() + T.translation().transpose();
}

double mean_error(const Positions& estimate, const Positions& truth) {
    return (aligned_to(estimate, truth) - truth).rowwise().norm().mean();
}

// One test for everything the 70-face model answers (it takes most of this binary's time).
TEST(Reconstruction, SeventyFacesTrainAModelThatBeatsTheMeanFace) {
    FACESTATION_REQUIRE_MODEL(face_model);
    const auto& m = trained(face_model).model;
    EXPECT_EQ(m.training_faces, 70);
    EXPECT_EQ(m.training_subjects.size(), 10u);
    EXPECT_EQ(m.vertex_count(), 9648);
    EXPECT_EQ(m.geometry.modes(), 69);
    EXPECT_EQ(m.F.rows(), 18944);
    // Variance explained is a partition of the total, in decreasing order.
    EXPECT_NEAR(m.geometry.variance_explained.sum(), 1.0, 1e-6);
    for (int k = 1; k < m.geometry.modes(); ++k) EXPECT_LE(m.geometry.variance_explained(k), m.geometry.variance_explained(k - 1) + 1e-12);
    ASSERT_TRUE(m.camera.has_value());
    // The camera fitted from the registration is the simulator's colour camera.
    const auto truth = sim::colour_camera(scanner());
    EXPECT_NEAR(m.camera->focal_px, truth.focal_px, 0.01 * truth.focal_px);
    EXPECT_NEAR(m.camera->cx, truth.cx, 3.0);
    EXPECT_NEAR(m.camera->cy, truth.cy, 3.0);
    EXPECT_GT(m.prior_weight, 0.0);
    EXPECT_GT(m.mask_pixels.size(), 1000u);
    const auto& t = trained(face_model);
    {
        SCOPED_TRACE("held-out people");

    double mean_face = 0, fit = 0, tex = 0;
    for (std::size_t i = 0; i < t.held_out.size(); ++i) {
        const auto& photo = t.held_out[i];
        const auto clicks = sim::operator_clicks_2d(photo.exact, 1.0, 17 + i);
        processing::ReconstructionOptions o;
        o.texture = false;
        o.method = ReconstructionMethod::kLandmarkFit;
        const auto a = processing::reconstruct_face(t.model, photo.photo, clicks, o);
        o.method = ReconstructionMethod::kTexturePca;
        const auto b = processing::reconstruct_face(t.model, photo.photo, clicks, o);
        mean_face += mean_error(t.model.mean_shape(), photo.truth);
        fit += mean_error(a.mesh.V, photo.truth);
        tex += mean_error(b.mesh.V, photo.truth);
        EXPECT_LT(a.residual_px, 4.0) << photo.subject;
    }
    const double n = static_cast<double>(t.held_out.size());
    std::cout << "held-out mean error (mm): mean face " << mean_face / n << ", landmark fit " << fit / n << ", texture-pca " << tex / n
              << "\n";
    EXPECT_LT(fit, mean_face);
    EXPECT_LT(tex, mean_face);
    }
    {
        SCOPED_TRACE("inside the model's span");

    std::mt19937_64 rng(5);
    std::normal_distribution<double> n01(0.0, 1.0);
    Eigen::VectorXd c(m.geometry.modes());
    for (int k = 0; k < c.size(); ++k) c(k) = 0.8 * n01(rng) * m.geometry.stddev(k);
    const Positions truth = m.shape(c);
    // Posed 1.2 m in front of the model's camera, turned a few degrees.
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = (Eigen::AngleAxisd(0.06, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(-0.04, Eigen::Vector3d::UnitX())).toRotationMatrix();
    pose.translation() = Eigen::Vector3d(5, -8, -1200);
    processing::Landmarks2D lm;
    lm.image_width = m.camera->width;
    lm.image_height = m.camera->height;
    for (int l = 0; l < 48; ++l) {
        lm.points.row(l) = m.camera->project(pose * Eigen::Vector3d(truth.row(m.landmark_vertices[static_cast<std::size_t>(l)]))).transpose();
        lm.visible[static_cast<std::size_t>(l)] = 1;
    }
    ColourImage blank{lm.image_width, lm.image_height, std::vector<std::uint8_t>(static_cast<std::size_t>(lm.image_width) * lm.image_height * 3, 128)};
    processing::ReconstructionOptions o;
    o.texture = false;
    o.iterations = 10;
    const auto r = processing::reconstruct_face(m, blank, lm, o);
    const double err = mean_error(r.mesh.V, truth), mean_face = mean_error(m.mean_shape(), truth);
    std::cout << "in-span fit: " << err << " mm (mean face " << mean_face << " mm), residual " << r.residual_px << " px\n";
    EXPECT_TRUE(r.pinhole);
    EXPECT_LT(r.residual_px, 1.0);  // the prior keeps a little residual (measured 0.6 px)
    // 48 landmarks cannot pin 69 modes; within the span the fit gets well under the mean face's error
    // and below 1.5 mm (measured about 1 mm on this face).
    EXPECT_LT(err, 1.5);
    EXPECT_LT(err, 0.6 * mean_face);
    // The recovered pose is the one the face was placed in.
    EXPECT_NEAR(r.pose.translation().z(), pose.translation().z(), 30.0);
    }
}

TEST(Reconstruction, TexturesVisibleVerticesFromThePhoto) {
    FACESTATION_REQUIRE_MODEL(face_model);
    const auto& t = small(face_model);
    const auto& photo = t.held_out.front();
    const auto r = processing::reconstruct_face(t.model, photo.photo, photo.exact);
    ASSERT_EQ(r.mesh.colours.rows(), 9648);
    ASSERT_EQ(r.mesh.uv.rows(), 9648);
    // A frontal photo sees most of the face mask; the hidden rest takes the mean colour from the band.
    EXPECT_GT(r.visible_vertices, 9648 * 7 / 10);
    EXPECT_LT(r.visible_vertices, 9648);
    EXPECT_GT(r.texture.height, photo.photo.height);
    EXPECT_EQ(r.texture.width, photo.photo.width);
    // The nose tip's colour is the photo's at its projection.
    const int v = t.model.landmark_vertices[37];
    const double x = r.mesh.uv(v, 0) * r.texture.width - 0.5, y = (1 - r.mesh.uv(v, 1)) * r.texture.height - 0.5;
    EXPECT_NEAR(x, photo.exact.points(37, 0), 4.0);
    EXPECT_NEAR(y, photo.exact.points(37, 1), 4.0);
}

TEST(Reconstruction, ModelSurvivesSerialisation) {
    FACESTATION_REQUIRE_MODEL(face_model);
    const auto& t = small(face_model);
    const auto blob = processing::serialise_model(t.model);
    const auto back = processing::deserialise_model(blob);
    EXPECT_EQ(back.training_subjects, t.model.training_subjects);
    EXPECT_EQ(back.prior_weight, t.model.prior_weight);
    EXPECT_TRUE(back.geometry.basis.isApprox(t.model.geometry.basis));
    const auto& photo = t.held_out.front();
    processing::ReconstructionOptions o;
    o.texture = false;
    const auto a = processing::reconstruct_face(t.model, photo.photo, photo.exact, o);
    const auto b = processing::reconstruct_face(back, photo.photo, photo.exact, o);
    EXPECT_LT((a.mesh.V - b.mesh.V).cwiseAbs().maxCoeff(), 1e-9);
    // A damaged blob is refused.
    EXPECT_THROW(processing::deserialise_model(blob.substr(0, blob.size() / 2)), Error);
    std::string bad = blob;
    bad[4] = 9;
    EXPECT_THROW(processing::deserialise_model(bad), Error);
}

TEST(Reconstruction, RefusesBadInput) {
    FACESTATION_REQUIRE_MODEL(face_model);
    const auto& t = small(face_model);
    const auto& photo = t.held_out.front();
    auto code_of = [](auto&& f) {
        try {
            f();
        } catch (const Error& e) {
            return e.code();
        }
        return ErrorCode::kInternal;
    };
    ColourImage tiny{16, 16, std::vector<std::uint8_t>(16 * 16 * 3, 0)};
    EXPECT_EQ(code_of([&] { processing::reconstruct_face(t.model, tiny, photo.exact); }), ErrorCode::kInvalidArgument);
    auto few = photo.exact;
    for (int l = 5; l < 48; ++l) few.visible[static_cast<std::size_t>(l)] = 0;
    EXPECT_EQ(code_of([&] { processing::reconstruct_face(t.model, photo.photo, few); }), ErrorCode::kInvalidArgument);
    auto other_size = photo.exact;
    other_size.image_width = 800;
    EXPECT_EQ(code_of([&] { processing::reconstruct_face(t.model, photo.photo, other_size); }), ErrorCode::kInvalidArgument);
    processing::ReconstructionOptions o;
    o.modes = t.model.geometry.modes() + 1;
    EXPECT_EQ(code_of([&] { processing::reconstruct_face(t.model, photo.photo, photo.exact, o); }), ErrorCode::kInvalidArgument);
    // A landmark file with a point outside the image, and a training request for more modes than faces.
    EXPECT_EQ(code_of([&] {
                  processing::parse_landmarks_2d(R"({"image":{"width":640,"height":480},"landmarks":[{"name":"nose_tip","x":700,"y":10}]})", "t");
              }),
              ErrorCode::kInvalidArgument);
    std::vector<processing::TrainingFace> two{sim::simulated_training_face(face_model, 1, Pose::kNeutral, 0, nullptr, scanner()),
                                              sim::simulated_training_face(face_model, 2, Pose::kNeutral, 0, nullptr, scanner())};
    processing::ReconstructionTrainingOptions to;
    to.geometry_modes = 5;
    EXPECT_EQ(code_of([&] { processing::train_reconstruction_model(two, t.model.F, to); }), ErrorCode::kInvalidArgument);
}

TEST(Landmarks2D, RoundTripsThroughTheFile) {
    processing::Landmarks2D lm;
    lm.image_width = 640;
    lm.image_height = 480;
    lm.source = "auto";
    for (int l = 0; l < 48; l += 2) {
        lm.points(l, 0) = 10.5 + l;
        lm.points(l, 1) = 20.25 + 2 * l;
        lm.visible[static_cast<std::size_t>(l)] = 1;
    }
    lm.contour[0] = 1;
    const auto back = processing::parse_landmarks_2d(processing::format_landmarks_2d(lm), "t");
    EXPECT_EQ(back.visible, lm.visible);
    EXPECT_EQ(back.contour, lm.contour);
    EXPECT_EQ(back.source, "auto");
    for (int l = 0; l < 48; l += 2) EXPECT_EQ(back.points.row(l), lm.points.row(l));
    EXPECT_THROW(processing::parse_landmarks_2d(R"({"image":{"width":640,"height":480},"landmarks":[{"name":"nose","x":1,"y":1}]})", "t"),
                 Error);
}

}  // namespace
}  // namespace facestation

// ---- automatic 2D landmarks (dlib) ----

namespace facestation {
namespace {

double mean_pixel_distance(const processing::Landmarks2D& a, const processing::Landmarks2D& b, int& n) {
    double sum = 0;
    n = 0;
    for (int l = 0; l < 48; ++l)
        if (a.visible[static_cast<std::size_t>(l)] && b.visible[static_cast<std::size_t>(l)]) {
            sum += (a.points.row(l) - b.points.row(l)).norm();
            ++n;
        }
    return n ? sum / n : 0.0;
}

TEST(FaceLandmarks2D, DlibPointsLandNearTheTruthOnASimulatedPhoto) {
    FACESTATION_REQUIRE_MODEL(face_model);
    const auto photo = sim::simulated_photo(face_model, kFirstHeldOutSeed + 7);  // station size, 640 x 480
    const auto d = processing::detect_landmarks_2d(photo.photo);
    EXPECT_EQ(d.faces_found, 1);
    EXPECT_EQ(d.landmarks.visible_count(), 35);
    int n = 0, m = 0;
    const double auto_px = mean_pixel_distance(d.landmarks, photo.exact, n);
    const double operator_px = mean_pixel_distance(sim::operator_clicks_2d(photo.exact, 2.0, 4), photo.exact, m);
    EXPECT_EQ(n, 35);
    std::cout << "dlib vs truth: " << auto_px << " px mean over " << n << " landmarks (operator at 2 px sigma: " << operator_px << " px)\n";
    // A rendered face is not the photographs dlib was trained on, and its jaw points sit on the outline:
    // a few pixels, not tens, on a face about 240 px wide.
    EXPECT_LT(auto_px, 12.0);
}

// The real photograph: scikit-image's astronaut (Eileen Collins, NASA; "No known copyright
// restrictions, released into the public domain" in skimage/data/_fetchers.py), shipped by Debian's
// python3-skimage at the path below (scripts/setup installs it).
TEST(FaceLandmarks2D, FindsTheFaceInARealPortraitAndTheFitExplainsIt) {
    FACESTATION_REQUIRE_MODEL(face_model);
    const std::filesystem::path path = "/usr/lib/python3/dist-packages/skimage/data/astronaut.png";
    ASSERT_TRUE(std::filesystem::exists(path)) << "install python3-skimage (scripts/setup)";
    const ColourImage photo = read_png(path);
    const auto d = processing::detect_landmarks_2d(photo);
    EXPECT_EQ(d.faces_found, 1);
    EXPECT_GT(d.box_width_px, 60.0);
    // Her left eye (subject's left) appears on the image's right.
    EXPECT_GT(d.landmarks.points(34, 0), d.landmarks.points(28, 0));
    const auto& t = small(face_model);
    processing::ReconstructionOptions o;
    o.texture = false;
    const auto r = processing::reconstruct_face(t.model, photo, d.landmarks, o);
    EXPECT_FALSE(r.pinhole);  // unknown intrinsics: scaled orthographic
    std::cout << "astronaut: box " << d.box_width_px << " px, fit residual " << r.residual_px << " px\n";
    EXPECT_LT(r.residual_px, 0.04 * d.box_width_px);
}

}  // namespace
}  // namespace facestation

namespace facestation {
namespace {

TEST(Pca, BasisIsOrthonormalAndSpansTheSamples) {
    std::mt19937_64 rng(3);
    std::normal_distribution<double> n01(0.0, 1.0);
    Eigen::MatrixXd X(12, 300);
    for (Eigen::Index i = 0; i < X.rows(); ++i)
        for (Eigen::Index j = 0; j < X.cols(); ++j) X(i, j) = n01(rng) * (1.0 + static_cast<double>(j % 7));
    const auto pca = processing::fit_pca(X);
    EXPECT_EQ(pca.modes(), 11);
    EXPECT_LT((pca.basis.transpose() * pca.basis - Eigen::MatrixXd::Identity(11, 11)).cwiseAbs().maxCoeff(), 1e-9);
    for (Eigen::Index i = 0; i < X.rows(); ++i)
        EXPECT_LT((pca.reconstruct(pca.project(X.row(i).transpose())) - X.row(i).transpose()).norm(), 1e-8);
    // Variance per mode: the sample variance along it, in decreasing order.
    const Eigen::VectorXd along = (X.rowwise() - pca.mean.transpose()) * pca.basis.col(0);
    EXPECT_NEAR(pca.stddev(0), std::sqrt(along.squaredNorm() / 11.0), 1e-9);
    for (int k = 1; k < pca.modes(); ++k) EXPECT_LE(pca.stddev(k), pca.stddev(k - 1));
    EXPECT_THROW(processing::fit_pca(X, 12), Error);
}

}  // namespace
}  // namespace facestation
