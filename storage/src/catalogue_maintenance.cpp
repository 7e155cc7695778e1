// The catalogue's operations beyond reads and writes: integrity check, online backup, garbage
// collection of the file store, and erasure of a subject: the Maintenance facade (catalogue_maintenance.h).
#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "catalogue_impl.h"
#include "facestation/core/atomic_file.h"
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

// What an erasure still has to do, kept beside the database (not in it: the fleet's centre mirrors its
// tables) from the rows' transaction until the end: the files to remove from the store, and whether the
// database and its WAL may still hold pages of the erased rows. A rerun of the erasure (finish_erasure)
// or gc finishes it.
struct PendingErasure {
    std::vector<std::string> files;
    bool vacuum = false;
};
fs::path pending_erasure_path(const fs::path& data_dir) { return data_dir / ".erasure-pending.json"; }

std::optional<PendingErasure> read_pending_erasure(const fs::path& data_dir) {
    std::ifstream in(pending_erasure_path(data_dir));
    if (!in) return std::nullopt;
    PendingErasure p;
    const auto j = nlohmann::json::parse(in, nullptr, false);
    // A torn or damaged file still says an erasure was under way: vacuum, and let gc find the files.
    p.vacuum = true;
    if (j.is_object() && j.contains("files") && j["files"].is_array())
        for (const auto& f : j["files"])
            if (f.is_string()) p.files.push_back(f.get<std::string>());
    return p;
}

void write_pending_erasure(const fs::path& data_dir, const PendingErasure& p) {
    write_file_atomically(pending_erasure_path(data_dir), nlohmann::json{{"files", p.files}, {"vacuum", p.vacuum}}.dump() + "\n");
}

// What erasure does last: the WAL checkpointed into the file and emptied, the file rebuilt without
// free pages (VACUUM goes through the WAL), the WAL emptied again; then the pending mark goes.
void finish_erasure_vacuum(detail::Database& db, const fs::path& data_dir, int timeout_ms) {
    if (!read_pending_erasure(data_dir)) {
        checkpoint_truncate(db, timeout_ms);  // a crash under an older build: empty the WAL anyway
        return;
    }
    checkpoint_truncate(db, timeout_ms);
    db.exec("VACUUM");
    checkpoint_truncate(db, timeout_ms);
    std::error_code ec;
    fs::remove(pending_erasure_path(data_dir), ec);
}

}  // namespace

namespace {

// Captures the audit log says exist (added minus erased) but the rows do not: rows lost while their
// audit entries survived (a damaged table). Empty when the two agree.
std::optional<std::string> audit_capture_shortfall(detail::Database& db, int schema_version) {
    if (schema_version < 2) return std::nullopt;
    const auto added = db.query_int("SELECT count(*) FROM audit_log WHERE action = 'capture.add'");
    const auto erased = db.query_int(
        "SELECT coalesce(sum(CAST(json_extract(detail, '$.captures') AS INTEGER)), 0) FROM audit_log WHERE action = 'subject.erase'");
    const auto present = db.query_int("SELECT count(*) FROM captures");
    if (present >= added - erased) return std::nullopt;
    return "the audit log records " + std::to_string(added) + " captures added and " + std::to_string(erased) + " erased, but " +
           std::to_string(present) + " are in the catalogue: " + std::to_string(added - erased - present) + " captures are missing";
}

std::vector<std::string> missing_expected(detail::Database& db, const std::vector<ExpectedCapture>& expected) {
    std::vector<std::string> out;
    for (const auto& e : expected) {
        auto st = db.prepare("SELECT 1 FROM captures WHERE id = ?");
        st.bind(1, e.id.value);
        if (!st.step()) out.push_back("capture " + std::to_string(e.id.value) + " acknowledged in " + e.source + " is missing from the catalogue");
    }
    return out;
}

}  // namespace

