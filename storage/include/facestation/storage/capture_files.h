// A capture's raw files by role, read from the file store and decoded: what processing jobs, exports
// and the web server read of a capture. Decoding uses core's formats only; the bytes are verified
// against their SHA-256 by Catalogue::read_raw_file.
#pragma once

#include "facestation/core/file_role.h"
#include "facestation/core/range_image.h"
#include "facestation/storage/catalogue.h"

namespace facestation::storage {

// The capture's file of `role`. Throws Error(kNotFound) "capture N has no ROLE file".
const RawFileRef& capture_file(const Capture& capture, FileRole role);
bool has_capture_file(const Capture& capture, FileRole role);

// The range image and the registered colour image of a capture. Throws what capture_file and
// Catalogue::read_raw_file throw, and Error(kCorrupt) for bytes that do not decode.
RangeImage read_capture_range_image(const Catalogue& catalogue, const Capture& capture);
ColourImage read_capture_colour_image(const Catalogue& catalogue, const Capture& capture);

}  // namespace facestation::storage
