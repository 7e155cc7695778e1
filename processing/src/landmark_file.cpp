// Strict parsing of landmark files: every base landmark exactly once, finite positions, known units.
#include "facestation/processing/landmark_file.h"

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "facestation/core/error.h"
#include "facestation/core/file_read.h"
#include "facestation/processing/base_face.h"

namespace facestation::processing {

LandmarkPositions parse_landmarks(const std::string& json_text, const std::string& source_name) {
    nlohmann::json json;
    try {
        json = nlohmann::json::parse(json_text);
    } catch (const std::exception& e) {
        throw_error(ErrorCode::kCorrupt, source_name + ": not valid JSON (" + e.what() + ")");
    }
    if (!json.is_object() || !json.contains("landmarks") || !json["landmarks"].is_array())
        throw_error(ErrorCode::kInvalidArgument, source_name + ": expected an object with a \"landmarks\" array");
    double scale = 1.0;
    const std::string units = json.value("units", std::string("mm"));
    if (units == "mm") scale = 1.0;
    else if (units == "cm") scale = 10.0;
    else if (units == "m") scale = 1000.0;
    else throw_error(ErrorCode::kInvalidArgument, source_name + ": unknown units \"" + units + "\" (expected mm, cm or m)");

    const BaseFace& face = base_face();
    LandmarkPositions out(BaseFace::kLandmarkCount, 3);
    std::vector<char> seen(BaseFace::kLandmarkCount, 0);
    for (const auto& entry : json["landmarks"]) {
        if (!entry.is_object() || !entry.contains("name") || !entry["name"].is_string())
            throw_error(ErrorCode::kInvalidArgument, source_name + ": a landmark entry has no name");
        const std::string name = entry["name"].get<std::string>();
        const auto id = face.index_of(name);
        if (!id) throw_error(ErrorCode::kInvalidArgument, source_name + ": unknown landmark \"" + name + "\"");
        if (seen[static_cast<std::size_t>(*id)]) throw_error(ErrorCode::kInvalidArgument, source_name + ": landmark \"" + name + "\" appears twice");
        seen[static_cast<std::size_t>(*id)] = 1;
        const auto& pos = entry.value("position", nlohmann::json());
        if (!pos.is_array() || pos.size() != 3 || !pos[0].is_number() || !pos[1].is_number() || !pos[2].is_number())
            throw_error(ErrorCode::kInvalidArgument, source_name + ": landmark \"" + name + "\" needs a position [x, y, z]");
        for (int k = 0; k < 3; ++k) out(*id, k) = pos[static_cast<std::size_t>(k)].get<double>() * scale;
        if (!out.row(*id).allFinite()) throw_error(ErrorCode::kInvalidArgument, source_name + ": landmark \"" + name + "\" has a non-finite position");
    }
    for (int i = 0; i < BaseFace::kLandmarkCount; ++i)
        if (!seen[static_cast<std::size_t>(i)])
            throw_error(ErrorCode::kInvalidArgument, source_name + ": landmark \"" + face.landmarks[static_cast<std::size_t>(i)].name + "\" is missing");
    return out;
}

LandmarkPositions read_landmarks(const std::filesystem::path& path) {
    return parse_landmarks(read_whole_file(path, path.string() + ": no such landmark file"), path.string());
}

std::string format_landmarks(const LandmarkPositions& positions) {
    const BaseFace& face = base_face();
    nlohmann::json json;
    json["units"] = "mm";
    json["landmarks"] = nlohmann::json::array();
    for (int i = 0; i < BaseFace::kLandmarkCount; ++i)
        json["landmarks"].push_back({{"name", face.landmarks[static_cast<std::size_t>(i)].name},
                                     {"position", {positions(i, 0), positions(i, 1), positions(i, 2)}}});
    return json.dump(1) + "\n";
}

}  // namespace facestation::processing
