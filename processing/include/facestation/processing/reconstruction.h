// A 3D face from one frontal photo (the paper's photo-reconstruction references), with a model learned
// from corresponded
// faces of the catalogue (never from the ICT model the simulator uses).
//
// Training: each face is a corresponded 9,648-vertex mesh and its registered colour image. The meshes
// are rigidly aligned (generalised Procrustes, no scale: size is identity) and give a geometry PCA;
// each image is warped piecewise-affinely over the 74 base triangles to a mean 2D landmark shape
// (texture normalisation, OpenCV) and gives a texture PCA; a ridge regression maps texture
// coefficients to geometry coefficients (the paper's method). Regularisation weights are chosen by
// cross-validation across training subjects, never by hand.
//
// Reconstruction, two methods:
//  - texture-pca (the paper's, after Mena-Chalco et al. 2009): landmarks -> normalised texture ->
//    texture coefficients -> geometry coefficients -> mesh.
//  - landmark-fit (as current 3D morphable-model fitters such as eos do): alternate a camera (scaled
//    orthographic by a linear solve, then a pinhole with known intrinsics refined by Gauss-Newton) and
//    the shape (regularised linear least squares on the 2D landmarks), with contour landmarks moved
//    along the jaw every iteration.
// Both texture the result by projecting the photo onto the posed mesh with a visibility test (Embree);
// vertices not seen take the model's mean colour.
//
// Frames: training meshes in their scanner frame (mm; camera at the origin looking along -z, +y up);
// a pinhole camera maps p to (cx + f p.x / -p.z, cy - f p.y / -p.z) pixels, row 0 at the top.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/core/range_image.h"
#include "facestation/processing/landmarks_2d.h"
#include "facestation/processing/pca.h"
#include "facestation/processing/photo_camera.h"

namespace facestation::processing {

// One training face: a corresponded mesh and where each of its vertices lies in its colour image.
struct TrainingFace {
    std::string subject;    // the subject it belongs to (cross-validation never splits a subject)
    std::string pose;
    Positions V;            // 9,648 x 3, mm, the scan's frame
    Pixels pixels;          // 9,648 x 2: each vertex's position in `photo`
    ColourImage photo;      // the registered colour image
    Positions landmarks;    // 48 x 3 (the scan's landmarks, same frame), or empty: vertices 0..47
};

struct ReconstructionTrainingOptions {
    int geometry_modes = 0;   // <= 0: as many as the training set supports (faces - 1)
    int texture_modes = 0;    // <= 0: as many as the training set supports
    int texture_size = 64;    // side of the normalised texture (pixels)
    // The texture-to-geometry regression also sees the 2D landmark shape (similarity removed): the
    // landmarks that normalise the texture carry shape too. Off gives the paper's texture alone.
    bool regression_uses_shape = true;
    // Candidates for the landmark fit's prior weight and the regression's ridge, chosen by k-fold
    // cross-validation over training subjects (3D error after rigid alignment).
    std::vector<double> prior_candidates{0.03, 0.1, 0.3, 1, 3, 10, 30, 100};
    std::vector<double> ridge_candidates{1e-3, 1e-2, 0.1, 1, 10, 100};
    int folds = 5;
    double validation_click_px = 1.0;  // landmark noise of the validation fits
    std::uint64_t seed = 1;
};

struct ReconstructionModel {
    static constexpr int kFormatVersion = 1;

