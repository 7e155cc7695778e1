// The content-addressed file store (see file_store.h). Written with POSIX calls rather than
// core's write_file_atomically so that each step (create, write, fsync, rename, folder fsync) can
// fail under fault injection, and so that ENOSPC is reported as "disk full".
#include "facestation/storage/file_store.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <random>

#include "facestation/core/error.h"
#include "facestation/storage/sha256.h"

namespace facestation::storage {

namespace fs = std::filesystem;

namespace {

const char* step_name(FileStoreStep step) {
    switch (step) {
        case FileStoreStep::kCreate: return "create";
        case FileStoreStep::kWrite: return "write";
        case FileStoreStep::kSync: return "fsync";
        case FileStoreStep::kRename: return "rename";
        case FileStoreStep::kSyncDir: return "fsync of the folder";
        case FileStoreStep::kRemove: return "remove";
    }
    return "?";
}

[[noreturn]] void fail(const fs::path& path, FileStoreStep step, int err) {
    const std::string message =
        "file store: cannot " + std::string(step_name(step)) + " " + path.string() + ": " + std::strerror(err);
    if (err == ENOSPC || err == EDQUOT) throw_error(ErrorCode::kIo, "disk full: " + message);
    throw_error(ErrorCode::kIo, message);
}

void check_name(std::string_view sha256) {
    if (!is_sha256_hex(sha256))
        throw_error(ErrorCode::kInvalidArgument, "file store: \"" + std::string(sha256) + "\" is not a SHA-256");
}

void sync_dir(const fs::path& dir) {
    const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) fail(dir, FileStoreStep::kSyncDir, errno);
    const int rc = ::fsync(fd);
    const int err = errno;
    ::close(fd);
    if (rc != 0) fail(dir, FileStoreStep::kSyncDir, err);
}

bool read_all(const fs::path& path, std::string& out, int& err) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        err = errno;
        return false;
    }
    struct stat st {};
    if (::fstat(fd, &st) == 0) out.reserve(static_cast<std::size_t>(st.st_size));
    char buf[1 << 16];
    for (;;) {
        const ssize_t n = ::read(fd, buf, sizeof buf);
        if (n < 0) {
            if (errno == EINTR) continue;
            err = errno;
            ::close(fd);
            return false;
        }
        if (n == 0) break;
        out.append(buf, static_cast<std::size_t>(n));
    }
    ::close(fd);
    return true;
}

}  // namespace

FileStore::FileStore(fs::path root, FileStoreOptions options) : root_(std::move(root)), options_(std::move(options)) {}

fs::path FileStore::path_of(std::string_view sha256) const {
    check_name(sha256);
    return root_ / std::string(sha256.substr(0, 2)) / std::string(sha256);
}

