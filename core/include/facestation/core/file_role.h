// What a capture's raw file is for: the role under which the catalogue stores it. One vocabulary for
// the station that writes captures, the jobs and exports that read them, and archives that carry them.
#pragma once

#include <optional>
#include <string_view>

namespace facestation {

enum class FileRole {
    kRange,        // the organised range image (.fsr)
    kColour,       // the colour image registered to the range grid (PNG)
    kPhoto,        // a photograph a face was reconstructed from (PNG)
    kLandmarks2D,  // 2D landmarks on that photograph (JSON)
};

// "range", "colour", "photo", "landmarks_2d": the names stored in the catalogue.
std::string_view file_role_name(FileRole role);
std::optional<FileRole> parse_file_role(std::string_view name);

}  // namespace facestation