    std::vector<std::string> training_subjects;  // distinct, in first-seen order
    int training_faces = 0;
    Triangles F;                       // the corresponded mesh's triangles
    std::vector<int> landmark_vertices;  // 48: the base landmarks' vertex ids in the mesh
    PcaSpace geometry;                 // 3 x 9,648 (x, y, z per vertex), mm, model frame
    PcaSpace texture;                  // normalised texture, RGB in [0, 1] per mask pixel
    Eigen::MatrixXd regression;        // geometry modes x (texture modes [+ 96 shape] + 1)
    bool regression_uses_shape = true;
    double regression_ridge = 0.0;     // chosen by validation
    double prior_weight = 1.0;         // landmark fit, chosen by validation
    int texture_size = 64;
    Pixels reference_shape;            // 48 x 2: landmarks in the normalised texture (pixels)
    Eigen::VectorXd shape_stddev;      // 96: spread of the similarity-aligned 2D landmark shapes
    std::vector<int> mask_pixels;      // normalised-texture pixels inside the base mesh (row * size + col)
    std::vector<int> mask_triangle;    // per mask pixel: its base triangle
    Pixels mask_barycentric;           // per mask pixel: barycentric (b1, b2) in that triangle
    Eigen::MatrixXd mean_colour;       // #V x 3 RGB 0..255: the training faces' mean per vertex
    std::optional<PinholeCamera> camera;  // the training images' camera, fitted from their registration

    int vertex_count() const { return static_cast<int>(geometry.dimension() / 3); }
    Positions mean_shape() const;
    Positions shape(const Eigen::VectorXd& coefficients) const;  // #V x 3, model frame
};

// Trains on `faces` (at least 2 subjects; every face the same vertex count, with pixels and photo),
// whose common triangles are `F` (the corresponded mesh's). Throws Error(kInvalidArgument) for an empty or inconsistent training set, more modes
// requested than the faces support, or a texture size outside 16..256.
ReconstructionModel train_reconstruction_model(const std::vector<TrainingFace>& faces, const Triangles& F,
                                               const ReconstructionTrainingOptions& options = {});

// Binary serialisation (little-endian, versioned). read throws Error(kCorrupt) for a blob that is not a
// model of kFormatVersion.
std::string serialise_model(const ReconstructionModel& model);
ReconstructionModel deserialise_model(const std::string& blob);

enum class ReconstructionMethod { kTexturePca, kLandmarkFit };
std::string method_name(ReconstructionMethod method);  // "texture-pca", "landmark-fit"
std::optional<ReconstructionMethod> parse_method(const std::string& name);

struct ReconstructionOptions {
    ReconstructionMethod method = ReconstructionMethod::kLandmarkFit;
    // The photo's camera; default: the model's camera when the photo has its size, otherwise scaled
    // orthographic only (an archive portrait with unknown intrinsics).
    std::optional<PinholeCamera> camera;
    bool orthographic_only = false;
    std::optional<double> prior_weight;  // default: the model's validated weight
    int iterations = 6;
    int modes = 0;                       // <= 0: all of the model's geometry modes
    bool texture = true;                 // project the photo (visibility by ray casting)
};

struct Reconstruction {
    ReconstructionMethod method = ReconstructionMethod::kLandmarkFit;
    Mesh mesh;                     // #V x 3 mm in the photo's camera frame (pinhole) or the model frame
                                   // (orthographic); F; colours; uv into `texture`
    ColourImage texture;           // the photo with one band below holding the hidden vertices' mean colours
    Eigen::VectorXd coefficients;  // geometry coefficients
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // model frame -> camera frame
    double scale = 1.0;            // orthographic pixels per mm (when not pinhole)
    bool pinhole = false;
    double residual_px = 0.0;      // RMS distance of the visible landmarks to the fitted mesh's
    int visible_vertices = 0;      // vertices textured from the photo
    int landmarks_used = 0;
};

// Throws Error(kInvalidArgument) for a photo smaller than 32 x 32, landmarks made for another image
// size, fewer than 6 visible landmarks (landmark fit), a missing landmark the texture method needs and
// cannot predict, or more modes requested than the model has.
Reconstruction reconstruct_face(const ReconstructionModel& model, const ColourImage& photo, const Landmarks2D& landmarks,
                                const ReconstructionOptions& options = {});

// The photo warped to the model's reference shape over the base triangles (piecewise affine, OpenCV
// remap): RGB in [0, 1] per mask pixel (3 x mask size). `landmarks` is 48 x 2 pixels in `photo`.
Eigen::VectorXd normalised_texture(const ReconstructionModel& model, const ColourImage& photo, const Pixels& landmarks);

}  // namespace facestation::processing
