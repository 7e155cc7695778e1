// What the simulated scanner looks at: a triangle mesh in its own (model) frame with a material per
// triangle and an albedo texture. make_face_target() builds it from a person in an expression: the
// face, head and neck, mouth interior, eye sockets and eyeballs of the ICT model (kSceneVertices),
// without the render-only shells. Tests build other targets (a flat matte plate) by hand.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/processing/face_model.h"
#include "facestation/sim/albedo.h"
#include "facestation/sim/person.h"

namespace facestation::sim {

struct SurfaceMaterial {
    Eigen::Vector3d albedo{0.5, 0.5, 0.5};  // linear RGB (multiplied by the texture when textured)
    double laser_reflectance = 0.5;         // at 690 nm (replaced by the texture's when textured)
    double specular = 0.0;                  // specular reflectance (colour image and laser saturation)
    double shininess = 20.0;                // Blinn-Phong exponent
    double noise_factor = 1.0;              // depth-noise factor over the maker's matte target (skin: 3-10)
    double dropout_probability = 0.0;       // extra random dropout (mislocated peaks on the eye)
    bool textured = false;
};

struct ScanTarget {
    Positions V;                        // #V x 3, mm, target (model) frame
    Triangles F;                        // #F x 3
    std::vector<int> triangle_id;       // per F row: the id truth reports (FaceModel::triangles row)
    std::vector<std::uint8_t> material; // per F row: index into materials
    std::vector<char> raw_region;       // per F row: 1 if its samples belong to the raw face mesh
    std::vector<SurfaceMaterial> materials;
    TexCoords corner_uv;                // (3 #F) x 2: uv of corner k of triangle f at row 3 f + k
    const AlbedoTexture* texture = nullptr;  // for textured materials; must outlive the target's use
};

// The material indices make_face_target() uses.
enum FaceMaterial : std::uint8_t { kSkin, kSclera, kIris, kPupil, kMouth, kTeeth, kEyeSocket, kFaceMaterialCount };

struct FaceMaterialOptions {
    double skin_noise_factor = 4.0;     // k_skin 3-10 for skin under a laser stripe
    double eye_noise_factor = 3.0;      // on top of the skin factor
    double eye_dropout = 0.4;           // sclera and iris: weak or mislocated peaks (laser scanning on skin)
    double skin_specular = 0.06;
    // Raw mesh region: the narrow face area (ICT polygons 0-6559, about the paper's crop) or the full
    // face area (0-9229, with ears and upper neck); eyeballs and the mouth interior are always in it.
    bool narrow_raw_region = true;
};

// The person in the given expression (weights as ScanVariation::expression_weights), model frame.
// `albedo` must outlive the target. The raw region is the face area plus eyeballs and mouth interior
// (the paper's scans are cropped to the face; the rest of the head is seen but not meshed).
ScanTarget make_face_target(const processing::FaceModel& model, const Person& person, const AlbedoTexture& albedo,
                            const Eigen::VectorXd& expression_weights, const FaceMaterialOptions& options = {});

}  // namespace facestation::sim
