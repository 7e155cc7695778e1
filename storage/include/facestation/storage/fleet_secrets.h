// The fleet's secrets files applied to the process environment, on the caller's thread. sync_once()
// applies them itself on whichever thread runs it; a program that runs it on a background thread calls
// this first, on its main thread before that thread starts, so that the background's later setenv()s
// find every key present and change nothing while other threads read the environment (setenv and
// getenv are not safe against each other).
//
// The same rules as fleet_sync.cpp's own (which this should replace there): KEY=VALUE lines, only
// FACESTATION_S3_ACCESS_KEY, FACESTATION_S3_SECRET_KEY, PGPASSFILE and PGPASSWORD, the environment
// winning, no value ever printed.
#pragma once

#include "facestation/storage/fleet_sync.h"

namespace facestation::storage {

// Throws Error(kNotFound) naming a secrets file that cannot be read.
void apply_fleet_secrets(const FleetConfig& config);

}  // namespace facestation::storage
