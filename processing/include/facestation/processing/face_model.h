// The ICT Face Model Light (ICT-VGL/ICT-FaceKit, MIT licence) as the station uses it: the neutral
// head, 100 identity modes and 53 expression shapes as contiguous Eigen deltas, in millimetres.
//
//   face = neutral + sum_i a_i (identity_i - neutral) + sum_j b_j (expression_j - neutral)
//
// The model's own units are centimetres; everything here is converted to millimetres on load. Frame:
// +y up, +z out of the face, +x towards the subject's left. The data is never copied into this
// repository: locate_face_model_dir() finds it through FACESTATION_FACEKIT, then ../shared/ict-facekit,
// then the per-user cache that scripts/setup fills.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "facestation/core/mesh.h"

namespace facestation::processing {

// Inclusive-exclusive vertex and polygon ranges of the model's parts (model README).
struct IndexRange {
    int begin = 0;
    int end = 0;  // one past the last
    int size() const { return end - begin; }
};

struct FaceModel {
    static constexpr int kVertexCount = 26719;
    static constexpr IndexRange kFaceVertices{0, 9409};         // full face area
    static constexpr IndexRange kNarrowFaceVertices{0, 6706};   // narrow face area
    static constexpr IndexRange kHeadNeckVertices{9409, 11248};
    static constexpr IndexRange kFacePolygons{0, 9230};

    Positions neutral;                    // #V x 3, mm, model frame
    Triangles triangles;                  // every polygon fan-triangulated, in polygon order
    std::vector<int> triangle_polygon;    // source polygon of each triangle
    TexCoords uv;                         // #UV x 2 texture coordinates (face in u in [0, 1])
    Triangles triangle_uv;                // #F x 3 uv ids per triangle corner
    Eigen::MatrixXf identity_deltas;      // (3 #V) x 100, mm; row 3v+k is coordinate k of vertex v
    Eigen::MatrixXf expression_deltas;    // (3 #V) x 53, mm, same layout
    std::vector<std::string> expression_names;  // 53 ARKit-style names, column order
    std::vector<int> multipie68;          // Multi-PIE 68 landmark vertex ids

    int identity_count() const { return static_cast<int>(identity_deltas.cols()); }
    int expression_count() const { return static_cast<int>(expression_deltas.cols()); }

    // Column of an expression shape by name, or nullopt.
    std::optional<int> expression_index(const std::string& name) const;

    // Positions of vertices [range.begin, range.end) for the given weights (identity: up to 100 entries,
    // expression: up to 53; shorter vectors mean zeros). Returns range.size() x 3, mm.
    // Throws Error(kInvalidArgument) when a weight vector is longer than the model's modes.
    Positions evaluate(const Eigen::VectorXd& identity_weights, const Eigen::VectorXd& expression_weights,
                       IndexRange range = {0, kVertexCount}) const;

    // Triangles of the polygons in `polygons`, re-indexed so vertex ids are relative to `vertices`.
    // Every such triangle must use only vertices in that range (true for the face and head ranges).
    Triangles triangles_of(IndexRange polygons, IndexRange vertices) const;
};

// Finds the model folder (the one holding FaceXModel/), or throws Error(kNotFound) with a message that
// says how to get it.
std::filesystem::path locate_face_model_dir();

// Loads the model from `dir` (the folder holding FaceXModel/). Parsing the ~160 OBJ files takes seconds,
// so a binary cache keyed by the source files' names, sizes and times is kept in `cache_dir` (default:
// $FACESTATION_CACHE, else $XDG_CACHE_HOME/facestation, else ~/.cache/facestation) and loads in well
// under half a second. Throws Error(kNotFound/kCorrupt) naming the file at fault.
FaceModel load_face_model(const std::filesystem::path& dir,
                          const std::optional<std::filesystem::path>& cache_dir = std::nullopt);

// locate_face_model_dir() + load_face_model(), loaded once per process (thread-safe).
const FaceModel& default_face_model();

}  // namespace facestation::processing
