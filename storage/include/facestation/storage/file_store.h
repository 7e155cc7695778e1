// The content-addressed file store for raw scans and images under the station's data directory:
// a file's name is the SHA-256 of its bytes (<root>/<first two hex digits>/<all 64 digits>), so a
// stored file is immutable, deduplicated, and verifiable on every read. Writes are atomic (temporary
// file, fsync, rename, fsync of the folder): a crash leaves either the whole file or a stray
// temporary that garbage collection removes, never a partial file under a content name.
//
// Thread safety: all methods may be called concurrently from several threads and processes; the
// store holds no state besides its root path.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace facestation::storage {

// The steps of a write or removal, named for fault injection.
enum class FileStoreStep { kCreate, kWrite, kSync, kRename, kSyncDir, kRemove };

struct FileStoreOptions {
    // Fault injection for tests (google/leveldb's ErrorEnv): called before each step; a non-zero
    // return is treated as that step failing with this errno (ENOSPC, EIO, ...). Empty: no faults.
    std::function<int(FileStoreStep step, const std::filesystem::path& path)> fault;
};

class FileStore {
public:
    explicit FileStore(std::filesystem::path root, FileStoreOptions options = {});

    const std::filesystem::path& root() const { return root_; }

    // Stores `bytes` and returns their SHA-256 (hex). Storing bytes already present is a no-op.
    // Throws Error(kIo) naming the file and the step; "disk full" when the step failed with ENOSPC
    // or EDQUOT. On failure nothing is left under the content name.
    std::string put(std::string_view bytes) const;

    // The bytes of a stored file, verified against its name. Throws Error(kNotFound) when absent,
    // Error(kCorrupt) when the content no longer matches its hash, Error(kIo) on read failure.
    std::string get(std::string_view sha256) const;

    bool contains(std::string_view sha256) const;
    // True when the file is present and its content matches its hash.
    bool verify(std::string_view sha256) const;
    // Removes a stored file (absent is fine). Throws Error(kIo).
    void remove(std::string_view sha256) const;

    // Every content name present, sorted.
    std::vector<std::string> list() const;
    // Files that are not content files: temporaries left by a crash, or anything foreign.
    std::vector<std::filesystem::path> stray_files() const;

    std::filesystem::path path_of(std::string_view sha256) const;

private:
    std::filesystem::path root_;
    FileStoreOptions options_;
};

}  // namespace facestation::storage
