// Strict parsing of 2D landmark files (landmarks_2d.h), in the manner of landmark_file.cpp and within
// the same size limit.
#include "facestation/processing/landmarks_2d.h"

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "facestation/core/error.h"
#include "facestation/core/file_read.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/landmark_file.h"
#include "landmark_json.h"

namespace facestation::processing {

int Landmarks2D::visible_count() const {
    int n = 0;
    for (char v : visible) n += v ? 1 : 0;
    return n;
}

Landmarks2D parse_landmarks_2d(const std::string& json_text, const std::string& source_name) {
    const nlohmann::json json = detail::parse_landmark_json(json_text, source_name, kMaxLandmarkFileBytes);
    const auto image = json.value("image", nlohmann::json());
    if (!image.is_object() || !image.value("width", nlohmann::json()).is_number_integer() ||
        !image.value("height", nlohmann::json()).is_number_integer())
        throw_error(ErrorCode::kInvalidArgument, source_name + ": needs \"image\": {\"width\": W, \"height\": H}");
    Landmarks2D out;
    out.image_width = image["width"].get<int>();
    out.image_height = image["height"].get<int>();
    if (out.image_width <= 0 || out.image_height <= 0)
        throw_error(ErrorCode::kInvalidArgument, source_name + ": image size must be positive");
    out.source = json.value("source", std::string("manual"));
    if (out.source != "manual" && out.source != "auto" && out.source != "simulated")
        throw_error(ErrorCode::kInvalidArgument, source_name + ": unknown source \"" + out.source + "\" (manual, auto or simulated)");
    const BaseFace& face = base_face();
    std::vector<char> seen(BaseFace::kLandmarkCount, 0);
    for (const auto& entry : json["landmarks"]) {
        const std::size_t i = detail::landmark_entry_index(entry, face, seen, source_name);
        const std::string name = entry["name"].get<std::string>();
        const auto id = static_cast<Eigen::Index>(i);
        const bool visible = entry.value("visible", true);
        out.visible[i] = visible ? 1 : 0;
        out.contour[i] = entry.value("contour", false) ? 1 : 0;
        if (!visible) continue;
        if (!entry.value("x", nlohmann::json()).is_number() || !entry.value("y", nlohmann::json()).is_number())
            throw_error(ErrorCode::kInvalidArgument, source_name + ": landmark \"" + name + "\" needs numbers x and y");
        const double x = entry["x"].get<double>(), y = entry["y"].get<double>();
        if (!std::isfinite(x) || !std::isfinite(y))
            throw_error(ErrorCode::kInvalidArgument, source_name + ": landmark \"" + name + "\" has a non-finite position");
        if (x < -0.5 || y < -0.5 || x > out.image_width - 0.5 || y > out.image_height - 0.5)
            throw_error(ErrorCode::kInvalidArgument, source_name + ": landmark \"" + name + "\" at (" + std::to_string(x) + ", " +
                                                         std::to_string(y) + ") is outside the " + std::to_string(out.image_width) +
                                                         " x " + std::to_string(out.image_height) + " image");
        out.points(id, 0) = x;
        out.points(id, 1) = y;
    }
    return out;
}

Landmarks2D read_landmarks_2d(const std::filesystem::path& path) {
    return parse_landmarks_2d(read_whole_file(path, path.string() + ": no such 2D landmark file"), path.string());
}

std::string format_landmarks_2d(const Landmarks2D& landmarks) {
    const BaseFace& face = base_face();
    nlohmann::json json;
    json["image"] = {{"width", landmarks.image_width}, {"height", landmarks.image_height}};
    json["source"] = landmarks.source;
    json["landmarks"] = nlohmann::json::array();
    for (int i = 0; i < BaseFace::kLandmarkCount; ++i) {
        const auto k = static_cast<std::size_t>(i);
        if (!landmarks.visible[k]) continue;
        nlohmann::json e{{"name", face.landmarks[k].name}, {"x", landmarks.points(i, 0)}, {"y", landmarks.points(i, 1)}, {"visible", true}};
        if (landmarks.contour[k]) e["contour"] = true;
        json["landmarks"].push_back(std::move(e));
    }
    return json.dump(1) + "\n";
}

}  // namespace facestation::processing
