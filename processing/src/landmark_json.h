// The envelope both landmark files share (3D sets and 2D photo sets): JSON text within a size limit,
// an object with a "landmarks" array. Header-only so the fuzz targets that build the readers alone need
// no further source file.
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>

#include "facestation/core/error.h"

namespace facestation::processing::detail {

inline nlohmann::json parse_landmark_json(const std::string& json_text, const std::string& source_name,
                                          std::size_t max_bytes) {
    if (json_text.size() > max_bytes)
        throw_error(ErrorCode::kInvalidArgument, source_name + ": " + std::to_string(json_text.size()) +
                                                     " bytes, more than a landmark file's limit of " +
                                                     std::to_string(max_bytes));
    nlohmann::json json;
    try {
        json = nlohmann::json::parse(json_text);
    } catch (const std::exception& e) {
        throw_error(ErrorCode::kCorrupt, source_name + ": not valid JSON (" + e.what() + ")");
    }
    if (!json.is_object() || !json.contains("landmarks") || !json["landmarks"].is_array())
        throw_error(ErrorCode::kInvalidArgument, source_name + ": expected an object with a \"landmarks\" array");
    return json;
}

}  // namespace facestation::processing::detail
