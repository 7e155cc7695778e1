// The catalogue's schema as a list of migrations, one per PRAGMA user_version step (README.md).
#pragma once

#include "facestation/storage/sqlite_db.h"

namespace facestation::storage::detail {

// Brings the database from its user_version up to `target` (each step in its own transaction, so
// a crash during an upgrade leaves the last complete version). Throws Error(kUnsupported) when the
// database is newer than this build.
void migrate(Database& db, int target, const std::string& actor);

}  // namespace facestation::storage::detail
