// A thin RAII layer over one SQLite connection: prepared statements cached per SQL text, explicit
// transactions, and translation of SQLite result codes into facestation::Error (STYLE.md section 5).
// The one SQLite wrapper of the tree: the catalogue uses it, and so does the fleet's sync (fleet/),
// which reads the catalogue's tables generically on the catalogue's own connection
// (Catalogue::database()), so a locked catalogue is kBusy there too. Nothing else includes it.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>

namespace facestation::storage::detail {

// Throws the Error for a SQLite result code: busy/locked -> kBusy, full -> kIo "disk full",
// ioerr -> kIo, corrupt/notadb -> kCorrupt, constraint -> kInvalidArgument, else kInternal.
[[noreturn]] void throw_sqlite(int rc, sqlite3* db, const std::string& context);

class Database;

// A cached prepared statement in use; resets and clears its bindings when it goes out of scope so
// the next user starts clean. Parameters are 1-based as in SQLite.
class Statement {
public:
    Statement(Database& db, sqlite3_stmt* stmt, const char* sql);
    ~Statement();
    Statement(const Statement&) = delete;
    Statement& operator=(const Statement&) = delete;

    Statement& bind(int i, std::int64_t v);
    Statement& bind(int i, int v) { return bind(i, static_cast<std::int64_t>(v)); }
    Statement& bind(int i, double v);
    Statement& bind(int i, std::string_view text);
    Statement& bind(int i, const char* text) { return bind(i, std::string_view(text)); }
    Statement& bind(int i, const std::string& text) { return bind(i, std::string_view(text)); }
    Statement& bind_blob(int i, std::string_view bytes);
    Statement& bind_null(int i);
    template <typename T>
    Statement& bind(int i, const std::optional<T>& v) {
        return v ? bind(i, *v) : bind_null(i);
    }

    // Steps once: true when a row is available. Throws on error.
    bool step();
    // Steps to completion (for statements without rows).
    void run();

    bool is_null(int col) const;
    std::int64_t int64(int col) const;
    double real(int col) const;
    std::string text(int col) const;
    std::optional<std::string> optional_text(int col) const;
    std::optional<std::int64_t> optional_int64(int col) const;
    // The blob's bytes, valid until the next step or reset.
    std::string_view blob(int col) const;

private:
    Database& db_;
    sqlite3_stmt* stmt_;
    const char* sql_;
};

class Database {
public:
    // Opens `path` (SQLITE_OPEN_READWRITE, plus CREATE when create) through the named VFS
    // (nullptr: the default). Throws kIo.
    Database(const std::filesystem::path& path, bool create, bool read_only, const char* vfs = nullptr);
    ~Database();
    Database(const Database&) = delete;
    Database& operator=(const Database&) = delete;

    sqlite3* handle() const { return db_; }
    const std::filesystem::path& path() const { return path_; }

    // Runs SQL without results (pragmas, DDL, BEGIN/COMMIT). Throws.
    void exec(const char* sql);
    // A prepared statement for `sql`, prepared once per connection. `sql` must outlive the
    // Database (string literals do).
    Statement prepare(const char* sql);
    // The same for SQL built at run time (the fleet's reads through the schema concepts), cached by
    // its text.
    Statement prepare(const std::string& sql);
    std::int64_t last_insert_rowid() const { return sqlite3_last_insert_rowid(db_); }
    int changes() const { return sqlite3_changes(db_); }
    // The single integer a pragma or query returns.
    std::int64_t query_int(const char* sql);

    // Throws for rc, naming the database file: "catalogue /data/catalogue.db: <context>: <sqlite message>".
    [[noreturn]] void fail(int rc, const std::string& context) const {
        throw_sqlite(rc, db_, "catalogue " + path_.string() + ": " + context);
    }

private:
    std::filesystem::path path_;
    sqlite3* db_ = nullptr;
    std::unordered_map<const char*, sqlite3_stmt*> cache_;  // keyed by the literal's address
    std::unordered_map<std::string, sqlite3_stmt*> built_;  // keyed by the text
};

// An explicit transaction. Write transactions use BEGIN IMMEDIATE so that a writer takes the write
// lock up front (waiting on busy_timeout) instead of failing later on a lock upgrade. Nested
// Transactions on the same Database join the outermost one. Rolls back unless committed.
class Transaction {
public:
    enum class Kind { kRead, kWrite };
    Transaction(Database& db, Kind kind, int& depth);
    ~Transaction();
    Transaction(const Transaction&) = delete;
    Transaction& operator=(const Transaction&) = delete;
    void commit();

private:
    Database& db_;
    int& depth_;
    bool outer_ = false;
    bool done_ = false;
};

}  // namespace facestation::storage::detail
