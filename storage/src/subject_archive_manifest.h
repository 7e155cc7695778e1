// What import_subject and the archive reader both check on a parsed manifest (subject_archive.h).
#pragma once

#include <nlohmann/json.hpp>

namespace facestation::storage {

// Throws Error(kCorrupt) when `manifest` is no subject export, Error(kUnsupported) when it is a newer
// format than this build reads; nlohmann's exceptions for a "version" of the wrong type.
void check_manifest_format(const nlohmann::json& manifest);

}  // namespace facestation::storage
