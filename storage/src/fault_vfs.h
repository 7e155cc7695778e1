// A SQLite VFS shim for fault injection (google/leveldb's ErrorEnv, for the database): it forwards
// every call to the default VFS, but asks a hook before each write, sync and truncate of the
// database, its WAL and journals, and fails that step as the hook says (ENOSPC -> SQLITE_FULL,
// anything else -> SQLITE_IOERR_*). Used only when CatalogueOptions::database_fault is set.
#pragma once

#include <sqlite3.h>

#include <memory>
#include <string>

#include "facestation/storage/catalogue.h"

namespace facestation::storage::detail {

class FaultVfs {
public:
    // Registers a uniquely named VFS (not the default) that consults `hook`.
    explicit FaultVfs(DatabaseFaultHook hook);
    ~FaultVfs();  // unregisters; every connection using it must be closed first
    FaultVfs(const FaultVfs&) = delete;
    FaultVfs& operator=(const FaultVfs&) = delete;

    const char* name() const { return name_.c_str(); }

    struct State;

private:
    std::string name_;
    std::unique_ptr<State> state_;
};

}  // namespace facestation::storage::detail
