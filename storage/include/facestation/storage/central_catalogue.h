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

#include <memory>
#include <string>
#include <vector>

namespace facestation::storage {

inline constexpr int kCentralSchemaVersion = 4;

struct CentralOptions {
    std::string actor = "central";  // who the audit log names for migrations through this handle
    int connect_timeout_s = 10;
    // Migrate only up to this version (0: none); for the migration tests.
    int schema_version = kCentralSchemaVersion;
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

private:
    struct Impl;
    explicit CentralCatalogue(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

// Throws Error(kInvalidArgument) when a PostgreSQL connection string carries a password.
void reject_password_in_url(const std::string& url);

}  // namespace facestation::storage
