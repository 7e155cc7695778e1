// Raw-file role names (file_role.h).
#include "facestation/core/file_role.h"

#include <array>

namespace facestation {

std::string_view file_role_name(FileRole role) {
    switch (role) {
        case FileRole::kRange: return "range";
        case FileRole::kColour: return "colour";
        case FileRole::kPhoto: return "photo";
        case FileRole::kLandmarks2D: return "landmarks_2d";
    }
    return "unknown";
}

std::optional<FileRole> parse_file_role(std::string_view name) {
    for (const FileRole r : {FileRole::kRange, FileRole::kColour, FileRole::kPhoto, FileRole::kLandmarks2D})
        if (file_role_name(r) == name) return r;
    return std::nullopt;
}

}  // namespace facestation
