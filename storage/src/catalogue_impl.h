// The state behind a Catalogue handle, shared by the .cpp files that implement it (catalogue.cpp:
// the repository API; catalogue_maintenance.cpp: check, backup, garbage collection, erasure).
#pragma once

#include <memory>
#include <string>

#include "facestation/storage/catalogue.h"
#include "fault_vfs.h"
#include "facestation/storage/sqlite_db.h"

namespace facestation::storage {

struct Catalogue::Impl {
    std::filesystem::path data_dir;
    CatalogueOptions options;
    std::unique_ptr<detail::FaultVfs> vfs;  // declared before db: outlives the connection using it
    std::unique_ptr<detail::Database> db;
    FileStore files;
    int depth = 0;  // nesting of Transactions on db (write_batch joins)
    int schema_version = 0;

    Impl(const std::filesystem::path& dir, const CatalogueOptions& opts);

    detail::Transaction write() { return detail::Transaction(*db, detail::Transaction::Kind::kWrite, depth); }
    detail::Transaction read() { return detail::Transaction(*db, detail::Transaction::Kind::kRead, depth); }
    // One audit row in the current transaction. detail_json must hold ids and counts only.
    void audit(const char* action, const char* target_kind, std::int64_t target_id,
               const std::string& detail_json = "{}");
    void require_writable() const;
};

namespace detail {
std::filesystem::path database_path(const std::filesystem::path& data_dir);
std::filesystem::path file_store_path(const std::filesystem::path& data_dir);
}  // namespace detail

}  // namespace facestation::storage
