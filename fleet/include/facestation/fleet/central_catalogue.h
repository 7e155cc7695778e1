// The fleet's central catalogue: the stations' catalogues gathered in one PostgreSQL 15 database,
// every row with the station that produced it (schema_concepts.h; the tables are the station's).
// A station without a fleet never opens one; the same build can, which is what joining a fleet by
// configuration needs. Connections go through libpq (libpqxx), to a URL without a password: libpq
// takes it from PGPASSFILE or PGPASSWORD, so it is never on a command line or in a log.
//
// Opening migrates the schema up to this build's version, each step in its own transaction under an
// advisory lock, so that any number of stations and workers may open the centre at once.
//
// Threads: one CentralCatalogue is one connection, used by one thread at a time.
//
// Errors (facestation::Error): kInvalidArgument (a password in the URL, a bad URL), kDisconnected (no
// server, or the connection was lost), kUnsupported (the centre's schema is newer than this build),
// kIo (any other failure of a statement).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace facestation::fleet {

inline constexpr int kCentralSchemaVersion = 6;

struct CentralOptions {
    std::string actor = "central";  // who the audit log names for migrations through this handle
    int connect_timeout_s = 10;
    // Migrate only up to this version (0: none); for the migration tests and for `check`, which
    // must see the schema as it is.
    int schema_version = kCentralSchemaVersion;
};

class ObjectStore;

// What CentralCatalogue::check looks at and how far.
struct CentralCheckOptions {
    // The fleet's object store: every raw-file row's object must be there with the row's size (HEAD).
    // nullptr: the objects are not looked at.
    const ObjectStore* store = nullptr;
    // With a store: also read every object back and verify its SHA-256 (a GET each).
    bool verify_hashes = true;
    // Called with a line of progress (objects checked so far).
    std::function<void(const std::string&)> progress;
};

struct CentralCheckReport {
    std::vector<std::string> errors;  // one line each, first ones first; capped per kind
    int schema_version = 0;
    std::int64_t rows = 0;                // rows of the catalogue's tables looked at
    std::int64_t references_checked = 0;  // foreign references (row, reference) verified
    std::int64_t objects_checked = 0;     // raw-file rows whose object was looked for
    std::int64_t objects_verified = 0;    // of those, read back and hash-verified
    std::int64_t tombstones_checked = 0;
    // Raw-file rows no capture references any more (a capture's file replaced at the station): not an
    // error, the station's gc has no counterpart at the centre yet.
    std::int64_t unreferenced_raw_files = 0;
    std::int64_t result_objects_checked = 0;  // the pool's result blobs looked for in the store
    // Objects in the bucket that no row names (with a store): an upload in progress, or what an
    // interrupted erasure or upload left. Reported, not an error; first_stray_object is one of them.
    std::int64_t stray_objects = 0;
    std::string first_stray_object;
    bool ok() const { return errors.empty(); }
};

// A column as the live database describes it (information_schema), for the schema-drift check.
struct LiveColumn {
    std::string name;
    std::string type;  // PostgreSQL's data_type: bigint, text, ...
    bool nullable = false;
};
struct LiveTable {
    std::string name;
    std::vector<LiveColumn> columns;  // in ordinal order
};

class CentralCatalogue {
public:
    // url: postgresql://USER@HOST:PORT/DB (or libpq's key=value form), with no password in it.
    static CentralCatalogue open(const std::string& url, CentralOptions options = {});

    CentralCatalogue(CentralCatalogue&&) noexcept;
    CentralCatalogue& operator=(CentralCatalogue&&) noexcept;
    ~CentralCatalogue();

    // The highest migration applied (0 on an empty database).
    int schema_version();
    // Every table of the public schema but the migration bookkeeping, sorted by name.
    std::vector<LiveTable> describe_schema();

    // Integrity of the centre, read-only, in one repeatable-read snapshot: the migrations applied are
    // exactly steps 1..kCentralSchemaVersion; every foreign reference of the schema has its row (the
    // foreign-key constraints are present, and no row escaped them: a bulk load with triggers off, a
    // dropped constraint); no row of a tombstoned subject remains; every capture file names a raw-file
    // row, and with options.store every raw-file row's object is in the store with its size (and, with
    // verify_hashes, its SHA-256). Open the handle with schema_version 0 to check without migrating.
    // Throws only when the centre cannot be read (kDisconnected, kIo); damage is in the report.
    CentralCheckReport check(const CentralCheckOptions& options = {});

private:
    struct Impl;
    explicit CentralCatalogue(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

// Throws Error(kInvalidArgument) when a PostgreSQL connection string carries a password.
void reject_password_in_url(const std::string& url);

}  // namespace facestation::fleet
