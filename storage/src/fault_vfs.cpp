// The fault-injecting VFS shim (see fault_vfs.h): each shim file is our header followed, in the
// same allocation, by the real file of the default VFS.
#include "fault_vfs.h"

#include <atomic>
#include <cerrno>
#include <cstring>

namespace facestation::storage::detail {

struct FaultVfs::State {
    DatabaseFaultHook hook;
    sqlite3_vfs vfs{};
    sqlite3_vfs* real = nullptr;
    sqlite3_io_methods methods{};
};

namespace {

struct ShimFile {
    sqlite3_file base;  // must be first: SQLite sees a sqlite3_file*
    FaultVfs::State* state;
    const char* name;
    sqlite3_file* real() { return reinterpret_cast<sqlite3_file*>(this + 1); }
};

ShimFile* shim(sqlite3_file* f) { return reinterpret_cast<ShimFile*>(f); }

int inject(ShimFile* f, DatabaseStep step, int io_error) {
    if (!f->state->hook) return SQLITE_OK;
    const int err = f->state->hook(step, f->name ? f->name : "");
    if (err == 0) return SQLITE_OK;
    return (err == ENOSPC || err == EDQUOT) ? SQLITE_FULL : io_error;
}

int x_close(sqlite3_file* f) {
    sqlite3_file* r = shim(f)->real();
    return r->pMethods ? r->pMethods->xClose(r) : SQLITE_OK;
}
int x_read(sqlite3_file* f, void* p, int n, sqlite3_int64 off) {
    auto* r = shim(f)->real();
    return r->pMethods->xRead(r, p, n, off);
}
int x_write(sqlite3_file* f, const void* p, int n, sqlite3_int64 off) {
    if (int rc = inject(shim(f), DatabaseStep::kWrite, SQLITE_IOERR_WRITE)) return rc;
    auto* r = shim(f)->real();
    return r->pMethods->xWrite(r, p, n, off);
}
int x_truncate(sqlite3_file* f, sqlite3_int64 size) {
    if (int rc = inject(shim(f), DatabaseStep::kTruncate, SQLITE_IOERR_TRUNCATE)) return rc;
    auto* r = shim(f)->real();
    return r->pMethods->xTruncate(r, size);
}
int x_sync(sqlite3_file* f, int flags) {
    if (int rc = inject(shim(f), DatabaseStep::kSync, SQLITE_IOERR_FSYNC)) return rc;
    auto* r = shim(f)->real();
    return r->pMethods->xSync(r, flags);
}
int x_file_size(sqlite3_file* f, sqlite3_int64* size) {
    auto* r = shim(f)->real();
    return r->pMethods->xFileSize(r, size);
}
int x_lock(sqlite3_file* f, int l) {
    auto* r = shim(f)->real();
    return r->pMethods->xLock(r, l);
}
int x_unlock(sqlite3_file* f, int l) {
    auto* r = shim(f)->real();
    return r->pMethods->xUnlock(r, l);
}
int x_check_reserved_lock(sqlite3_file* f, int* out) {
    auto* r = shim(f)->real();
    return r->pMethods->xCheckReservedLock(r, out);
}
int x_file_control(sqlite3_file* f, int op, void* arg) {
    auto* r = shim(f)->real();
    return r->pMethods->xFileControl(r, op, arg);
}
int x_sector_size(sqlite3_file* f) {
    auto* r = shim(f)->real();
    return r->pMethods->xSectorSize(r);
}
int x_device_characteristics(sqlite3_file* f) {
    auto* r = shim(f)->real();
    return r->pMethods->xDeviceCharacteristics(r);
}
int x_shm_map(sqlite3_file* f, int page, int size, int extend, void volatile** p) {
    auto* r = shim(f)->real();
    return r->pMethods->xShmMap(r, page, size, extend, p);
}
int x_shm_lock(sqlite3_file* f, int offset, int n, int flags) {
    auto* r = shim(f)->real();
    return r->pMethods->xShmLock(r, offset, n, flags);
}
void x_shm_barrier(sqlite3_file* f) {
    auto* r = shim(f)->real();
    r->pMethods->xShmBarrier(r);
}
int x_shm_unmap(sqlite3_file* f, int del) {
    auto* r = shim(f)->real();
    return r->pMethods->xShmUnmap(r, del);
}
int x_fetch(sqlite3_file* f, sqlite3_int64 off, int n, void** p) {
    auto* r = shim(f)->real();
    return r->pMethods->xFetch(r, off, n, p);
}
int x_unfetch(sqlite3_file* f, sqlite3_int64 off, void* p) {
    auto* r = shim(f)->real();
    return r->pMethods->xUnfetch(r, off, p);
}

int x_open(sqlite3_vfs* vfs, const char* name, sqlite3_file* file, int flags, int* out_flags) {
    auto* state = static_cast<FaultVfs::State*>(vfs->pAppData);
    auto* f = shim(file);
    f->state = state;
    f->name = name;
    const int rc = state->real->xOpen(state->real, name, f->real(), flags, out_flags);
    // A shim without methods tells SQLite the open failed and nothing must be closed.
    f->base.pMethods = f->real()->pMethods ? &state->methods : nullptr;
    return rc;
}

int x_delete(sqlite3_vfs* vfs, const char* name, int sync_dir) {
    auto* real = static_cast<FaultVfs::State*>(vfs->pAppData)->real;
    return real->xDelete(real, name, sync_dir);
}
int x_access(sqlite3_vfs* vfs, const char* name, int flags, int* out) {
    auto* real = static_cast<FaultVfs::State*>(vfs->pAppData)->real;
    return real->xAccess(real, name, flags, out);
}
int x_full_pathname(sqlite3_vfs* vfs, const char* name, int n, char* out) {
    auto* real = static_cast<FaultVfs::State*>(vfs->pAppData)->real;
    return real->xFullPathname(real, name, n, out);
}
int x_randomness(sqlite3_vfs* vfs, int n, char* out) {
    auto* real = static_cast<FaultVfs::State*>(vfs->pAppData)->real;
    return real->xRandomness(real, n, out);
}
int x_sleep(sqlite3_vfs* vfs, int us) {
    auto* real = static_cast<FaultVfs::State*>(vfs->pAppData)->real;
    return real->xSleep(real, us);
}
int x_current_time(sqlite3_vfs* vfs, double* out) {
    auto* real = static_cast<FaultVfs::State*>(vfs->pAppData)->real;
    return real->xCurrentTime(real, out);
}
int x_get_last_error(sqlite3_vfs* vfs, int n, char* out) {
    auto* real = static_cast<FaultVfs::State*>(vfs->pAppData)->real;
    return real->xGetLastError ? real->xGetLastError(real, n, out) : 0;
}
int x_current_time_int64(sqlite3_vfs* vfs, sqlite3_int64* out) {
    auto* real = static_cast<FaultVfs::State*>(vfs->pAppData)->real;
    return real->xCurrentTimeInt64(real, out);
}

}  // namespace

FaultVfs::FaultVfs(DatabaseFaultHook hook) : state_(std::make_unique<State>()) {
    static std::atomic<int> counter{0};
    name_ = "facestation-fault-" + std::to_string(counter++);
    state_->hook = std::move(hook);
    state_->real = sqlite3_vfs_find(nullptr);
    auto& m = state_->methods;
    m.iVersion = 3;
    m.xClose = x_close;
    m.xRead = x_read;
    m.xWrite = x_write;
    m.xTruncate = x_truncate;
    m.xSync = x_sync;
    m.xFileSize = x_file_size;
    m.xLock = x_lock;
    m.xUnlock = x_unlock;
    m.xCheckReservedLock = x_check_reserved_lock;
    m.xFileControl = x_file_control;
    m.xSectorSize = x_sector_size;
    m.xDeviceCharacteristics = x_device_characteristics;
    m.xShmMap = x_shm_map;
    m.xShmLock = x_shm_lock;
    m.xShmBarrier = x_shm_barrier;
    m.xShmUnmap = x_shm_unmap;
    m.xFetch = x_fetch;
    m.xUnfetch = x_unfetch;
    auto& v = state_->vfs;
    v.iVersion = 2;
    v.szOsFile = static_cast<int>(sizeof(ShimFile)) + state_->real->szOsFile;
    v.mxPathname = state_->real->mxPathname;
    v.zName = name_.c_str();
    v.pAppData = state_.get();
    v.xOpen = x_open;
    v.xDelete = x_delete;
    v.xAccess = x_access;
    v.xFullPathname = x_full_pathname;
    v.xDlOpen = nullptr;
    v.xDlError = nullptr;
    v.xDlSym = nullptr;
    v.xDlClose = nullptr;
    v.xRandomness = x_randomness;
    v.xSleep = x_sleep;
    v.xCurrentTime = x_current_time;
    v.xGetLastError = x_get_last_error;
    v.xCurrentTimeInt64 = x_current_time_int64;
    sqlite3_vfs_register(&v, 0);
}

FaultVfs::~FaultVfs() { sqlite3_vfs_unregister(&state_->vfs); }

}  // namespace facestation::storage::detail
