// The state behind a Catalogue handle and its facades, shared by the .cpp files that implement them
// (catalogue.cpp: opening, and the registry, records, job queue and audit log; catalogue_maintenance.cpp:
// check, backup, garbage collection, erasure).
#pragma once

#include <memory>
#include <string>

#include "facestation/storage/catalogue.h"
#include "fault_vfs.h"
#include "facestation/storage/sqlite_db.h"

namespace facestation::storage {

namespace detail {

struct CatalogueImpl {
    std::filesystem::path data_dir;
    CatalogueOptions options;
    std::unique_ptr<detail::FaultVfs> vfs;  // declared before db: outlives the connection using it
    std::unique_ptr<detail::Database> db;
    FileStore files;
    int depth = 0;  // nesting of Transactions on db (write_batch joins)
    int schema_version = 0;

    // The facades, each working on this state (declared last: they only hold a pointer to it).
    SubjectRegistry registry{*this};
    CaptureRecords records{*this};
    JobQueue job_queue{*this};
    AuditLog audit_log{*this};
    Maintenance maintenance{*this};

    CatalogueImpl(const std::filesystem::path& dir, const CatalogueOptions& opts);
    CatalogueImpl(const CatalogueImpl&) = delete;
    CatalogueImpl& operator=(const CatalogueImpl&) = delete;

    detail::Transaction write() { return detail::Transaction(*db, detail::Transaction::Kind::kWrite, depth); }
    detail::Transaction read() { return detail::Transaction(*db, detail::Transaction::Kind::kRead, depth); }
    // One audit row in the current transaction. detail_json must hold ids and counts only.
    void audit(const char* action, const char* target_kind, std::int64_t target_id,
               const std::string& detail_json = "{}");
    void require_writable() const;
};

std::filesystem::path database_path(const std::filesystem::path& data_dir);
std::filesystem::path file_store_path(const std::filesystem::path& data_dir);
}  // namespace detail

}  // namespace facestation::storage
