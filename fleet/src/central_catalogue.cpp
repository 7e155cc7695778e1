// The central catalogue over libpqxx 6.4 (Debian's libpqxx-dev): connection, migrations, schema
// description, integrity check. libpqxx stays in this file; its exceptions become facestation::Error here.
#include "facestation/fleet/central_catalogue.h"

#include <algorithm>
#include <chrono>
#include <map>
#include <pqxx/pqxx>
#include <set>
#include <tuple>

#include "central_connection.h"
#include "central_schema.h"
#include "facestation/core/error.h"
#include "facestation/fleet/object_store.h"

namespace facestation::fleet {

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

std::string one_line(std::string message) {
    for (auto& ch : message)
        if (ch == '\n' || ch == '\t') ch = ' ';
    std::string out;
    for (const char ch : message)
        if (!(ch == ' ' && !out.empty() && out.back() == ' ')) out += ch;
    while (!out.empty() && out.back() == ' ') out.pop_back();
    return out;
}

[[noreturn]] void rethrow_pq(const std::string& what) {
    try {
        throw;
    } catch (const Error&) {
        throw;
    } catch (const pqxx::broken_connection& e) {
        throw_error(ErrorCode::kDisconnected, one_line(what + ": " + e.what()));
    } catch (const std::exception& e) {
        throw_error(ErrorCode::kIo, one_line(what + ": " + e.what()));
    }
}

std::string central_conninfo(const std::string& url, int connect_timeout_s) {
    reject_password_in_url(url);
    // Bounded waits on a link that goes quiet: without them a statement sent just before a cable is cut
    // waits for the kernel's TCP retries (about 15 minutes). tcp_user_timeout bounds unacknowledged
    // sends; the keepalives notice a dead peer while a connection idles (a worker's during a job).
    const std::vector<std::string> settings = {"connect_timeout=" + std::to_string(connect_timeout_s), "tcp_user_timeout=30000",
                                               "keepalives=1", "keepalives_idle=10", "keepalives_interval=5", "keepalives_count=3"};
    // libpq appends key=value settings to a URL only in its "?key=value&..." form.
    const bool is_url = url.find("://") != std::string::npos;
    std::string conninfo = url;
    char separator = is_url ? (url.find('?') == std::string::npos ? '?' : '&') : ' ';
    for (const auto& setting : settings) {
        conninfo += separator + setting;
        separator = is_url ? '&' : ' ';
    }
    return conninfo;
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

namespace {

// A foreign reference: child(columns) -> parent(columns). MATCH SIMPLE: a row with any NULL among its
// referencing columns refers to nothing.
struct Reference {
    std::string child, columns, parent, parent_columns;  // columns comma-separated, in order
    bool operator<(const Reference& o) const {
        return std::tie(child, columns, parent, parent_columns) < std::tie(o.child, o.columns, o.parent, o.parent_columns);
    }
};

// The references central_schema.cpp's steps declare. Written out here as well as read from the live
// constraints: a constraint dropped (or never made) must be reported, not silently skip its check.
const std::vector<Reference>& expected_references() {
    static const std::vector<Reference> refs = {
        {"consents", "station,subject_id", "subjects", "station,id"},
        {"sessions", "station,subject_id", "subjects", "station,id"},
        {"captures", "station,session_id", "sessions", "station,id"},
        {"capture_files", "sha256", "raw_files", "sha256"},
        {"capture_files", "station,capture_id", "captures", "station,id"},
        {"landmark_sets", "station,capture_id", "captures", "station,id"},
        {"landmarks", "station,set_id", "landmark_sets", "station,id"},
        {"meshes", "station,capture_id", "captures", "station,id"},
        {"meshes", "station,topology_id", "mesh_topologies", "station,id"},
        {"displacements", "station,subject_id", "subjects", "station,id"},
        {"displacements", "station,capture_id", "captures", "station,id"},
        {"model_training_set", "station,model_id", "models", "station,id"},
        // Not model_training_set(station, subject_id) -> subjects nor jobs -> subjects / captures:
        // central step 5 drops them (a subject's sync would cascade into those rows; a training
        // subject may be a copy of another station's). Erased subjects' rows there are found by the
        // tombstone check below instead.
    };
    return refs;
}

std::vector<std::string> split_commas(const std::string& s) {
    std::vector<std::string> out;
    std::size_t start = 0;
    while (start <= s.size()) {
        const auto comma = s.find(',', start);
        out.push_back(s.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
        if (comma == std::string::npos) break;
        start = comma + 1;
    }
    return out;
}

// Errors of one kind, at most kMaxPerKind lines of them, then a count of the rest.
class ErrorLog {
public:
    explicit ErrorLog(std::vector<std::string>& out) : out_(out) {}
    ~ErrorLog() {
        for (const auto& [kind, n] : counts_)
            if (n > kMaxPerKind) out_.push_back(kind + ": " + std::to_string(n - kMaxPerKind) + " more");
    }
    ErrorLog(const ErrorLog&) = delete;
    ErrorLog& operator=(const ErrorLog&) = delete;
    void add(const std::string& kind, const std::string& line) {
        if (++counts_[kind] <= kMaxPerKind) out_.push_back(line);
    }

private:
    static constexpr int kMaxPerKind = 20;
    std::vector<std::string>& out_;
    std::map<std::string, int> counts_;
};

}  // namespace

CentralCheckReport CentralCatalogue::check(const CentralCheckOptions& options) {
    CentralCheckReport report;
    std::vector<std::pair<std::string, std::int64_t>> raw_files;  // sha256, size
    std::vector<std::pair<std::string, std::int64_t>> result_blobs;  // sha256, the pool job naming it
    try {
        ErrorLog errors(report.errors);
        // One snapshot for every query, so that a sync landing meanwhile cannot look like damage.
        pqxx::transaction<pqxx::repeatable_read, pqxx::read_only> tx(impl_->connection);

        // 1. Migrations: exactly 1..latest, none missing, none newer.
        report.schema_version = read_version(tx);
        if (report.schema_version == 0) {
            errors.add("schema", "the central catalogue has no schema (no migration applied)");
            return report;
        }
        std::set<int> applied;
        for (const auto& row : tx.exec("SELECT version FROM schema_migrations")) applied.insert(row[0].as<int>());
        for (int v = 1; v <= kCentralSchemaVersion; ++v)
            if (!applied.count(v))
                errors.add("schema", "migration step " + std::to_string(v) + " of " +
                                         std::to_string(kCentralSchemaVersion) + " is not applied");
        if (report.schema_version > kCentralSchemaVersion)
            errors.add("schema", "the schema is at step " + std::to_string(report.schema_version) +
                                     ", newer than this build's " + std::to_string(kCentralSchemaVersion));

        std::set<std::string> tables;
        for (const auto& row : tx.exec("SELECT table_name FROM information_schema.tables WHERE table_schema = 'public'"))
            tables.insert(row[0].as<std::string>());

        // 2. Foreign references: the live constraints, and those the schema declares.
        std::set<Reference> live;
        for (const auto& row : tx.exec(
                 "SELECT cl.relname, "
                 "(SELECT string_agg(a.attname, ',' ORDER BY k.n) FROM unnest(con.conkey) WITH ORDINALITY k(attnum, n) "
                 "  JOIN pg_attribute a ON a.attrelid = con.conrelid AND a.attnum = k.attnum), "
                 "fcl.relname, "
                 "(SELECT string_agg(a.attname, ',' ORDER BY k.n) FROM unnest(con.confkey) WITH ORDINALITY k(attnum, n) "
                 "  JOIN pg_attribute a ON a.attrelid = con.confrelid AND a.attnum = k.attnum) "
                 "FROM pg_constraint con JOIN pg_class cl ON cl.oid = con.conrelid "
                 "JOIN pg_class fcl ON fcl.oid = con.confrelid JOIN pg_namespace ns ON ns.oid = cl.relnamespace "
                 "WHERE con.contype = 'f' AND ns.nspname = 'public'"))
            live.insert({row[0].as<std::string>(), row[1].as<std::string>(), row[2].as<std::string>(),
                         row[3].as<std::string>()});
        std::set<Reference> to_check = live;
        for (const auto& ref : expected_references()) {
            if (!tables.count(ref.child) || !tables.count(ref.parent)) {
                errors.add("schema", "table " + (tables.count(ref.child) ? ref.parent : ref.child) + " is missing");
                continue;
            }
            if (!live.count(ref)) {
                errors.add("schema", "the foreign key " + ref.child + "(" + ref.columns + ") -> " + ref.parent + "(" +
                                         ref.parent_columns + ") is missing");
                to_check.insert(ref);
            }
        }
        for (const auto& ref : to_check) {
            const auto cols = split_commas(ref.columns), pcols = split_commas(ref.parent_columns);
            std::string not_null, match, key;
            for (std::size_t i = 0; i < cols.size(); ++i) {
                not_null += (i ? " AND r." : "r.") + tx.quote_name(cols[i]) + " IS NOT NULL";
                match += (i ? " AND p." : "p.") + tx.quote_name(pcols[i]) + " = r." + tx.quote_name(cols[i]);
                key += (i ? " || '/' || r." : "r.") + tx.quote_name(cols[i]) + "::text";
            }
            const auto dangling =
                tx.exec("SELECT " + key + " FROM " + tx.quote_name(ref.child) + " r WHERE " + not_null +
                        " AND NOT EXISTS (SELECT 1 FROM " + tx.quote_name(ref.parent) + " p WHERE " + match + ")");
            report.references_checked +=
                tx.exec1("SELECT count(*) FROM " + tx.quote_name(ref.child) + " r WHERE " + not_null)[0].as<std::int64_t>();
            for (const auto& row : dangling)
                errors.add("reference " + ref.child + "->" + ref.parent,
                           ref.child + " row (" + ref.columns + ") = (" + row[0].as<std::string>() + ") names no " +
                               ref.parent + " row");
        }

        // Rows looked at: every table of the catalogue's concepts at the centre.
        for (const auto& t : tables)
            if (t != "schema_migrations")
                report.rows += tx.exec1("SELECT count(*) FROM " + tx.quote_name(t))[0].as<std::int64_t>();

        // 3. Tombstoned subjects: nothing of theirs left in any table keyed by (station, subject_id).
        if (tables.count("fleet_tombstones")) {
            report.tombstones_checked = tx.exec1("SELECT count(*) FROM fleet_tombstones")[0].as<std::int64_t>();
            std::vector<std::pair<std::string, std::string>> keyed = {{"subjects", "id"}};
            for (const auto& row : tx.exec(
                     "SELECT c.table_name FROM information_schema.columns c JOIN information_schema.columns s "
                     "ON s.table_schema = c.table_schema AND s.table_name = c.table_name AND s.column_name = 'station' "
                     "WHERE c.table_schema = 'public' AND c.column_name = 'subject_id' AND c.table_name <> 'fleet_tombstones' "
                     "ORDER BY 1"))
                keyed.emplace_back(row[0].as<std::string>(), "subject_id");
            for (const auto& [table, column] : keyed)
                for (const auto& row : tx.exec("SELECT t.station, t.subject_id, count(*) FROM " + tx.quote_name(table) +
                                               " r JOIN fleet_tombstones t ON t.station = r.station AND t.subject_id = r." +
                                               tx.quote_name(column) + " GROUP BY 1, 2 ORDER BY 1, 2"))
                    errors.add("tombstoned", table + " has " + row[2].as<std::string>() + " row(s) of the erased subject " +
                                                 row[0].as<std::string>() + "/" + row[1].as<std::string>());
        }

        // 4. Raw files: well-formed, referenced, and (below, outside the transaction) in the store.
        if (tables.count("raw_files") && tables.count("capture_files")) {
            report.unreferenced_raw_files =
                tx.exec1("SELECT count(*) FROM raw_files r WHERE NOT EXISTS "
                         "(SELECT 1 FROM capture_files cf WHERE cf.sha256 = r.sha256)")[0]
                    .as<std::int64_t>();
            for (const auto& row : tx.exec("SELECT sha256, size FROM raw_files ORDER BY sha256"))
                raw_files.emplace_back(row[0].as<std::string>(), row[1].as<std::int64_t>());
        }
        // 5. The pool's result blobs (a finished job's meshes and matrices, until its station applies them).
        if (tables.count("fleet_job_results"))
            for (const auto& row : tx.exec("SELECT DISTINCT k, job_id FROM fleet_job_results, LATERAL (VALUES (object_key), "
                                           "(topology_key)) AS v(k) WHERE k IS NOT NULL ORDER BY 1, 2"))
                result_blobs.emplace_back(row[0].as<std::string>(), row[1].as<std::int64_t>());
        tx.commit();
    } catch (...) {
        rethrow_pq("cannot check the central catalogue");
    }

    if (options.store) {
        ErrorLog errors(report.errors);
        for (const auto& [sha, size] : raw_files) {
            try {
                const auto info = options.store->head_object(ObjectStore::key_of(sha));
                ++report.objects_checked;
                if (!info) {
                    errors.add("object missing", "raw file " + sha + " has no object in the store");
                    continue;
                }
                if (static_cast<std::int64_t>(info->size) != size) {
                    errors.add("object size", "raw file " + sha + ": the object has " + std::to_string(info->size) +
                                                  " bytes, the row says " + std::to_string(size));
                    continue;
                }
                if (options.verify_hashes) {
                    (void)options.store->get(sha);  // verified: kCorrupt on a mismatch
                    ++report.objects_verified;
                }
            } catch (const Error& e) {
                if (e.code() != ErrorCode::kCorrupt) throw;  // the store unreachable: no verdict
                errors.add("object hash", "raw file " + sha + ": " + e.what());
            }
            if (options.progress && report.objects_checked % 50 == 0)
                options.progress(std::to_string(report.objects_checked) + " of " + std::to_string(raw_files.size()) +
                                 " objects checked");
        }
        for (const auto& [sha, job] : result_blobs) {
            ++report.result_objects_checked;
            if (!options.store->head_object(ObjectStore::key_of(sha)))
                errors.add("result object missing",
                           "pool job " + std::to_string(job) + ": result blob " + sha + " has no object in the store");
        }
        // Objects no row names. Not an error: an upload sends its objects before its rows, so a sync or a
        // worker running now shows its new objects here; what stays between two checks was left by an
        // interrupted erasure or upload (the keys are listed after the snapshot, so rows committed since
        // can only add to the count, never hide an object).
        std::set<std::string> named;
        for (const auto& [sha, size] : raw_files) named.insert(ObjectStore::key_of(sha));
        for (const auto& [sha, job] : result_blobs) named.insert(ObjectStore::key_of(sha));
        for (const auto& key : options.store->list_keys())
            if (!named.count(key)) {
                if (report.stray_objects++ == 0) report.first_stray_object = key;
            }
    }
    return report;
}

}  // namespace facestation::fleet
