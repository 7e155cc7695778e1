// Reading a capture's files by role (capture_files.h).
#include "facestation/storage/capture_files.h"

#include <string>

#include "facestation/core/error.h"
#include "facestation/core/image_io.h"
#include "facestation/core/range_image_io.h"

namespace facestation::storage {

const RawFileRef& capture_file(const Capture& capture, FileRole role) {
    const std::string_view name = file_role_name(role);
    for (const auto& f : capture.files)
        if (f.role == name) return f;
    throw_error(ErrorCode::kNotFound, "capture " + std::to_string(capture.id.value) + " has no " + std::string(name) + " file");
}

bool has_capture_file(const Capture& capture, FileRole role) {
    const std::string_view name = file_role_name(role);
    for (const auto& f : capture.files)
        if (f.role == name) return true;
    return false;
}

RangeImage read_capture_range_image(const Catalogue& catalogue, const Capture& capture) {
    return decode_range_image(catalogue.records().read_raw_file(capture_file(capture, FileRole::kRange)), "capture " + std::to_string(capture.id.value));
}

ColourImage read_capture_colour_image(const Catalogue& catalogue, const Capture& capture) {
    return decode_png(catalogue.records().read_raw_file(capture_file(capture, FileRole::kColour)), "capture " + std::to_string(capture.id.value));
}

}  // namespace facestation::storage
