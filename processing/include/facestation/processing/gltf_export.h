// Export of an animatable face as glTF 2.0 binary (.glb), the format users take into Blender, three.js
// and game engines (glTF 2.0): the corresponded neutral mesh (positions, normals, triangles),
// optionally its texture (a PNG inside the file, per-vertex UVs), one named morph target per pose whose
// POSITION deltas are the pose's displacement matrix, and morph-weight animations for timelines; and
// optionally extra meshes beside it (eyeballs, an inner mouth) in plain-coloured pieces, with morph
// targets of the same names that the same animations drive.
//
// Conventions the file follows: target names in mesh.extras.targetNames (what Blender and three.js read);
// every POSITION accessor, deltas included, carries min/max; default weights mesh.weights are all 0;
// units are metres (glTF's), converted from the station's millimetres by GltfExportOptions; +y up and +z
// out of the face, as in the face model and glTF. tinygltf stays inside src/.
#pragma once

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/core/range_image.h"

namespace facestation::processing {

// One named pose as a displacement matrix: #V x 3 mm, row i = pose vertex i - neutral vertex i.
using NamedDisplacement = std::pair<std::string, Positions>;

// Keyframed morph weights, sampled linearly between keys by the player.
struct WeightTimeline {
    std::string name = "animation";
    Eigen::VectorXd times_s;  // #K key times in seconds, strictly increasing, >= 0
    Eigen::MatrixXd weights;  // #K x #poses, one column per pose in GltfFace::poses order (typically 0..1)
};

// A plain-coloured piece of an extra mesh: triangles into its part's vertices and one material colour.
struct GltfPiece {
    std::string material;                  // material name, unique within the file ("sclera_l", "teeth")
    Triangles F;                           // #F x 3 ids into GltfPart::V
    std::array<double, 3> colour{1, 1, 1};  // sRGB, 0..1 (linearised for glTF's baseColorFactor)
    double roughness = 0.8;
};

// An extra mesh beside the face (an eyeball, the inner mouth): its own node, one primitive per piece,
// and a morph target for every pose of the face (the same names, driven by the same animations), so it
// moves with the face.
struct GltfPart {
    std::string name;                      // node and mesh name, unique
    Positions V;                           // #V x 3 mm, the face's frame, at the face's neutral
    std::vector<GltfPiece> pieces;
    std::vector<Positions> poses;          // one #V x 3 displacement per GltfFace::poses entry, same order
};

struct GltfFace {
    // V: #V x 3 mm; F: #F x 3 (counter-clockwise seen from outside). uv (#V x 2, v up as in OBJ and
    // Scan::raw, flipped to glTF's v-down on export) is needed only with a texture; colours are ignored.
    Mesh neutral;
    std::optional<ColourImage> texture;  // RGB image the uv index into, embedded as PNG
    std::vector<NamedDisplacement> poses;  // one morph target each, names unique and non-empty
    std::vector<WeightTimeline> animations;
    std::vector<GltfPart> parts;           // extra meshes after the face (meshes[0] stays the face)
};

struct GltfExportOptions {
    double metres_per_unit = 0.001;  // input positions are mm
    std::string mesh_name = "face";
    // NORMAL deltas per target as well (from each pose's recomputed vertex normals). Off by default: a
    // conformant viewer guarantees only 8 morphed attributes, i.e. 8 POSITION-only targets but only 4
    // targets with normals (glTF 2.0), and the station has 6-7 poses.
    bool morph_normals = false;
};

// The .glb bytes of `face`. Throws Error(kInvalidArgument) naming the fault for: an empty mesh, a triangle
// index out of range, non-finite values, a pose or uv matrix whose row count is not #V, an empty or
// duplicate pose name, a texture without uv (or uv without texture is fine: they are still written), an
// empty or inconsistent texture image, a timeline whose weights are not #K x #poses or whose times are
// not strictly increasing and >= 0, a timeline with no poses to drive; a part with no vertices, no pieces,
// an index out of range, a duplicate name or a pose count that differs from the face's.
std::string encode_glb(const GltfFace& face, const GltfExportOptions& options = {});

// encode_glb() written atomically to `path` (core/atomic_file.h). Also throws Error(kIo) naming the path.
void write_glb(const std::filesystem::path& path, const GltfFace& face, const GltfExportOptions& options = {});

}  // namespace facestation::processing
