// The station side of a fleet (fleet_sync.h): configuration, status, the uploader and tombstones.
// The station's catalogue through storage::Catalogue and, for the outbox and the subject's rows read
// generically from schema_concepts.h (so a new column travels without code here), through the
// catalogue's own connection and SQLite wrapper (sqlite_db.h: a locked catalogue is kBusy here as
// everywhere). PostgreSQL through libpqxx, as every central client: the rows go up one statement per
// row, with real NULLs and blobs in binary form (Central::exec).
#include "facestation/fleet/fleet_sync.h"

#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <pqxx/pqxx>
#include <set>

#include "central_connection.h"
#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"
#include "facestation/fleet/central_catalogue.h"
#include "facestation/fleet/fleet_jobs.h"
#include "facestation/fleet/object_store.h"
#include "facestation/fleet/schema_concepts.h"
#include "facestation/storage/catalogue.h"
#include "facestation/storage/file_store.h"
#include "facestation/storage/processing_results.h"
#include "facestation/storage/sha256.h"
#include "facestation/storage/sqlite_db.h"

namespace facestation::fleet {

using storage::Catalogue;
using storage::CatalogueOptions;
using storage::CaptureId;
using storage::JobState;
using storage::ResultBlob;
using storage::SubjectId;
using storage::decode_processing_results;
using storage::select_subject_inputs;
using storage::sha256_hex;
using storage::store_processing_results;
using storage::subject_inputs_digest;
using storage::detail::Database;

namespace fs = std::filesystem;
using detail::one_line;

namespace {

std::int64_t wall_ms() {
    return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
        .count();
}

// ---- secrets: KEY=VALUE files applied to the environment, the environment winning.
void apply_secrets(const FleetConfig& config) { apply_fleet_secrets(config.secrets); }

}  // namespace

void apply_fleet_secrets(const std::vector<std::string>& files) {
    static const std::set<std::string> kKeys = {"FACESTATION_S3_ACCESS_KEY", "FACESTATION_S3_SECRET_KEY", "PGPASSFILE",
                                                "PGPASSWORD"};
    for (const auto& path : files)
        for (const auto& [key, value] : read_key_value_file(path, "secrets file"))
            if (kKeys.count(key)) setenv(key.c_str(), value.c_str(), 0);
}

std::map<std::string, std::string> read_key_value_file(const std::string& path, const std::string& what) {
    std::ifstream in(path);
    if (!in) throw_error(ErrorCode::kNotFound, "cannot read the " + what + " " + path);
    std::map<std::string, std::string> values;
    std::string line;
    while (std::getline(in, line)) {
        const auto eq = line.find('=');
        if (eq == std::string::npos || line[0] == '#') continue;
        values[line.substr(0, eq)] = line.substr(eq + 1);
    }
    return values;
}

namespace {

ObjectStore object_store(const FleetConfig& config) {
    ObjectStoreConfig c;
    c.endpoint = config.store;
    c.bucket = config.bucket;
    c.credentials = s3_credentials_from();
    return ObjectStore(c);
}

// ---- the station's catalogue: its fleet_state rows, on the catalogue's connection.
void set_state(Database& db, const std::string& key, const std::string& value) {
    db.prepare("INSERT OR REPLACE INTO fleet_state(key, value) VALUES (?, ?)").bind(1, key).bind(2, value).run();
}
std::optional<std::string> state(Database& db, const std::string& key) {
    auto s = db.prepare("SELECT value FROM fleet_state WHERE key = ?");
    s.bind(1, key);
    if (!s.step()) return std::nullopt;
    return s.text(0);
}

// The station's catalogue for one use, its writes audited as the fleet's.
CatalogueOptions as_fleet(const FleetConfig& config) {
    CatalogueOptions o;
    o.actor = "fleet:" + config.station;
    return o;
}

// ---- PostgreSQL through libpqxx.
// A statement parameter: nullopt is NULL; a binary one is bytea, sent as its bytes.
struct Param {
    std::optional<std::string> value;
    bool binary = false;
};
Param text(std::string v) { return {std::move(v), false}; }
Param integer(std::int64_t v) { return {std::to_string(v), false}; }

// libpqxx 6.4 takes a run-time number of parameters as a list of one type: the text ones (NULL as a
// null pointer) go as one list, the bytea ones after them as a list of binarystrings, and the
// statement's $N are renumbered to match. The SQL here is built in this file; `$` appears in it
// only as a parameter.
std::string renumbered(const std::string& sql, const std::vector<int>& number) {
    std::string out;
    for (std::size_t i = 0; i < sql.size(); ++i) {
        if (sql[i] != '$' || i + 1 >= sql.size() || !std::isdigit(static_cast<unsigned char>(sql[i + 1]))) {
            out += sql[i];
            continue;
        }
        std::size_t j = i + 1;
        while (j < sql.size() && std::isdigit(static_cast<unsigned char>(sql[j]))) ++j;
        out += "$" + std::to_string(number.at(static_cast<std::size_t>(std::stoi(sql.substr(i + 1, j - i - 1)) - 1)));
        i = j - 1;
    }
    return out;
}

// One connection to the central catalogue. Statements run in the open transaction, else each on its
// own (autocommit). libpqxx's failures become Error: kDisconnected when the connection was lost (a
// COMMIT whose outcome is unknown too), kIo otherwise.
class Central {
public:
    explicit Central(const std::string& url) {
        const std::string conninfo = detail::central_conninfo(url, 10);  // refuses a password in the URL
        try {
            conn_ = std::make_unique<pqxx::connection>(conninfo);
        } catch (...) {
            detail::rethrow_pq("cannot connect to the central catalogue");
        }
    }

    pqxx::result exec(const std::string& sql, const std::vector<Param>& params = {}) {
        return guarded([&] {
            std::vector<const char*> texts;
            std::vector<pqxx::binarystring> blobs;
            std::vector<int> number(params.size());
            for (std::size_t i = 0; i < params.size(); ++i)
                if (!params[i].binary || !params[i].value) {
                    texts.push_back(params[i].value ? params[i].value->c_str() : nullptr);
                    number[i] = static_cast<int>(texts.size());
                }
            for (std::size_t i = 0; i < params.size(); ++i)
                if (params[i].binary && params[i].value) {
                    blobs.emplace_back(params[i].value->data(), params[i].value->size());
                    number[i] = static_cast<int>(texts.size() + blobs.size());
                }
            const auto run = [&](pqxx::transaction_base& tx) {
                return tx.exec_params(blobs.empty() ? sql : renumbered(sql, number),
                                      pqxx::prepare::make_dynamic_params(texts), pqxx::prepare::make_dynamic_params(blobs));
            };
            if (tx_) return run(*tx_);
            pqxx::nontransaction tx(*conn_);
            return run(tx);
        });
    }

