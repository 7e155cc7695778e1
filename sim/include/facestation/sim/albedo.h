// A person's skin albedo, painted procedurally in the ICT model's UV space: tile 0 (u in [0, 1]) holds
// the face, tile 1 (u in [1, 2]) the back of the head and neck (ICT FaceKit). Each texel is painted
// from the rest position of the material point it covers (the model's mean neutral), so brows, lips,
// hairline and cheeks sit where the model's landmarks say, whatever the identity.
//
// Channels: linear RGB albedo (visible, what the colour camera sees) and the reflectance at the laser's
// 690 nm (what decides laser dropout: dark brows and hair, laser scanning on skin).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "facestation/processing/face_model.h"
#include "facestation/sim/person.h"

namespace facestation::sim {

struct AlbedoTexture {
    int size[2] = {1024, 512};      // texels per side of tile 0 and tile 1
    std::vector<float> texels[2];   // size x size x 4 (r, g, b, laser), row 0 at v = 1

    // Bilinear lookup; u selects the tile (u < 1: tile 0, else tile 1), v in [0, 1]. (r, g, b, laser).
    Eigen::Vector4f sample(double u, double v) const;
};

struct AlbedoOptions {
    int face_size = 1024;
    int head_size = 512;
};

// Paints the person's texture (deterministic in person.appearance.texture_seed). About 0.1-0.2 s.
// Throws Error(kInvalidArgument) for tile sizes outside 16..4096.
AlbedoTexture paint_albedo(const processing::FaceModel& model, const Person& person, const AlbedoOptions& options = {});

}  // namespace facestation::sim
