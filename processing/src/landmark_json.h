// The envelope both landmark files share (3D sets and 2D photo sets): JSON text within a size limit,
// an object with a "landmarks" array. Header-only so the fuzz targets that build the readers alone need
// no further source file.
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "facestation/core/error.h"
#include "facestation/processing/base_face.h"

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

// The base-face landmark an entry of the "landmarks" array names, marked in `seen` (one char per
// landmark). Throws kInvalidArgument for an entry without a name, an unknown name or a repeated one.
inline std::size_t landmark_entry_index(const nlohmann::json& entry, const BaseFace& face, std::vector<char>& seen,
                                        const std::string& source_name) {
    if (!entry.is_object() || !entry.contains("name") || !entry["name"].is_string())
        throw_error(ErrorCode::kInvalidArgument, source_name + ": a landmark entry has no name");
    const std::string name = entry["name"].get<std::string>();
    const auto id = face.index_of(name);
    if (!id) throw_error(ErrorCode::kInvalidArgument, source_name + ": unknown landmark \"" + name + "\"");
    const auto i = static_cast<std::size_t>(*id);
    if (seen[i]) throw_error(ErrorCode::kInvalidArgument, source_name + ": landmark \"" + name + "\" appears twice");
    seen[i] = 1;
    return i;
}

}  // namespace facestation::processing::detail