    // Runs `body` in one transaction: committed when it returns, rolled back when it throws.
    template <typename F>
    void transaction(F&& body) {
        guarded([&] {
            pqxx::work tx(*conn_);
            tx_ = &tx;
            try {
                body();
            } catch (...) {
                tx_ = nullptr;
                throw;
            }
            tx_ = nullptr;
            tx.commit();
        });
    }

private:
    template <typename F>
    static auto guarded(F&& body) -> decltype(body()) {
        try {
            return body();
        } catch (const pqxx::broken_connection&) {
            detail::rethrow_pq("the central catalogue went away");
        } catch (const pqxx::in_doubt_error& e) {
            throw_error(ErrorCode::kDisconnected, one_line(std::string("the central catalogue went away: ") + e.what()));
        } catch (const pqxx::failure&) {
            detail::rethrow_pq("central catalogue");
        }
    }

    std::unique_ptr<pqxx::connection> conn_;
    pqxx::transaction_base* tx_ = nullptr;
};

// ---- one subject's rows, read generically through the concepts.
struct Table {
    std::string name;
    std::string where;  // SQLite condition on the subject, ?1 = subject id
};
// In insertion order (the centre's foreign keys: raw files before the captures' files, topologies
// before meshes). Models, jobs and the audit log are not a subject's rows: they travel as
// station-level tables (send_station_tables).
const std::vector<Table>& subject_tables() {
    static const std::string kCaptures =
        "(SELECT c.id FROM captures c JOIN sessions s ON s.id = c.session_id WHERE s.subject_id = ?1)";
    static const std::vector<Table> tables = {
        {"subjects", "id = ?1"},
        {"consents", "subject_id = ?1"},
        {"sessions", "subject_id = ?1"},
        {"captures", "session_id IN (SELECT id FROM sessions WHERE subject_id = ?1)"},
        {"raw_files", "sha256 IN (SELECT sha256 FROM capture_files WHERE capture_id IN " + kCaptures + ")"},
        {"capture_files", "capture_id IN " + kCaptures},
        {"landmark_sets", "capture_id IN " + kCaptures},
        {"landmarks", "set_id IN (SELECT id FROM landmark_sets WHERE capture_id IN " + kCaptures + ")"},
        {"mesh_topologies", "id IN (SELECT topology_id FROM meshes WHERE capture_id IN " + kCaptures + ")"},
        {"meshes", "capture_id IN " + kCaptures},
        {"displacements", "subject_id = ?1"},
    };
    return tables;
}

const TableConcept& concept_of(const std::string& name) {
    for (const auto& t : catalogue_concepts())
        if (t.name == name) return t;
    throw_error(ErrorCode::kInternal, "no concept for table " + name);
}

struct Row {
    std::vector<Param> values;
};
struct SubjectSnapshot {
    std::int64_t generation = 0;
    std::map<std::string, std::vector<Row>> rows;  // by table
    std::vector<std::pair<std::string, std::int64_t>> files;  // sha256, size
    bool fleet_copy = false;  // a copy of another station's subject: not ours to send
};

std::string real_text(double v) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}

// A table's rows as read through its concept, blob columns as their length when `blob_length`
// (models' blobs never change after the insert, so their length stands in for them).
// `tail` follows FROM; ?1 in it is `bound`, when given.
std::vector<Row> read_rows(Database& db, const TableConcept& concept_, const std::string& tail, bool blob_length,
                           std::optional<std::int64_t> bound = std::nullopt) {
    std::string cols;
    for (const auto& c : concept_.columns) {
        const std::string name(c.name);
        cols += (cols.empty() ? "" : ", ") + (c.type == ColumnType::kBlob && blob_length ? "length(" + name + ")" : name);
    }
    auto s = db.prepare("SELECT " + cols + " FROM " + std::string(concept_.name) + " " + tail);
    if (bound) s.bind(1, *bound);
    std::vector<Row> out;
    while (s.step()) {
        Row row;
        for (std::size_t i = 0; i < concept_.columns.size(); ++i) {
            const int c = static_cast<int>(i);
            if (s.is_null(c)) {
                row.values.push_back({std::nullopt, false});
                continue;
            }
            switch (concept_.columns[i].type) {
                case ColumnType::kInteger: row.values.push_back(integer(s.int64(c))); break;
                case ColumnType::kReal: row.values.push_back(text(real_text(s.real(c)))); break;
                case ColumnType::kText: row.values.push_back(text(s.text(c))); break;
                case ColumnType::kBlob:
                    row.values.push_back(blob_length ? integer(s.int64(c)) : Param{std::string(s.blob(c)), true});
                    break;
            }
        }
        out.push_back(std::move(row));
    }
    return out;
}

SubjectSnapshot read_subject(Catalogue& catalogue, std::int64_t subject) {
    SubjectSnapshot snap;
    auto& db = catalogue.database();
    catalogue.read_batch([&] {  // one read transaction: a consistent snapshot of the subject
        {
            auto g = db.prepare("SELECT generation FROM fleet_outbox WHERE subject_id = ?");
            g.bind(1, subject);
            snap.generation = g.step() ? g.int64(0) : 0;
        }
        for (const auto& table : subject_tables())
            snap.rows[table.name] = read_rows(db, concept_of(table.name), "WHERE " + table.where, false, subject);
        for (const auto& row : snap.rows["raw_files"])
            snap.files.emplace_back(*row.values[0].value, std::stoll(*row.values[1].value));
        if (!snap.rows["subjects"].empty()) {
            const auto& cols = concept_of("subjects").columns;
            for (std::size_t i = 0; i < cols.size(); ++i)
                if (cols[i].name == "provenance")
                    snap.fleet_copy = nlohmann::json::parse(snap.rows["subjects"][0].values[i].value.value_or("{}"),
                                                            nullptr, false)
                                          .contains("fleet_origin");
        }
    });
    return snap;
}

// The subject's tree at the centre replaced by the snapshot, in the caller's transaction.
void write_subject(Central& pg, const std::string& station, std::int64_t subject, SubjectSnapshot& snap) {
    pg.exec("DELETE FROM subjects WHERE station = $1 AND id = $2", {text(station), integer(subject)});
    for (const auto& table : subject_tables()) {
        const auto& concept_ = concept_of(table.name);
        const bool has_station = std::any_of(concept_.columns.begin(), concept_.columns.end(),
                                             [](const ColumnConcept& c) { return c.name == kStationColumn; });
        std::string cols, params;
        int n = 0;
        if (!has_station) {
            cols = "station";
            params = "$" + std::to_string(++n);
        }
        for (const auto& c : concept_.columns) {
            cols += (cols.empty() ? "" : ", ") + std::string(c.name);
            params += (params.empty() ? "$" : ", $") + std::to_string(++n);
        }
        const std::string sql =
            "INSERT INTO " + table.name + "(" + cols + ") VALUES (" + params + ") ON CONFLICT DO NOTHING";
        for (auto& row : snap.rows[table.name]) {
            std::vector<Param> values;
            if (!has_station) values.push_back(text(station));
            for (std::size_t i = 0; i < concept_.columns.size(); ++i) {
                // The session's own station column is the key of the centre's rows: the fleet's name
                // for this station, whatever the session recorded.
                if (concept_.columns[i].name == kStationColumn)
                    values.push_back(text(station));
                else
                    values.push_back(row.values[i]);
            }
            pg.exec(sql, values);
        }
    }
}

struct Tombstone {
    std::int64_t subject_id, erased_ms;
};

// Erases the subject at the centre: its rows, the raw files nothing else references (rows and
// objects: a scan is personal data), one audit row with ids only, the tombstone for other stations.
void send_tombstone(Central& pg, const ObjectStore& store, FleetJobQueue& queue, const std::string& station,
                    const Tombstone& t) {
    std::vector<std::string> unreferenced, result_blobs;
    pg.transaction([&] {
        const auto files = pg.exec(
            "SELECT DISTINCT cf.sha256 FROM capture_files cf WHERE cf.station = $1 AND cf.capture_id IN "
            "(SELECT c.id FROM captures c JOIN sessions s ON s.station = c.station AND s.id = c.session_id "
            "WHERE s.station = $1 AND s.subject_id = $2)",
            {text(station), integer(t.subject_id)});
        // As the station's erasure does: the models trained on the subject marked stale, its training-set
        // memberships and its jobs (those of its captures too) gone. Central step 5 took these tables'
        // cascades from subjects, so the delete below would not.
        pg.exec("UPDATE models SET stale = 1 WHERE station = $1 AND stale = 0 AND id IN "
                "(SELECT model_id FROM model_training_set WHERE station = $1 AND subject_id = $2)",
                {text(station), integer(t.subject_id)});
        pg.exec("DELETE FROM model_training_set WHERE station = $1 AND subject_id = $2", {text(station), integer(t.subject_id)});
        pg.exec("DELETE FROM jobs WHERE station = $1 AND (subject_id = $2 OR capture_id IN (SELECT c.id FROM captures c "
                "JOIN sessions s ON s.station = c.station AND s.id = c.session_id WHERE s.station = $1 AND s.subject_id = $2))",
                {text(station), integer(t.subject_id)});
        pg.exec("DELETE FROM subjects WHERE station = $1 AND id = $2", {text(station), integer(t.subject_id)});
        // As the station's erasure does: topologies no mesh of the station uses any more.
        pg.exec("DELETE FROM mesh_topologies t WHERE t.station = $1 AND NOT EXISTS "
                "(SELECT 1 FROM meshes m WHERE m.station = t.station AND m.topology_id = t.id)",
                {text(station)});
        for (const auto& file : files) {
            const std::string sha = file[0].c_str();
            const auto r = pg.exec(
                "DELETE FROM raw_files WHERE sha256 = $1 AND NOT EXISTS (SELECT 1 FROM capture_files WHERE sha256 = $1) "
                "RETURNING sha256",
                {text(sha)});
            if (!r.empty()) unreferenced.push_back(sha);
        }
        const auto inserted = pg.exec(
            "INSERT INTO fleet_tombstones(station, subject_id, erased_ms, received_ms) VALUES ($1, $2, $3, $4) "
            "ON CONFLICT DO NOTHING RETURNING seq",
            {text(station), integer(t.subject_id), integer(t.erased_ms), integer(wall_ms())});
        if (!inserted.empty())
            pg.exec(
                "INSERT INTO audit_log(station, id, time_ms, actor, action, target_kind, target_id, detail) "
                "VALUES ('central', nextval('central_ids'), $1, $2, 'subject.erase', 'subject', $3, $4)",
                {integer(wall_ms()), text(station), integer(t.subject_id),
                 text(nlohmann::json{{"station", station}, {"files", unreferenced.size()}}.dump())});
        // The subject's pool jobs and their results go too (fleet_jobs.h). The jobs are locked first: a
        // worker committing one's results holds its row, so its results are read here once it has
        // committed, never missed. Their blobs (vertices, matrices: the subject's geometry; topologies)
        // are removed after the commit, each unless another result names it or a completing job holds it
        // (FleetJobQueue::remove_unreferenced_blobs). A worker still running a job of this subject finds
        // the job gone when it completes, and stores nothing.
        pg.exec("SELECT id FROM fleet_jobs WHERE station = $1 AND subject_id = $2 FOR UPDATE",
                {text(station), integer(t.subject_id)});
        const auto result_keys = pg.exec(
            "SELECT r.object_key FROM fleet_job_results r JOIN fleet_jobs j ON j.id = r.job_id "
            "WHERE j.station = $1 AND j.subject_id = $2 UNION SELECT r.topology_key FROM fleet_job_results r "
            "JOIN fleet_jobs j ON j.id = r.job_id WHERE j.station = $1 AND j.subject_id = $2 AND r.topology_key IS NOT NULL",
            {text(station), integer(t.subject_id)});
        for (const auto& key : result_keys) result_blobs.emplace_back(key[0].c_str());
        pg.exec("DELETE FROM fleet_jobs WHERE station = $1 AND subject_id = $2", {text(station), integer(t.subject_id)});
    });
    // After the commit: a crash here leaves objects nothing references, never a row without its object.
    for (const auto& sha : unreferenced) store.remove(sha);
    queue.remove_unreferenced_blobs(store, result_blobs);
}

// The results of this station's finished pool jobs, stored here as local processing stores its own.
int apply_job_results(Catalogue& catalogue, const FleetConfig& config, const ObjectStore& store, FleetJobQueue& queue,
                      const std::function<void(const std::string&)>& say) {
    const auto jobs = queue.unapplied(config.station);
    if (jobs.empty()) return 0;
    std::map<std::string, std::string> topologies;  // shared by every mesh: fetched once
    int applied = 0;
    for (const auto& job : jobs) {
        const SubjectId subject(job.subject_id);
        if (!catalogue.registry().find_subject(subject)) {
            queue.mark_applied(job.id);  // erased here meanwhile: nothing to apply
            continue;
        }
        // Results of inputs this station no longer has (new landmarks, a redo since the submission)
        // would overwrite the newer ones' results: they are set aside, and the subject is submitted again.
        std::string current;
        try {
            current = subject_inputs_digest(select_subject_inputs(catalogue, subject), job.options_json);
        } catch (const Error& e) {
            if (e.code() != ErrorCode::kNotFound) throw;
        }
        if (current != job.inputs_sha256) {
            say("job " + std::to_string(job.id) + ": results not applied: subject " + std::to_string(job.subject_id) +
                "'s captures or landmarks changed since it was submitted (submit it again)");
            queue.mark_applied(job.id);
            continue;
        }
        std::vector<ResultBlob> blobs;
        for (const auto& row : queue.results(job.id)) {
            ResultBlob b;
            b.kind = row.kind == "mesh" ? ResultBlob::Kind::kMesh : ResultBlob::Kind::kMatrix;
            b.pose = row.pose;
            if (row.capture_id) b.capture = CaptureId(*row.capture_id);
            b.level = row.level;
            b.blob = store.get(row.object_key);  // verified against its key
            if (!row.topology_key.empty()) {
                auto it = topologies.find(row.topology_key);
                if (it == topologies.end()) it = topologies.emplace(row.topology_key, store.get(row.topology_key)).first;
                b.topology = it->second;
            }
            b.provenance_json = row.provenance_json;
            blobs.push_back(std::move(b));
        }
        try {
            store_processing_results(catalogue, decode_processing_results(subject, blobs));
        } catch (const Error& e) {
            // A capture erased or replaced here since the job was submitted: the results no longer fit.
            if (e.code() != ErrorCode::kNotFound) throw;
            say("job " + std::to_string(job.id) + ": results not applied: " + e.what());
            queue.mark_applied(job.id);
            continue;
        }
        // The station's own queued job for the subject (left by `enrol --no-process`, say) is done
        // now: `facestation process` would otherwise run it again. Through the catalogue, so the audit
        // log has its job.done; a job a local run holds (running) is left to finish.
        for (const auto& local : catalogue.job_queue().jobs())
            if (local.kind == kFleetProcessJob && local.subject == subject && local.state == JobState::kQueued) {
                catalogue.job_queue().finish_job(local.id, true);
                say("job " + std::to_string(job.id) + ": the station's queued job " + std::to_string(local.id.value) +
                    " of subject " + std::to_string(job.subject_id) + " closed: the pool ran it");
            }
        // A crash before this mark applies the job again next pass: the same rows, replaced.
        queue.mark_applied(job.id);
        ++applied;
        say("job " + std::to_string(job.id) + ": results of subject " + std::to_string(job.subject_id) + " stored");
    }
    return applied;
}

// ---- station-level tables: models with their training sets, the station's jobs, its audit log.
// They are not a subject's rows, so they do not ride with a subject's tree: a model spans many
// subjects (and may be trained on copies of other stations' subjects); a job's subject may be NULL,
// and a job's state changes (queued, running, done) fire no outbox trigger, so a job sent with its
// subject would keep the state it had when the subject last changed. Instead each table is sent whole
// when its fingerprint (a SHA-256 of its rows, computed each pass: one scan of a small table, cheaper
// than the round trip it saves) differs from the one last sent, which fleet_state keeps; an idle pass
// sends nothing. Upserts by (station, id) change only rows that differ, so a crash between the
// centre's commit and the fingerprint's mark is harmless. The audit log is append-only: a high-water
// mark on its id (SQLite writers are serialised, so a committed row never gets a lower id than one
// already read), ON CONFLICT DO NOTHING for the rows a crash sends twice.

// Rows rendered unambiguously (each value length-prefixed, NULL distinct from ""), then hashed.
void add_to_fingerprint(std::string& into, const std::vector<Row>& rows) {
    into += std::to_string(rows.size()) + ";";
    for (const auto& row : rows)
        for (const auto& v : row.values)
            into += v.value ? std::to_string(v.value->size()) + ":" + *v.value : std::string("N");
}

std::size_t column_index(const TableConcept& concept_, std::string_view name) {
    for (std::size_t i = 0; i < concept_.columns.size(); ++i)
        if (concept_.columns[i].name == name) return i;
    throw_error(ErrorCode::kInternal, "no column " + std::string(name) + " in " + std::string(concept_.name));
}

// Rows as a JSON array of objects for jsonb_to_recordset: one statement for a whole table instead of
// one round trip per row. Invalid UTF-8 (a job's error message naming a path) is replaced, not refused.
std::string rows_json(const TableConcept& concept_, const std::vector<Row>& rows) {
    auto out = nlohmann::json::array();
    for (const auto& row : rows) {
        nlohmann::json o = nlohmann::json::object();
        for (std::size_t i = 0; i < concept_.columns.size(); ++i) {
            const auto& c = concept_.columns[i];
            const auto& v = row.values[i].value;
            const std::string name(c.name);
            if (!v) o[name] = nullptr;
            else if (c.type == ColumnType::kInteger) o[name] = std::stoll(*v);
            else if (c.type == ColumnType::kReal) o[name] = std::stod(*v);
            else o[name] = *v;
        }
        out.push_back(std::move(o));
    }
    return out.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

// "x(id bigint, kind text, ...)": the record type jsonb_to_recordset reads the rows as.
std::string record_type(const TableConcept& concept_) {
    std::string out;
    for (const auto& c : concept_.columns)
        out += (out.empty() ? "" : ", ") + std::string(c.name) + " " + std::string(postgres_type_name(c.type));
    return "x(" + out + ")";
}

std::string id_array(const TableConcept& concept_, const std::vector<Row>& rows) {
    const auto id = column_index(concept_, "id");
    std::string out;
    for (const auto& row : rows) out += (out.empty() ? "" : ",") + *row.values[id].value;
    return "{" + out + "}";
}

int affected(const pqxx::result& r) { return static_cast<int>(r.affected_rows()); }

// The station's models and training sets. A model's blob goes up once, when the centre lacks the
// row; afterwards only its other columns (the stale flag) are compared and updated. The station is
// the truth for its own rows: a model or membership the centre has and the station no longer has goes.
void send_models(Central& pg, Catalogue& catalogue, const std::string& station, SyncReport& report) {
    auto& db = catalogue.database();
    const auto& models = concept_of("models");
    const auto& training = concept_of("model_training_set");
    std::vector<Row> model_rows, training_rows;
    catalogue.read_batch([&] {  // both tables from one snapshot
        model_rows = read_rows(db, models, "ORDER BY id", true);
        training_rows = read_rows(db, training, "ORDER BY model_id, subject_id", false);
    });
    std::string rendered;
    add_to_fingerprint(rendered, model_rows);
    add_to_fingerprint(rendered, training_rows);
    const auto fingerprint = sha256_hex(rendered);
    if (state(db, "models_fingerprint") == fingerprint) return;

    const auto id = column_index(models, "id");
    pg.transaction([&] {
        std::set<std::string> at_centre;
        const auto existing = pg.exec("SELECT id FROM models WHERE station = $1", {text(station)});
        for (const auto& row : existing) at_centre.insert(row[0].c_str());
        std::string cols = "station", params = "$1", set_cols, set_params, old_cols;
        int n = 1;
        for (const auto& c : models.columns) {
            cols += ", " + std::string(c.name);
            params += ", $" + std::to_string(++n);
        }
        // The update: every column but the key and the blob, changed only when one differs.
        int m = 2;
        for (const auto& c : models.columns) {
            if (c.name == "id" || c.type == ColumnType::kBlob) continue;
            const std::string comma = set_cols.empty() ? "" : ", ";
            set_cols += comma + std::string(c.name);
            old_cols += comma + "models." + std::string(c.name);
            set_params += comma + "$" + std::to_string(++m) + "::" + std::string(postgres_type_name(c.type));
        }
        const std::string insert = "INSERT INTO models(" + cols + ") VALUES (" + params + ") ON CONFLICT DO NOTHING";
        const std::string update = "UPDATE models SET (" + set_cols + ") = ROW(" + set_params +
                                   ") WHERE station = $1 AND id = $2 AND (" + old_cols + ") IS DISTINCT FROM (" +
                                   set_params + ")";
        for (const auto& row : model_rows) {
            const auto& model_id = *row.values[id].value;
            std::vector<Param> values{text(station)};
            if (!at_centre.count(model_id)) {
                for (std::size_t i = 0; i < models.columns.size(); ++i) {
                    if (models.columns[i].type != ColumnType::kBlob) {
                        values.push_back(row.values[i]);
                        continue;
                    }
                    auto b = db.prepare("SELECT " + std::string(models.columns[i].name) + " FROM models WHERE id = ?");
                    b.bind(1, static_cast<std::int64_t>(std::stoll(model_id)));
                    if (!b.step()) throw_error(ErrorCode::kNotFound, "model " + model_id + " vanished while sent");
                    values.push_back({std::string(b.blob(0)), true});
                }
                report.models_sent += affected(pg.exec(insert, values));
                continue;
            }
            values.push_back(text(model_id));
            for (std::size_t i = 0; i < models.columns.size(); ++i)
                if (models.columns[i].name != "id" && models.columns[i].type != ColumnType::kBlob)
                    values.push_back(row.values[i]);
            report.models_sent += affected(pg.exec(update, values));
        }
        report.models_sent += affected(pg.exec("DELETE FROM models WHERE station = $1 AND NOT (id = ANY($2::bigint[]))",
                                               {text(station), text(id_array(models, model_rows))}));
        // Memberships: the station's set exactly (erased subjects' rows go with their tombstone too).
        const auto rows = text(rows_json(training, training_rows));
        const std::string x = "jsonb_to_recordset($2::jsonb) AS " + record_type(training);
        report.training_rows_sent += affected(pg.exec(
            "DELETE FROM model_training_set t WHERE t.station = $1 AND NOT EXISTS (SELECT 1 FROM " + x +
                " WHERE x.model_id = t.model_id AND x.subject_id = t.subject_id)",
            {text(station), rows}));
        report.training_rows_sent += affected(pg.exec(
            "INSERT INTO model_training_set(station, model_id, subject_id) SELECT $1, x.model_id, x.subject_id FROM " + x +
                " ON CONFLICT DO NOTHING",
            {text(station), rows}));
    });
    set_state(db, "models_fingerprint", fingerprint);
}

// The station's local processing jobs with their state. A station that processes changes a few jobs
// of a table that only grows, so the fingerprint is kept per bucket of kJobBucket ids and only the
// buckets whose rows changed go, each as one upsert and one delete: a job's new state costs its
// bucket, not the table (a 20,000-job table: 1.9 s a pass sent whole, see README).
void send_jobs(Central& pg, Database& db, const std::string& station, SyncReport& report) {
    constexpr std::int64_t kJobBucket = 1024;
    const auto& jobs = concept_of("jobs");
    const auto id = column_index(jobs, "id");
    std::map<std::int64_t, std::vector<Row>> buckets;
    for (auto& row : read_rows(db, jobs, "ORDER BY id", false))
        buckets[std::stoll(*row.values[id].value) / kJobBucket].push_back(std::move(row));
    nlohmann::json now = nlohmann::json::object();
    for (const auto& [bucket, rows] : buckets) {
        std::string rendered;
        add_to_fingerprint(rendered, rows);
        now[std::to_string(bucket)] = sha256_hex(rendered);
    }
    const auto saved = state(db, "jobs_buckets");
    auto before = nlohmann::json::parse(saved.value_or(""), nullptr, false);
    const bool first = !before.is_object();  // never sent (or the mark lost): the centre may hold anything
    if (first) before = nlohmann::json::object();
    if (!first && before == now) return;
    std::string cols, set_cols, new_cols, old_cols, x_cols;
    for (const auto& c : jobs.columns) {
        const std::string name(c.name);
        cols += (cols.empty() ? "" : ", ") + name;
        x_cols += ", x." + name;
        if (name == "id") continue;
        const std::string comma = set_cols.empty() ? "" : ", ";
        set_cols += comma + name;
        new_cols += comma + "excluded." + name;
        old_cols += comma + "jobs." + name;
    }
    const std::string upsert = "INSERT INTO jobs(station, " + cols + ") SELECT $1" + x_cols +
                               " FROM jsonb_to_recordset($2::jsonb) AS " + record_type(jobs) +
                               " ON CONFLICT (station, id) DO UPDATE SET (" + set_cols + ") = ROW(" + new_cols +
                               ") WHERE (" + old_cols + ") IS DISTINCT FROM (" + new_cols + ")";
    // Jobs the station no longer has in a bucket (their capture replaced or their subject erased there).
    const std::string remove =
        "DELETE FROM jobs WHERE station = $1 AND id >= $2 AND id < $3 AND NOT (id = ANY($4::bigint[]))";
    pg.transaction([&] {
        for (const auto& [bucket, rows] : buckets) {
            const auto key = std::to_string(bucket);
            if (before.contains(key) && before[key] == now[key]) continue;
            report.jobs_sent += affected(pg.exec(upsert, {text(station), text(rows_json(jobs, rows))}));
            report.jobs_sent += affected(pg.exec(remove, {text(station), integer(bucket * kJobBucket),
                                                          integer((bucket + 1) * kJobBucket), text(id_array(jobs, rows))}));
        }
        for (const auto& [key, hash] : before.items())
            if (!now.contains(key))
                report.jobs_sent += affected(pg.exec(remove, {text(station), integer(std::stoll(key) * kJobBucket),
                                                              integer((std::stoll(key) + 1) * kJobBucket), text("{}")}));
        if (first) {
            std::string ids;
            for (const auto& [bucket, rows] : buckets) {
                const auto part = id_array(jobs, rows);
                ids += (ids.empty() ? "" : ",") + part.substr(1, part.size() - 2);
            }
            report.jobs_sent += affected(pg.exec("DELETE FROM jobs WHERE station = $1 AND NOT (id = ANY($2::bigint[]))",
                                                 {text(station), text("{" + ids + "}")}));
        }
    });
    set_state(db, "jobs_buckets", now.dump());
}

// An audit row as the centre keeps it. The station's rows name what was done to which id, and who did
// it: the actor is a role ("station", "kiosk", "enrol", "fleet:STATION") or a person ("operator:NAME",
// or the login name of whoever ran a catalogue command), and a person's name is personal data that the
// station keeps and the fleet does not need. So the actor goes as its role; the detail (ids, counts and
// enumerations in the code today, but record_action takes any JSON) keeps numbers, booleans and the
// values of the enumeration keys below, and says how many other values it dropped.
std::pair<std::string, std::string> audit_for_centre(const std::string& actor, const std::string& detail) {
    static const std::set<std::string> kRoles = {"station", "server", "kiosk", "demo", "enrol", "serve", "check", "worker"};
    std::string role;
    if (kRoles.count(actor) || actor.rfind("fleet:", 0) == 0) role = actor;  // a station's name is no person's
    else if (actor.rfind("operator:", 0) == 0 || actor == "operator") role = "operator";
    else role = "user";
    static const std::set<std::string> kEnumerations = {"kind", "state", "verdict", "review", "decision", "lang", "to", "pose", "source"};
    const auto in = nlohmann::json::parse(detail, nullptr, false);
    nlohmann::json out = nlohmann::json::object();
    int dropped = 0;
    if (in.is_object()) {
        for (const auto& [key, value] : in.items()) {
            const bool enumeration = value.is_string() && kEnumerations.count(key) && value.get<std::string>().size() <= 32 &&
                                     value.get<std::string>().find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_-.") ==
                                         std::string::npos;
            if (value.is_number() || value.is_boolean() || value.is_null() || enumeration) out[key] = value;
            else ++dropped;
        }
    } else if (!in.is_discarded() || !detail.empty()) {
        ++dropped;
    }
    if (dropped) out["stripped"] = dropped;
    return {role, out.dump()};
}

// The audit rows written since the last pass, in batches, each batch one statement and then the mark.
void send_audit(Central& pg, Database& db, const std::string& station, SyncReport& report) {
    const auto& audit = concept_of("audit_log");
    const auto actor = column_index(audit, "actor"), detail = column_index(audit, "detail"),
               id = column_index(audit, "id");
    std::int64_t mark = std::stoll(state(db, "audit_sent_id").value_or("0"));
    if (db.query_int("SELECT coalesce(max(id), 0) FROM audit_log") <= mark) return;  // the idle pass: nothing sent
    std::string cols, x_cols;
    for (const auto& c : audit.columns) {
        cols += ", " + std::string(c.name);
        x_cols += ", x." + std::string(c.name);
    }
    constexpr int kBatch = 2000;
    for (;;) {
        auto rows = read_rows(db, audit, "WHERE id > ?1 ORDER BY id LIMIT " + std::to_string(kBatch), false, mark);
        if (rows.empty()) break;
        for (auto& row : rows) {
            auto [role, clean] = audit_for_centre(row.values[actor].value.value_or(""), row.values[detail].value.value_or("{}"));
            row.values[actor] = text(role);
            row.values[detail] = text(clean);
        }
        report.audit_sent += affected(pg.exec("INSERT INTO audit_log(station" + cols + ") SELECT $1" + x_cols +
                                                  " FROM jsonb_to_recordset($2::jsonb) AS " + record_type(audit) +
                                                  " ON CONFLICT DO NOTHING",
                                              {text(station), text(rows_json(audit, rows))}));
        mark = std::stoll(*rows.back().values[id].value);
        set_state(db, "audit_sent_id", std::to_string(mark));  // after the centre has them: at least once
        if (static_cast<int>(rows.size()) < kBatch) break;
    }
}

// Every station-level table, after the pass's subjects (a training set's subjects usually there by then,
// though nothing depends on it).
void send_station_tables(Central& pg, Catalogue& catalogue, const std::string& station, SyncReport& report,
                         const std::function<void(const std::string&)>& say) {
    const auto before = report.models_sent + report.training_rows_sent + report.jobs_sent + report.audit_sent;
    send_models(pg, catalogue, station, report);
    send_jobs(pg, catalogue.database(), station, report);
    send_audit(pg, catalogue.database(), station, report);
    if (report.models_sent + report.training_rows_sent + report.jobs_sent + report.audit_sent > before)
        say("station tables sent: " + std::to_string(report.models_sent) + " model rows, " +
            std::to_string(report.training_rows_sent) + " training-set rows, " + std::to_string(report.jobs_sent) +
            " job rows, " + std::to_string(report.audit_sent) + " audit rows");
}

// Best effort, on a handle of its own (the pass's may be what failed). A short busy timeout: the pass
// has failed already, and a catalogue locked by another writer should not hold its caller twice.
void record_error(const fs::path& data_dir, const std::string& message) {
    try {
        CatalogueOptions o;
        o.busy_timeout_ms = 1000;
        Catalogue catalogue(data_dir, o);
        set_state(catalogue.database(), "last_error", message);
        set_state(catalogue.database(), "last_error_ms", std::to_string(wall_ms()));
    } catch (...) {
    }
}


template <typename F>
auto one_line_errors(F&& body) {
    try {
        return body();
    } catch (const Error& e) {
        throw Error(e.code(), one_line(e.what()));
    }
}

}  // namespace

fs::path fleet_config_path(const fs::path& data_dir) { return data_dir / "fleet.json"; }

FleetConfig load_fleet_config(const fs::path& data_dir) {
    const auto path = fleet_config_path(data_dir);
    std::ifstream in(path);
    if (!in) throw_error(ErrorCode::kNotFound, "this station has not joined a fleet (no " + path.string() + ")");
    const auto j = nlohmann::json::parse(in, nullptr, false);
    if (j.is_discarded() || !j.is_object()) throw_error(ErrorCode::kCorrupt, path.string() + " is not a JSON object");
    FleetConfig c;
    c.central = j.value("central", "");
    c.store = j.value("store", "");
    c.bucket = j.value("bucket", "facestation");
    c.station = j.value("station", "");
    c.secrets = j.value("secrets", std::vector<std::string>{});
    return c;
}

void join_fleet(const fs::path& data_dir, const FleetConfig& config) {
    if (config.station.empty()) throw_error(ErrorCode::kInvalidArgument, "the station needs a name (--station)");
    if (config.station == "central")
        throw_error(ErrorCode::kInvalidArgument, "'central' is the centre's own name: choose another --station");
    if (config.store.rfind("http://", 0) != 0 && config.store.rfind("https://", 0) != 0)
        throw_error(ErrorCode::kInvalidArgument, "--store must be an http:// or https:// URL");
    reject_password_in_url(config.central);
    { Catalogue check(data_dir); }  // the station's catalogue exists and is migrated (the outbox)
    apply_secrets(config);
    one_line_errors([&] {
        CentralCatalogue::open(config.central, CentralOptions{config.station, 10, kCentralSchemaVersion});
        object_store(config).ensure_bucket();
    });
    nlohmann::json j{{"central", config.central},
                     {"store", config.store},
                     {"bucket", config.bucket},
                     {"station", config.station},
                     {"secrets", config.secrets}};
    write_file_atomically(fleet_config_path(data_dir), j.dump(2) + "\n");
}

FleetStatus fleet_status(const fs::path& data_dir) {
    FleetStatus s;
    if (fs::exists(fleet_config_path(data_dir))) {
        s.config = load_fleet_config(data_dir);
        s.joined = true;
    }
    Catalogue catalogue(data_dir);  // an older catalogue gets its outbox (and its backlog, from now on)
    auto& db = catalogue.database();
    auto q = db.prepare(
        "SELECT count(*), min(changed_ms), coalesce((SELECT sum(r.size) FROM raw_files r WHERE r.sha256 IN "
        "(SELECT cf.sha256 FROM capture_files cf JOIN captures c ON c.id = cf.capture_id JOIN sessions se ON "
        "se.id = c.session_id JOIN fleet_outbox o ON o.subject_id = se.subject_id WHERE o.synced_generation < "
        "o.generation)), 0) FROM fleet_outbox WHERE synced_generation < generation");
    q.step();
    s.backlog_subjects = q.int64(0);
    if (!q.is_null(1)) s.lag_ms = wall_ms() - q.int64(1);
    s.backlog_bytes = q.int64(2);
    s.backlog_tombstones = db.query_int("SELECT count(*) FROM fleet_tombstones WHERE sent_ms IS NULL");
    auto audit = db.prepare("SELECT count(*) FROM audit_log WHERE id > ?");
    audit.bind(1, static_cast<std::int64_t>(std::stoll(state(db, "audit_sent_id").value_or("0"))));  // send_audit's high-water mark
    audit.step();
    s.backlog_audit_rows = audit.int64(0);
    if (auto v = state(db, "last_success_ms")) s.last_success_ms = std::stoll(*v);
    if (auto v = state(db, "last_error")) s.last_error = *v;
    if (auto v = state(db, "last_error_ms")) s.last_error_ms = std::stoll(*v);
    return s;
}

SyncReport sync_once(const fs::path& data_dir, const SyncOptions& options) {
    SyncReport report;
    const auto say = [&](const std::string& line) {
        if (options.progress) options.progress(line);
    };
    const auto config = load_fleet_config(data_dir);
    try {
        { Catalogue migrate(data_dir); }
        apply_secrets(config);
        const auto store = object_store(config);
        // Opening through CentralCatalogue migrates the centre if this build is newer.
        { CentralCatalogue::open(config.central, CentralOptions{config.station, 10, kCentralSchemaVersion}); }
        Central pg(config.central);
        // The station's catalogue for the whole pass: its repository API, and its connection for the
        // outbox, the fleet_state rows and the generic reads.
        Catalogue catalogue(data_dir, as_fleet(config));
        auto& db = catalogue.database();
        const auto mark_sent = [&](std::int64_t subject) {
            db.prepare("UPDATE fleet_tombstones SET sent_ms = ? WHERE subject_id = ?").bind(1, wall_ms()).bind(2, subject).run();
        };
        // 0. Results of this station's pool jobs in, before the outbox is read: they go up this pass.
        auto queue = FleetJobQueue::open(config.central, config.station);
        report.results_applied = apply_job_results(catalogue, config, store, queue, say);
        // 1. Tombstones out.
        std::vector<Tombstone> tombstones;
        {
            auto q = db.prepare("SELECT subject_id, erased_ms FROM fleet_tombstones WHERE sent_ms IS NULL ORDER BY erased_ms");
            while (q.step()) tombstones.push_back({q.int64(0), q.int64(1)});
        }
        for (const auto& t : tombstones) {
            send_tombstone(pg, store, queue, config.station, t);
            mark_sent(t.subject_id);
            ++report.tombstones_sent;
            say("erasure of subject " + std::to_string(t.subject_id) + " sent");
        }
        // 2. Pending subjects out, oldest change first.
        std::vector<std::int64_t> pending;
        {
            auto q = db.prepare("SELECT subject_id FROM fleet_outbox WHERE synced_generation < generation ORDER BY changed_ms");
            while (q.step()) pending.push_back(q.int64(0));
        }
        for (const auto subject : pending) {
            auto snap = read_subject(catalogue, subject);
            if (snap.rows["subjects"].empty()) continue;  // erased meanwhile: its tombstone goes next pass
            if (!snap.fleet_copy) {
                // Objects first: a row at the centre always has its object. Present means in the
                // bucket's listing with its size: an object an interrupted PUT left out of the index
                // (readable by HEAD) goes again, and so does a truncated one.
                for (const auto& [sha, size] : snap.files) {
                    const auto key = ObjectStore::key_of(sha);
                    if (const auto listed = store.listed_object(key); listed && listed->size == static_cast<std::size_t>(size))
                        continue;
                    // FileStore::get verifies the bytes against the hash.
                    store.put_object(key, catalogue.files().get(sha));
                    ++report.objects_sent;
                    report.bytes_sent += size;
                }
                pg.transaction([&] { write_subject(pg, config.station, subject, snap); });
            }
            db.prepare("UPDATE fleet_outbox SET synced_generation = ?, synced_ms = ? WHERE subject_id = ?")
                .bind(1, snap.generation)
                .bind(2, wall_ms())
                .bind(3, subject)
                .run();
            ++report.subjects_sent;
            say("subject " + std::to_string(subject) + " sent (" + std::to_string(snap.files.size()) + " files)");
        }
        // 2b. The station-level tables: models, training sets, jobs, the audit log.
        send_station_tables(pg, catalogue, config.station, report, say);
        // 3. Other stations' tombstones in: our copies of their subjects (provenance fleet_origin).
        const auto last = std::stoll(state(db, "last_tombstone_seq").value_or("0"));
        const auto r = pg.exec(
            "SELECT seq, station, subject_id FROM fleet_tombstones WHERE seq > $1 AND station <> $2 ORDER BY seq",
            {integer(last), text(config.station)});
        std::int64_t seen = last;
        std::vector<std::int64_t> applied_here;
        for (const auto& row : r) {
            seen = std::stoll(row[0].c_str());
            const auto origin = nlohmann::json{{"station", row[1].c_str()}, {"id", std::stoll(row[2].c_str())}};
            auto q = db.prepare("SELECT id, provenance FROM subjects WHERE provenance LIKE '%fleet_origin%'");
            while (q.step()) {
                const auto p = nlohmann::json::parse(q.text(1), nullptr, false);
                if (!p.is_discarded() && p.contains("fleet_origin") && p["fleet_origin"] == origin)
                    applied_here.push_back(q.int64(0));
            }
        }
        // A crash while they are erased: the next pass finds them again from the pending mark.
        set_state(db, "pending_tombstone_seq", std::to_string(seen));
        for (const auto id : applied_here) {
            catalogue.maintenance().erase_subject(SubjectId{id});
            ++report.tombstones_applied;
            say("subject " + std::to_string(id) + " erased: its origin was erased");
        }
        // Our own copies' tombstones are not ours to send.
        for (const auto id : applied_here) mark_sent(id);
        set_state(db, "last_tombstone_seq", state(db, "pending_tombstone_seq").value_or("0"));
        set_state(db, "last_success_ms", std::to_string(wall_ms()));
        db.exec("DELETE FROM fleet_state WHERE key IN ('last_error', 'last_error_ms')");
    } catch (const Error& e) {
        const auto message = one_line(e.what());
        record_error(data_dir, message);
        throw Error(e.code(), message);
    } catch (const std::exception& e) {
        record_error(data_dir, e.what());
        throw_error(ErrorCode::kIo, e.what());
    }
    return report;
}

}  // namespace facestation::fleet