std::string FileStore::put(std::string_view bytes) const {
    const std::string name = sha256_hex(bytes);
    const fs::path target = path_of(name);
    // Content addressing: a file under this name is these bytes (verify() checks it), so there is
    // nothing to write. A damaged copy is rewritten rather than trusted.
    const fs::path dir = target.parent_path();
    if (fs::exists(target) && verify(name)) {
        // A writer that crashed between its rename and its folder fsync leaves a file that is
        // visible but not yet durable; sync the folder before the caller relies on it.
        sync_dir(dir);
        return name;
    }
    std::error_code ec;
    const bool root_created = fs::create_directories(root_, ec);
    if (ec) fail(root_, FileStoreStep::kCreate, ec.value());
    const bool dir_created = fs::create_directories(dir, ec);
    if (ec) fail(dir, FileStoreStep::kCreate, ec.value());
    // New folders are durable only once their parents' entries are.
    if (root_created && root_.has_parent_path()) sync_dir(root_.parent_path());
    if (dir_created) sync_dir(root_);

    auto inject = [&](FileStoreStep step, const fs::path& p) {
        if (!options_.fault) return 0;
        return options_.fault(step, p);
    };
    static std::atomic<unsigned> counter{0};
    std::random_device rd;
    const fs::path tmp = dir / (".tmp-" + name.substr(0, 16) + "-" + std::to_string(::getpid()) + "-" +
                                std::to_string(counter++) + "-" + std::to_string(rd() % 100000));
    int fd = -1;
    auto cleanup = [&] {
        if (fd >= 0) ::close(fd);
        ::unlink(tmp.c_str());
    };
    if (int err = inject(FileStoreStep::kCreate, tmp)) fail(tmp, FileStoreStep::kCreate, err);
    fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0444);
    if (fd < 0) fail(tmp, FileStoreStep::kCreate, errno);
    std::size_t done = 0;
    while (done < bytes.size()) {
        if (int err = inject(FileStoreStep::kWrite, tmp)) {
            cleanup();
            fail(target, FileStoreStep::kWrite, err);
        }
        const ssize_t n = ::write(fd, bytes.data() + done, std::min<std::size_t>(bytes.size() - done, 1 << 20));
        if (n < 0) {
            if (errno == EINTR) continue;
            const int err = errno;
            cleanup();
            fail(target, FileStoreStep::kWrite, err);
        }
        done += static_cast<std::size_t>(n);
    }
    int err = inject(FileStoreStep::kSync, tmp);
    if (err == 0 && ::fsync(fd) != 0) err = errno;
    if (err) {
        cleanup();
        fail(target, FileStoreStep::kSync, err);
    }
    ::close(fd);
    fd = -1;
    err = inject(FileStoreStep::kRename, target);
    if (err == 0 && ::rename(tmp.c_str(), target.c_str()) != 0) err = errno;
    if (err) {
        cleanup();
        fail(target, FileStoreStep::kRename, err);
    }
    // The rename is durable only once the folder entry is; the caller acknowledges after this.
    if (int e = inject(FileStoreStep::kSyncDir, dir)) fail(dir, FileStoreStep::kSyncDir, e);
    sync_dir(dir);
    return name;
}

std::string FileStore::get(std::string_view sha256) const {
    const fs::path path = path_of(sha256);
    std::string bytes;
    int err = 0;
    if (!read_all(path, bytes, err)) {
        if (err == ENOENT) throw_error(ErrorCode::kNotFound, "file store: no file " + std::string(sha256));
        throw_error(ErrorCode::kIo, "file store: cannot read " + path.string() + ": " + std::strerror(err));
    }
    if (sha256_hex(bytes) != sha256)
        throw_error(ErrorCode::kCorrupt, "file store: " + path.string() + " does not match its SHA-256");
    return bytes;
}

bool FileStore::contains(std::string_view sha256) const { return fs::exists(path_of(sha256)); }

bool FileStore::verify(std::string_view sha256) const {
    std::string bytes;
    int err = 0;
    return read_all(path_of(sha256), bytes, err) && sha256_hex(bytes) == sha256;
}

void FileStore::remove(std::string_view sha256) const {
    const fs::path path = path_of(sha256);
    int err = options_.fault ? options_.fault(FileStoreStep::kRemove, path) : 0;
    if (err == 0 && ::unlink(path.c_str()) != 0 && errno != ENOENT) err = errno;
    if (err) fail(path, FileStoreStep::kRemove, err);
}

std::vector<std::string> FileStore::list() const {
    std::vector<std::string> out;
    std::error_code ec;
    if (!fs::exists(root_, ec)) return out;
    for (const auto& dir : fs::directory_iterator(root_)) {
        if (!dir.is_directory()) continue;
        for (const auto& f : fs::directory_iterator(dir.path())) {
            const std::string name = f.path().filename().string();
            if (f.is_regular_file() && is_sha256_hex(name) && name.substr(0, 2) == dir.path().filename().string())
                out.push_back(name);
        }
    }
    std::sort(out.begin(), out.end());
    return out;
}

std::vector<fs::path> FileStore::stray_files() const {
    std::vector<fs::path> out;
    std::error_code ec;
    if (!fs::exists(root_, ec)) return out;
    for (const auto& entry : fs::recursive_directory_iterator(root_)) {
        if (entry.is_directory()) continue;
        const std::string name = entry.path().filename().string();
        const bool content = is_sha256_hex(name) && entry.path().parent_path().parent_path() == root_ &&
                             entry.path().parent_path().filename().string() == name.substr(0, 2);
        if (!content) out.push_back(entry.path());
    }
    std::sort(out.begin(), out.end());
    return out;
}

}  // namespace facestation::storage
