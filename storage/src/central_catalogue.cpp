// The central catalogue over libpqxx 6.4 (Debian's libpqxx-dev): connection, migrations, schema
// description. libpqxx stays in this file; its exceptions become facestation::Error here.
#include "facestation/storage/central_catalogue.h"

#include <chrono>
#include <pqxx/pqxx>

#include "central_connection.h"
#include "central_schema.h"
#include "facestation/core/error.h"

namespace facestation::storage {

namespace {

// Any constant shared by every client: the key of the advisory lock that serialises migrations.
constexpr long long kMigrationLock = 0x46534d4947;  // "FSMIG"

std::int64_t now_ms() {
    return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
        .count();
}

int read_version(pqxx::transaction_base& tx) {
    const auto exists = tx.exec1("SELECT to_regclass('public.schema_migrations') IS NOT NULL")[0].as<bool>();
    if (!exists) return 0;
    return tx.exec1("SELECT coalesce(max(version), 0) FROM schema_migrations")[0].as<int>();
}

}  // namespace

namespace detail {

[[noreturn]] void rethrow_pq(const std::string& what) {
    try {
        throw;
    } catch (const Error&) {
        throw;
    } catch (const pqxx::broken_connection& e) {
        throw_error(ErrorCode::kDisconnected, what + ": " + e.what());
    } catch (const pqxx::sql_error& e) {
        throw_error(ErrorCode::kIo, what + ": " + e.what());
    } catch (const std::exception& e) {
        throw_error(ErrorCode::kIo, what + ": " + e.what());
    }
}

std::string central_conninfo(const std::string& url, int connect_timeout_s) {
    reject_password_in_url(url);
    // libpq appends key=value settings to a URL only in its "?key=value" form.
    const std::string timeout = "connect_timeout=" + std::to_string(connect_timeout_s);
    if (url.find("://") != std::string::npos) return url + (url.find('?') == std::string::npos ? "?" : "&") + timeout;
    return url + " " + timeout;
}

}  // namespace detail

using detail::rethrow_pq;

void reject_password_in_url(const std::string& url) {
    const auto scheme = url.find("://");
    if (scheme != std::string::npos) {
        const auto start = scheme + 3;
        const auto at = url.find('@', start);
        const auto slash = url.find('/', start);
        if (at != std::string::npos && (slash == std::string::npos || at < slash) &&
            url.substr(start, at - start).find(':') != std::string::npos)
            throw_error(ErrorCode::kInvalidArgument,
                        "the central URL must not contain a password: put it in PGPASSFILE or PGPASSWORD");
        if (url.find("password=") != std::string::npos)
            throw_error(ErrorCode::kInvalidArgument,
                        "the central URL must not contain a password: put it in PGPASSFILE or PGPASSWORD");
    } else if (url.find("password") != std::string::npos) {
        throw_error(ErrorCode::kInvalidArgument,
                    "the central connection string must not contain a password: put it in PGPASSFILE or PGPASSWORD");
    }
}

struct CentralCatalogue::Impl {
    explicit Impl(const std::string& conninfo) : connection(conninfo) {}
    pqxx::connection connection;
};

CentralCatalogue::CentralCatalogue(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
CentralCatalogue::CentralCatalogue(CentralCatalogue&&) noexcept = default;
CentralCatalogue& CentralCatalogue::operator=(CentralCatalogue&&) noexcept = default;
CentralCatalogue::~CentralCatalogue() = default;

CentralCatalogue CentralCatalogue::open(const std::string& url, CentralOptions options) {
    const std::string conninfo = detail::central_conninfo(url, options.connect_timeout_s);
    std::unique_ptr<Impl> impl;
    try {
        impl = std::make_unique<Impl>(conninfo);
    } catch (...) {
        rethrow_pq("cannot connect to the central catalogue");
    }
    const auto& steps = detail::central_steps();
    try {
        int current = 0;
        {
            pqxx::read_transaction tx(impl->connection);
            current = read_version(tx);
        }
        if (current > kCentralSchemaVersion)
            throw_error(ErrorCode::kUnsupported, "the central catalogue has schema version " + std::to_string(current) +
                                                     ", newer than this build (" +
                                                     std::to_string(kCentralSchemaVersion) + ")");
        for (const auto& step : steps) {
            if (step.version > options.schema_version) break;
            if (step.version <= current) continue;
            pqxx::work tx(impl->connection);
            tx.exec_params("SELECT pg_advisory_xact_lock($1)", kMigrationLock);
            tx.exec(
                "CREATE TABLE IF NOT EXISTS schema_migrations(version integer PRIMARY KEY, applied_ms bigint NOT NULL, "
                "actor text NOT NULL)");
            // Re-read under the lock: another client may have migrated meanwhile.
            if (read_version(tx) >= step.version) continue;
            tx.exec(step.sql);
            const auto time = now_ms();
            tx.exec_params("INSERT INTO schema_migrations(version, applied_ms, actor) VALUES ($1, $2, $3)", step.version,
                           time, options.actor);
            tx.exec_params(
                "INSERT INTO audit_log(station, id, time_ms, actor, action, target_kind, target_id, detail) "
                "VALUES ('central', nextval('central_ids'), $1, $2, 'schema.migrate', 'catalogue', 0, $3)",
                time, options.actor, "{\"to\":" + std::to_string(step.version) + "}");
            tx.commit();
        }
    } catch (...) {
        rethrow_pq("cannot migrate the central catalogue");
    }
    return CentralCatalogue(std::move(impl));
}

int CentralCatalogue::schema_version() {
    try {
        pqxx::read_transaction tx(impl_->connection);
        return read_version(tx);
    } catch (...) {
        rethrow_pq("cannot read the central catalogue's version");
    }
}

std::vector<LiveTable> CentralCatalogue::describe_schema() {
    try {
        pqxx::read_transaction tx(impl_->connection);
        const auto rows = tx.exec(
            "SELECT table_name, column_name, data_type, is_nullable FROM information_schema.columns "
            "WHERE table_schema = 'public' AND table_name <> 'schema_migrations' "
            "ORDER BY table_name, ordinal_position");
        std::vector<LiveTable> tables;
        for (const auto& row : rows) {
            const auto table = row[0].as<std::string>();
            if (tables.empty() || tables.back().name != table) tables.push_back({table, {}});
            tables.back().columns.push_back(
                {row[1].as<std::string>(), row[2].as<std::string>(), row[3].as<std::string>() == "YES"});
        }
        return tables;
    } catch (...) {
        rethrow_pq("cannot describe the central catalogue");
    }
}

}  // namespace facestation::storage