namespace facestation::fleet {

namespace {
std::vector<CentralSubject> query_subjects(const std::string& central, const std::vector<std::string>& secrets,
                                           const std::string& where, const std::vector<Param>& params) {
    FleetConfig c;
    c.secrets = secrets;
    apply_secrets(c);
    return one_line_errors([&] {
        Central pg(central);
        const auto r = pg.exec(
            "SELECT s.station, s.id, s.pseudonym, s.kind, s.created_ms, "
            "(SELECT count(*) FROM sessions se WHERE se.station = s.station AND se.subject_id = s.id), "
            "(SELECT count(*) FROM captures c JOIN sessions se ON se.station = c.station AND se.id = c.session_id "
            " WHERE se.station = s.station AND se.subject_id = s.id), "
            "(SELECT count(*) FROM captures c JOIN sessions se ON se.station = c.station AND se.id = c.session_id "
            " WHERE se.station = s.station AND se.subject_id = s.id AND c.verdict = 'accepted'), "
            "(SELECT count(*) FROM displacements d WHERE d.station = s.station AND d.subject_id = s.id) "
            "FROM subjects s " + where + " ORDER BY s.station, s.id",
            params);
        std::vector<CentralSubject> out;
        for (const auto& row : r) {
            const auto v = [&](int c) { return std::string(row[c].c_str()); };
            out.push_back({v(0), std::stoll(v(1)), v(2), v(3), std::stoll(v(4)), std::stoll(v(5)), std::stoll(v(6)),
                           std::stoll(v(7)), std::stoll(v(8))});
        }
        return out;
    });
}
}  // namespace

std::vector<CentralSubject> central_subjects(const std::string& central, const std::vector<std::string>& secrets) {
    return query_subjects(central, secrets, "", {});
}

CentralSubject central_subject(const std::string& central, const std::vector<std::string>& secrets,
                               const std::string& key) {
    const auto slash = key.find('/');
    std::vector<CentralSubject> found;
    if (slash != std::string::npos && key.find_first_not_of("0123456789", slash + 1) == std::string::npos &&
        slash + 1 < key.size())
        found = query_subjects(central, secrets, "WHERE s.station = $1 AND s.id = $2",
                               {text(key.substr(0, slash)), integer(std::stoll(key.substr(slash + 1)))});
    else
        found = query_subjects(central, secrets, "WHERE s.pseudonym = $1", {text(key)});
    if (found.empty()) throw_error(ErrorCode::kNotFound, "no subject " + key + " at the centre");
    return found.front();
}

}  // namespace facestation::fleet
