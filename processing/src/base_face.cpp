// Parses the compiled-in base face definition (processing/data/base_face.json).
#include "facestation/processing/base_face.h"

#include <nlohmann/json.hpp>

#include "base_face_data.h"
#include "facestation/core/error.h"

namespace facestation::processing {

std::optional<int> BaseFace::index_of(const std::string& name) const {
    for (std::size_t i = 0; i < landmarks.size(); ++i)
        if (landmarks[i].name == name) return static_cast<int>(i);
    return std::nullopt;
}

namespace {
BaseFace parse_base_face() {
    const auto json = nlohmann::json::parse(detail::kBaseFaceJson);
    BaseFace face;
    for (const auto& lm : json.at("landmarks"))
        face.landmarks.push_back({lm.at("name").get<std::string>(), lm.at("mpeg4").get<std::string>(),
                                  lm.at("description").get<std::string>()});
    const auto& tris = json.at("triangles");
    face.triangles.resize(static_cast<Eigen::Index>(tris.size()), 3);
    for (std::size_t f = 0; f < tris.size(); ++f)
        for (int k = 0; k < 3; ++k) face.triangles(static_cast<Eigen::Index>(f), k) = tris[f][static_cast<std::size_t>(k)].get<int>();
    // The definition lists the outer contour first (0-13) and the mouth opening next (14-21);
    // the loops are recovered from the triangles so the data file cannot disagree with them.
    const auto loops = boundary_loops(face.triangles);
    if (face.landmarks.size() != BaseFace::kLandmarkCount || face.triangles.rows() != BaseFace::kTriangleCount ||
        loops.size() != 2)
        throw_error(ErrorCode::kInternal, "base_face.json does not describe 48 landmarks, 74 triangles and two loops");
    face.outer_loop = loops[0];
    face.mouth_loop = loops[1];
    return face;
}
}  // namespace

const BaseFace& base_face() {
    static const BaseFace face = parse_base_face();
    return face;
}

}  // namespace facestation::processing
