// The base face of the method (the paper): 48 named landmarks and 74 triangles over them,
// a disc with one hole (the mouth opening). Defined in processing/data/base_face.json, compiled in.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "facestation/core/mesh.h"

namespace facestation::processing {

struct BaseLandmark {
    std::string name;         // snake_case, sides are the subject's own ("eye_outer_corner_l")
    std::string mpeg4;        // MPEG-4 FDP feature point ("3.7"), empty where none exists
    std::string description;  // where an operator finds it
};

struct BaseFace {
    static constexpr int kLandmarkCount = 48;
    static constexpr int kTriangleCount = 74;

    std::vector<BaseLandmark> landmarks;  // 48, in vertex order of the base mesh
    Triangles triangles;                  // 74 x 3 landmark ids, counter-clockwise seen from the front
    std::vector<int> outer_loop;          // landmark ids of the outer contour, in order
    std::vector<int> mouth_loop;          // landmark ids of the mouth opening, in order

    // Landmark id by name, or nullopt.
    std::optional<int> index_of(const std::string& name) const;
};

// The compiled-in base face (parsed once; thread-safe).
const BaseFace& base_face();

}  // namespace facestation::processing
