// The default data directory (see data_dir.h).
#include "facestation/storage/data_dir.h"

#include <cstdlib>

#include "facestation/core/error.h"

namespace facestation::storage {

std::filesystem::path default_data_dir() {
    if (const char* p = std::getenv("FACESTATION_DATA"); p && *p) return p;
    if (const char* p = std::getenv("XDG_DATA_HOME"); p && *p) return std::filesystem::path(p) / "facestation";
    if (const char* p = std::getenv("HOME"); p && *p) return std::filesystem::path(p) / ".local/share/facestation";
    throw_error(ErrorCode::kInvalidArgument, "no data directory: set FACESTATION_DATA or pass --data");
}

}  // namespace facestation::storage