CheckReport Maintenance::check(bool verify_files, const std::vector<ExpectedCapture>& expected) const {
    CheckReport report;
    auto& db = *impl_->db;
    auto tx = impl_->read();
    if (auto shortfall = audit_capture_shortfall(db, impl_->schema_version)) report.errors.push_back(*shortfall);
    for (auto& m : missing_expected(db, expected)) report.errors.push_back(std::move(m));
    if (impl_->schema_version >= 3) {
        // Scanned subjects only: reconstructed and artificial ones never have a session.
        auto st = db.prepare(
            "SELECT id FROM subjects s WHERE NOT EXISTS (SELECT 1 FROM consents c WHERE c.subject_id = s.id) "
            "AND NOT EXISTS (SELECT 1 FROM sessions x WHERE x.subject_id = s.id) AND s.kind = 'scanned' ORDER BY id");
        while (st.step()) report.stranded_subjects.emplace_back(st.int64(0));
    }
    {
        auto st = db.prepare("SELECT id FROM sessions WHERE state = 'open' ORDER BY id");
        while (st.step()) report.open_sessions.emplace_back(st.int64(0));
    }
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
    // write_file_atomically's temporaries (".<name>.tmp<...>") that a crash left in the data folder.
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(impl_->data_dir, ec)) {
        const std::string name = entry.path().filename().string();
        if (entry.is_regular_file(ec) && name.size() > 1 && name[0] == '.' && name.find(".tmp") != std::string::npos)
            report.temporary_files.push_back(entry.path().string());
    }
    std::sort(report.temporary_files.begin(), report.temporary_files.end());
    return report;
}

void Maintenance::backup(const fs::path& destination) const {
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

namespace {

constexpr std::int64_t kDayMs = 24LL * 3600 * 1000;

// Deletes quarantine folders (gc-<ms>) older than kQuarantineDays. Returns how many.
std::int64_t purge_quarantine(const fs::path& root, TimeMs now) {
    std::int64_t purged = 0;
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(root, ec)) {
        const std::string name = entry.path().filename().string();
        if (name.rfind("gc-", 0) != 0) continue;
        const std::string digits = name.substr(3);
        if (digits.empty() || digits.size() > 18 || digits.find_first_not_of("0123456789") != std::string::npos) continue;
        if (now - std::stoll(digits) < kQuarantineDays * kDayMs) continue;
        std::error_code rm;
        fs::remove_all(entry.path(), rm);
        if (!rm) ++purged;
    }
    return purged;
}

}  // namespace

GarbageReport Maintenance::collect_garbage(const GarbageOptions& options) {
    impl_->require_writable();
    GarbageReport report;
    auto& db = *impl_->db;
    // A damaged database takes live files for orphans: refuse before anything is touched.
    {
        auto tx = impl_->read();
        auto st = db.prepare("PRAGMA quick_check");
        while (st.step())
            if (st.text(0) != "ok") throw_error(ErrorCode::kCorrupt, "gc refused: the database fails its integrity check (" + st.text(0) + "); nothing removed");
        if (auto shortfall = audit_capture_shortfall(db, impl_->schema_version))
            throw_error(ErrorCode::kCorrupt, "gc refused: " + *shortfall + "; their files may be the only copy, nothing removed");
        const auto missing = missing_expected(db, options.expected_captures);
        if (!missing.empty())
            throw_error(ErrorCode::kCorrupt, "gc refused: " + missing.front() + (missing.size() > 1 ? " (and " + std::to_string(missing.size() - 1) + " more)" : "") +
                                                 "; its files may be the only copy, nothing removed");
        tx.commit();
    }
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
    // The files of an unfinished erasure are deleted, never kept in the quarantine.
    std::set<std::string> erased;
    const auto pending = read_pending_erasure(impl_->data_dir);
    if (pending) erased.insert(pending->files.begin(), pending->files.end());
    const TimeMs now = now_ms();
    const fs::path quarantine_root = impl_->data_dir / "quarantine";
    const fs::path quarantine = quarantine_root / ("gc-" + std::to_string(now));
    auto move_to_quarantine = [&](const fs::path& from, const std::string& name) {
        std::error_code e;
        fs::create_directories(quarantine, e);
        if (e) throw_error(ErrorCode::kIo, "gc: cannot create " + quarantine.string() + ": " + e.message());
        fs::rename(from, quarantine / name, e);
        if (e) throw_error(ErrorCode::kIo, "gc: cannot move " + from.string() + " to " + quarantine.string() + ": " + e.message());
        report.quarantine = quarantine;
    };
    std::error_code ec;
    for (const auto& name : impl_->files.list()) {
        if (referenced.count(name)) continue;
        report.bytes_removed += static_cast<std::int64_t>(fs::file_size(impl_->files.path_of(name), ec));
        if (erased.count(name)) impl_->files.remove(name);
        else move_to_quarantine(impl_->files.path_of(name), name);
        ++report.files_removed;
    }
    std::size_t stray = 0;
    for (const auto& p : impl_->files.stray_files()) {
        report.bytes_removed += static_cast<std::int64_t>(fs::file_size(p, ec));
        move_to_quarantine(p, "stray-" + std::to_string(stray++) + "-" + p.filename().string());
        ++report.files_removed;
    }
    if (pending && !pending->files.empty()) write_pending_erasure(impl_->data_dir, {{}, true});
    report.quarantine_purged = purge_quarantine(quarantine_root, now);
    if (report.files_removed || report.rows_removed)
        impl_->audit("catalogue.gc", "catalogue", 0,
                     nlohmann::json{{"files", report.files_removed}, {"rows", report.rows_removed}}.dump());
    tx.commit();
    // An erasure interrupted by a crash or a reader leaves old page images in the WAL and the file;
    // finish it (best effort: a reader in a long transaction just postpones this to the next gc or
    // erasure).
    try {
        finish_erasure_vacuum(db, impl_->data_dir, 0);
    } catch (const Error&) {
    }
    return report;
}

