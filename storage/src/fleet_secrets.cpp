// apply_fleet_secrets() (fleet_secrets.h).
#include "facestation/storage/fleet_secrets.h"

#include <cstdlib>
#include <fstream>
#include <set>

#include "facestation/core/error.h"

namespace facestation::storage {

void apply_fleet_secrets(const FleetConfig& config) {
    static const std::set<std::string> kKeys = {"FACESTATION_S3_ACCESS_KEY", "FACESTATION_S3_SECRET_KEY", "PGPASSFILE",
                                                "PGPASSWORD"};
    for (const auto& path : config.secrets) {
        std::ifstream in(path);
        if (!in) throw_error(ErrorCode::kNotFound, "cannot read the secrets file " + path);
        std::string line;
        while (std::getline(in, line)) {
            const auto eq = line.find('=');
            if (eq == std::string::npos || line.empty() || line[0] == '#') continue;
            const auto key = line.substr(0, eq);
            if (kKeys.count(key)) setenv(key.c_str(), line.substr(eq + 1).c_str(), 0);
        }
    }
}

}  // namespace facestation::storage
