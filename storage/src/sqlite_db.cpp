// SQLite connection, statement cache, transactions and error translation (see sqlite_db.h).
#include "facestation/storage/sqlite_db.h"

#include "facestation/core/error.h"

namespace facestation::storage::detail {

void throw_sqlite(int rc, sqlite3* db, const std::string& context) {
    const std::string detail = db ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
    const std::string message = context + ": " + detail;
    switch (rc & 0xff) {
        case SQLITE_BUSY:
        case SQLITE_LOCKED: throw_error(ErrorCode::kBusy, message + " (catalogue locked by another writer)");
        case SQLITE_FULL: throw_error(ErrorCode::kIo, "disk full: " + message);
        case SQLITE_IOERR:
        case SQLITE_CANTOPEN:
        case SQLITE_READONLY:
        case SQLITE_PERM: throw_error(ErrorCode::kIo, message);
        case SQLITE_CORRUPT:
        case SQLITE_NOTADB: throw_error(ErrorCode::kCorrupt, message);
        case SQLITE_CONSTRAINT: throw_error(ErrorCode::kInvalidArgument, message);
        default: throw_error(ErrorCode::kInternal, message);
    }
}

Statement::Statement(Database& db, sqlite3_stmt* stmt, const char* sql) : db_(db), stmt_(stmt), sql_(sql) {}

Statement::~Statement() {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
}

Statement& Statement::bind(int i, std::int64_t v) {
    if (const int rc = sqlite3_bind_int64(stmt_, i, v); rc != SQLITE_OK) db_.fail(rc, "bind");
    return *this;
}
Statement& Statement::bind(int i, double v) {
    if (const int rc = sqlite3_bind_double(stmt_, i, v); rc != SQLITE_OK) db_.fail(rc, "bind");
    return *this;
}
Statement& Statement::bind(int i, std::string_view text) {
    if (const int rc = sqlite3_bind_text64(stmt_, i, text.data(), text.size(), SQLITE_TRANSIENT, SQLITE_UTF8);
        rc != SQLITE_OK)
        db_.fail(rc, "bind");
    return *this;
}
Statement& Statement::bind_blob(int i, std::string_view bytes) {
    // SQLITE_STATIC: the caller's bytes outlive the step (we step before returning).
    if (const int rc = sqlite3_bind_blob64(stmt_, i, bytes.data(), bytes.size(), SQLITE_STATIC); rc != SQLITE_OK)
        db_.fail(rc, "bind");
    return *this;
}
Statement& Statement::bind_null(int i) {
    if (const int rc = sqlite3_bind_null(stmt_, i); rc != SQLITE_OK) db_.fail(rc, "bind");
    return *this;
}

bool Statement::step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    // The statement text names the table; it is the most useful context we have here.
    std::string what(sql_);
    if (what.size() > 60) what = what.substr(0, 60) + "...";
    db_.fail(rc, "\"" + what + "\"");
}

void Statement::run() {
    while (step()) {
    }
}

bool Statement::is_null(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }
std::int64_t Statement::int64(int col) const { return sqlite3_column_int64(stmt_, col); }
double Statement::real(int col) const { return sqlite3_column_double(stmt_, col); }
std::string Statement::text(int col) const {
    const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, col));
    return p ? std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(stmt_, col))) : std::string();
}
std::optional<std::string> Statement::optional_text(int col) const {
    if (is_null(col)) return std::nullopt;
    return text(col);
}
std::optional<std::int64_t> Statement::optional_int64(int col) const {
    if (is_null(col)) return std::nullopt;
    return int64(col);
}
std::string_view Statement::blob(int col) const {
    const void* p = sqlite3_column_blob(stmt_, col);
    const int n = sqlite3_column_bytes(stmt_, col);
    return p ? std::string_view(static_cast<const char*>(p), static_cast<std::size_t>(n)) : std::string_view();
}

Database::Database(const std::filesystem::path& path, bool create, bool read_only, const char* vfs) : path_(path) {
    int flags = read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE;
    if (create && !read_only) flags |= SQLITE_OPEN_CREATE;
    // NOMUTEX: a connection is used by one thread at a time (catalogue.h), so SQLite's own mutex
    // would only cost time.
    flags |= SQLITE_OPEN_NOMUTEX;
    const int rc = sqlite3_open_v2(path.c_str(), &db_, flags, vfs);
    if (rc != SQLITE_OK) {
        const std::string msg =
            "cannot open catalogue " + path.string() + ": " + (db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc));
        sqlite3_close_v2(db_);
        db_ = nullptr;
        throw_error(ErrorCode::kIo, msg);
    }
    sqlite3_extended_result_codes(db_, 1);
}

Database::~Database() {
    for (auto& [sql, stmt] : cache_) sqlite3_finalize(stmt);
    for (auto& [sql, stmt] : built_) sqlite3_finalize(stmt);
    sqlite3_close_v2(db_);
}

void Database::exec(const char* sql) {
    const int rc = sqlite3_exec(db_, sql, nullptr, nullptr, nullptr);
    if (rc == SQLITE_OK) return;
    const std::string text(sql);
    std::string context;
    if (text == "COMMIT")
        context = "cannot commit";
    else if (text.rfind("BEGIN", 0) == 0)
        context = "cannot begin a transaction";
    else
        context = "\"" + (text.size() > 60 ? text.substr(0, 60) + "..." : text) + "\"";
    fail(rc, context);
}

Statement Database::prepare(const char* sql) {
    auto it = cache_.find(sql);
    if (it == cache_.end()) {
        sqlite3_stmt* stmt = nullptr;
        const int rc = sqlite3_prepare_v3(db_, sql, -1, SQLITE_PREPARE_PERSISTENT, &stmt, nullptr);
        if (rc != SQLITE_OK) fail(rc, std::string("prepare \"") + sql + "\"");
        it = cache_.emplace(sql, stmt).first;
    }
    return Statement(*this, it->second, sql);
}

Statement Database::prepare(const std::string& sql) {
    auto it = built_.find(sql);
    if (it == built_.end()) {
        sqlite3_stmt* stmt = nullptr;
        const int rc = sqlite3_prepare_v3(db_, sql.c_str(), -1, SQLITE_PREPARE_PERSISTENT, &stmt, nullptr);
        if (rc != SQLITE_OK) fail(rc, "prepare \"" + sql + "\"");
        it = built_.emplace(sql, stmt).first;
    }
    return Statement(*this, it->second, it->first.c_str());
}

std::int64_t Database::query_int(const char* sql) {
    auto st = prepare(sql);
    return st.step() ? st.int64(0) : 0;
}

Transaction::Transaction(Database& db, Kind kind, int& depth) : db_(db), depth_(depth) {
    if (depth_ == 0) {
        db_.exec(kind == Kind::kWrite ? "BEGIN IMMEDIATE" : "BEGIN DEFERRED");
        outer_ = true;
    }
    ++depth_;
}

Transaction::~Transaction() {
    --depth_;
    if (outer_ && !done_) sqlite3_exec(db_.handle(), "ROLLBACK", nullptr, nullptr, nullptr);
}

void Transaction::commit() {
    if (outer_) db_.exec("COMMIT");
    done_ = true;
}

}  // namespace facestation::storage::detail