ErasureReport Maintenance::erase_subject(SubjectId subject_id) {
    impl_->require_writable();
    if (impl_->depth != 0) throw_error(ErrorCode::kInvalidArgument, "erase_subject cannot run inside write_batch");
    auto& db = *impl_->db;
    ErasureReport report;
    std::vector<std::string> candidate_files;
    {
        auto tx = impl_->write();
        impl_->registry.subject(subject_id);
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
        // What is left to do, written before the commit: a crash or a busy checkpoint below is finished
        // by a rerun (finish_erasure) or by gc, which deletes these files rather than keep them.
        PendingErasure pending;
        pending.vacuum = true;
        for (const auto& sha : candidate_files) {
            auto st = db.prepare("SELECT 1 FROM raw_files WHERE sha256 = ?");
            st.bind(1, sha);
            if (!st.step()) pending.files.push_back(sha);
        }
        write_pending_erasure(impl_->data_dir, pending);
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
    report.files = remove_erased_files(candidate_files);
    finish_erasure_checkpoint(subject_id.value);
    return report;
}

std::int64_t Maintenance::remove_erased_files(const std::vector<std::string>& candidates) {
    auto& db = *impl_->db;
    std::int64_t removed = 0;
    auto tx = impl_->write();
    for (const auto& sha : candidates) {
        auto st = db.prepare("SELECT 1 FROM raw_files WHERE sha256 = ?");
        st.bind(1, sha);
        if (st.step()) continue;  // the same bytes belong to another subject's capture too
        impl_->files.remove(sha);
        ++removed;
    }
    tx.commit();
    write_pending_erasure(impl_->data_dir, {{}, true});
    return removed;
}

void Maintenance::finish_erasure_checkpoint(std::int64_t subject_id) {
    // secure_delete zeroed the freed cells; the WAL still holds the pages as they were before the
    // delete, and the file keeps them until a checkpoint. Readers that started before the delete
    // hold the checkpoint back: it is waited for (busy_timeout_ms), and if they stay, the error says
    // how to finish, which a rerun of the erasure or gc does.
    try {
        finish_erasure_vacuum(*impl_->db, impl_->data_dir, impl_->options.busy_timeout_ms);
    } catch (const Error& e) {
        if (e.code() != ErrorCode::kBusy) throw;
        throw_error(ErrorCode::kBusy, (subject_id > 0 ? "subject " + std::to_string(subject_id) + " is erased from the catalogue and the file store, but " : std::string()) +
                                          "other connections keep reading " + impl_->db->path().string() +
                                          ", so old pages stay in it until they close: close them and run the erasure again (or "
                                          "`facestation catalogue gc`) to finish");
    }
}

bool Maintenance::finish_erasure() {
    impl_->require_writable();
    const auto pending = read_pending_erasure(impl_->data_dir);
    if (!pending) return false;
    remove_erased_files(pending->files);
    finish_erasure_checkpoint(0);
    return true;
}

}  // namespace facestation::storage
