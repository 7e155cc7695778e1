// The catalogue's operations beyond reads and writes: integrity check, online backup, garbage
// collection of the file store, and erasure of a subject (see catalogue.h and README.md).
#include <chrono>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "catalogue_impl.h"
#include "facestation/core/error.h"
#include "facestation/storage/catalogue.h"

namespace facestation::storage {

namespace fs = std::filesystem;

namespace {

// Checks one blob column of a table: header, version and checksum via its decoder.
template <typename Decode>
void check_blobs(detail::Database& db, const char* sql, const char* what, Decode decode, CheckReport& report) {
    auto st = db.prepare(sql);
    while (st.step()) {
        const std::string name = std::string(what) + " " + std::to_string(st.int64(0));
        try {
            decode(st.blob(1), name);
            ++report.blobs_verified;
        } catch (const Error& e) {
            report.errors.push_back(e.what());
        }
    }
}

// Waits for other connections to let a TRUNCATE checkpoint complete, up to timeout.
void checkpoint_truncate(detail::Database& db, int timeout_ms) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    for (;;) {
        int log = 0, done = 0;
        const int rc = sqlite3_wal_checkpoint_v2(db.handle(), "main", SQLITE_CHECKPOINT_TRUNCATE, &log, &done);
        if (rc == SQLITE_OK) return;
        if ((rc & 0xff) != SQLITE_BUSY && (rc & 0xff) != SQLITE_LOCKED) db.fail(rc, "checkpoint");
        if (std::chrono::steady_clock::now() > deadline)
            throw_error(ErrorCode::kBusy, "checkpoint of " + db.path().string() +
                                              " could not complete: other connections keep reading; close them and "
                                              "run the erasure again");
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
}

}  // namespace

CheckReport Catalogue::check(bool verify_files) const {
    CheckReport report;
    auto& db = *impl_->db;
    auto tx = impl_->read();
    {
        auto st = db.prepare("PRAGMA integrity_check");
        while (st.step()) {
            const std::string line = st.text(0);
            if (line != "ok") report.errors.push_back("integrity_check: " + line);
        }
    }
    {
        auto st = db.prepare("PRAGMA foreign_key_check");
        while (st.step())
            report.errors.push_back("foreign_key_check: row " + std::to_string(st.int64(1)) + " of " + st.text(0) +
                                    " refers to a missing row of " + st.text(2));
    }
    if (verify_files) {
        check_blobs(
            db, "SELECT id, blob FROM displacements", "displacement matrix",
            [](std::string_view b, const std::string& n) { decode_displacements(b, n); }, report);
        check_blobs(
            db, "SELECT id, vertices FROM meshes", "mesh",
            [](std::string_view b, const std::string& n) {
                Mesh m;
                decode_vertices(b, n, m);
            },
            report);
        check_blobs(
            db, "SELECT id, blob FROM mesh_topologies", "mesh topology",
            [](std::string_view b, const std::string& n) { decode_topology(b, n); }, report);
    }
    std::set<std::string> referenced;
    {
        auto st = db.prepare("SELECT sha256, size FROM raw_files");
        while (st.step()) {
            const std::string sha = st.text(0);
            referenced.insert(sha);
            const fs::path path = impl_->files.path_of(sha);
            std::error_code ec;
            const auto size = fs::file_size(path, ec);
            if (ec) {
                report.errors.push_back("raw file " + sha + " is missing from the file store");
                continue;
            }
            if (static_cast<std::int64_t>(size) != st.int64(1)) {
                report.errors.push_back("raw file " + sha + " has " + std::to_string(size) + " bytes, catalogue says " +
                                        std::to_string(st.int64(1)));
                continue;
            }
            if (verify_files) {
                if (!impl_->files.verify(sha))
                    report.errors.push_back("raw file " + sha + " does not match its SHA-256");
                else
                    ++report.files_verified;
            }
        }
    }
    tx.commit();
    for (const auto& name : impl_->files.list())
        if (!referenced.count(name)) report.orphan_files.push_back(name);
    for (const auto& p : impl_->files.stray_files()) report.stray_files.push_back(p.string());
    return report;
}

void Catalogue::backup(const fs::path& destination) const {
    std::error_code ec;
    if (fs::exists(destination, ec))
        throw_error(ErrorCode::kInvalidArgument, "backup: " + destination.string() + " already exists");
    const fs::path tmp = destination.string() + ".partial";
    fs::remove(tmp, ec);
    {
        detail::Database out(tmp, true, false);
        sqlite3_backup* b = sqlite3_backup_init(out.handle(), "main", impl_->db->handle(), "main");
        if (!b) out.fail(sqlite3_errcode(out.handle()), "backup to " + destination.string());
        // One step over all pages inside a read transaction we open first: backup_step takes no
        // busy handler of its own, while BEGIN + a read does wait out a writer's WAL restart. In
        // WAL mode the snapshot does not block the station's writer, and the copy is one state.
        int rc = SQLITE_OK;
        {
            auto tx = impl_->read();
            impl_->db->query_int("SELECT count(*) FROM sqlite_master");
            for (int attempt = 0; attempt < 500; ++attempt) {
                rc = sqlite3_backup_step(b, -1);
                if ((rc & 0xff) != SQLITE_BUSY && (rc & 0xff) != SQLITE_LOCKED) break;
                std::this_thread::sleep_for(std::chrono::milliseconds(10));
            }
            sqlite3_backup_finish(b);
            tx.commit();
        }
        if (rc != SQLITE_DONE) {
            const std::string msg = sqlite3_errstr(rc);
            fs::remove(tmp, ec);
            detail::throw_sqlite(rc, nullptr, "backup to " + destination.string() + ": " + msg);
        }
        if (out.query_int("PRAGMA user_version") != impl_->schema_version)
            throw_error(ErrorCode::kInternal, "backup: copy has a different schema version");
        auto st = out.prepare("PRAGMA quick_check");
        if (!st.step() || st.text(0) != "ok") throw_error(ErrorCode::kCorrupt, "backup: the copy fails quick_check");
    }
    fs::rename(tmp, destination, ec);
    if (ec) throw_error(ErrorCode::kIo, "backup: cannot rename to " + destination.string() + ": " + ec.message());
}

GarbageReport Catalogue::collect_garbage() {
    impl_->require_writable();
    GarbageReport report;
    auto& db = *impl_->db;
    {
        auto tx = impl_->write();
        db.exec("DELETE FROM raw_files WHERE sha256 NOT IN (SELECT sha256 FROM capture_files)");
        report.rows_removed += db.changes();
        db.exec("DELETE FROM mesh_topologies WHERE id NOT IN (SELECT topology_id FROM meshes)");
        report.rows_removed += db.changes();
        tx.commit();
    }
    // Under the write lock, so no writer can store (or deduplicate against) a file being removed.
    auto tx = impl_->write();
    std::set<std::string> referenced;
    {
        auto st = db.prepare("SELECT sha256 FROM raw_files");
        while (st.step()) referenced.insert(st.text(0));
    }
    std::error_code ec;
    for (const auto& name : impl_->files.list()) {
        if (referenced.count(name)) continue;
        report.bytes_removed += static_cast<std::int64_t>(fs::file_size(impl_->files.path_of(name), ec));
        impl_->files.remove(name);
        ++report.files_removed;
    }
    for (const auto& p : impl_->files.stray_files()) {
        report.bytes_removed += static_cast<std::int64_t>(fs::file_size(p, ec));
        fs::remove(p, ec);
        ++report.files_removed;
    }
    if (report.files_removed || report.rows_removed)
        impl_->audit("catalogue.gc", "catalogue", 0,
                     nlohmann::json{{"files", report.files_removed}, {"rows", report.rows_removed}}.dump());
    tx.commit();
    // An erasure interrupted by a crash leaves old page images in the WAL; empty it (best effort:
    // a reader in a long transaction just postpones this to the next gc or erasure).
    try {
        checkpoint_truncate(db, 0);
    } catch (const Error&) {
    }
    return report;
}

ErasureReport Catalogue::erase_subject(SubjectId subject_id) {
    impl_->require_writable();
    if (impl_->depth != 0) throw_error(ErrorCode::kInvalidArgument, "erase_subject cannot run inside write_batch");
    auto& db = *impl_->db;
    ErasureReport report;
    std::vector<std::string> candidate_files;
    {
        auto tx = impl_->write();
        subject(subject_id);
        {
            auto st = db.prepare(
                "SELECT DISTINCT cf.sha256 FROM capture_files cf JOIN captures c ON c.id = cf.capture_id "
                "JOIN sessions s ON s.id = c.session_id WHERE s.subject_id = ?");
            st.bind(1, subject_id.value);
            while (st.step()) candidate_files.push_back(st.text(0));
        }
        {
            auto st = db.prepare(
                "SELECT count(*) FROM captures c JOIN sessions s ON s.id = c.session_id WHERE s.subject_id = ?");
            st.bind(1, subject_id.value);
            st.step();
            report.captures = st.int64(0);
        }
        {
            auto st = db.prepare("SELECT count(*) FROM displacements WHERE subject_id = ?");
            st.bind(1, subject_id.value);
            st.step();
            report.displacements = st.int64(0);
        }
        // Models trained on the subject still encode them: flag them for retraining.
        db.prepare(
              "UPDATE models SET stale = 1 WHERE id IN (SELECT model_id FROM model_training_set WHERE subject_id = ?)")
            .bind(1, subject_id.value)
            .run();
        report.models_marked_stale = db.changes();
        // ON DELETE CASCADE takes consents, sessions, captures, their file links, landmarks, meshes,
        // displacement matrices, jobs and training-set memberships.
        db.prepare("DELETE FROM subjects WHERE id = ?").bind(1, subject_id.value).run();
        db.exec("DELETE FROM raw_files WHERE sha256 NOT IN (SELECT sha256 FROM capture_files)");
        db.exec("DELETE FROM mesh_topologies WHERE id NOT IN (SELECT topology_id FROM meshes)");
        impl_->audit("subject.erase", "subject", subject_id.value,
                     nlohmann::json{{"captures", report.captures},
                                    {"files", candidate_files.size()},
                                    {"displacements", report.displacements},
                                    {"models_marked_stale", report.models_marked_stale}}
                         .dump());
        tx.commit();
    }
    // The rows are gone; now the files, under the write lock so that no writer deduplicates against
    // a file being removed. A crash here leaves orphans that check reports and collect_garbage removes.
    {
        auto tx = impl_->write();
        for (const auto& sha : candidate_files) {
            auto st = db.prepare("SELECT 1 FROM raw_files WHERE sha256 = ?");
            st.bind(1, sha);
            if (st.step()) continue;  // the same bytes belong to another subject's capture too
            impl_->files.remove(sha);
            ++report.files;
        }
        tx.commit();
    }
    // secure_delete zeroed the freed cells; the WAL still holds the pages as they were before the
    // delete. Checkpoint and truncate it, rebuild the file without free pages, and truncate again
    // (VACUUM itself goes through the WAL).
    checkpoint_truncate(db, impl_->options.busy_timeout_ms);
    db.exec("VACUUM");
    checkpoint_truncate(db, impl_->options.busy_timeout_ms);
    return report;
}

}  // namespace facestation::storage
