// The central catalogue's schema as a list of migrations (central_schema.cpp).
#pragma once

#include <span>

#include "facestation/fleet/central_catalogue.h"

namespace facestation::fleet::detail {

struct CentralStep {
    int version;
    const char* sql;
};

// Every step, in order; step i brings the schema to version i + 1.
std::span<const CentralStep> central_steps();

}  // namespace facestation::fleet::detail
