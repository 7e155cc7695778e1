// Migrations of the catalogue schema. Version 1 is the first released schema (subjects to
// displacement matrices); version 2 adds provenance to displacement matrices, models, the job
// queue and the audit log; version 3 the kind of a subject and the purpose of a model; version 4
// what an automatic landmark fit adds to a landmark set (its model, confidences, review state);
// version 5 the fleet outbox (fleet_sync.h); version 6 ids that are never reused. Never edit a
// released step: add the next one.
#include "schema.h"

#include <algorithm>
#include <string>
#include <vector>

#include "facestation/core/error.h"
#include "facestation/storage/catalogue.h"
#include "facestation/storage/records.h"

namespace facestation::storage::detail {

namespace {

constexpr const char* kVersion1 = R"sql(
CREATE TABLE subjects(
  id INTEGER PRIMARY KEY AUTOINCREMENT,  -- AUTOINCREMENT: an erased subject's id is never reused
  pseudonym TEXT NOT NULL UNIQUE,
  display_name TEXT,
  created_ms INTEGER NOT NULL);
CREATE TABLE consents(
  id INTEGER PRIMARY KEY,
  subject_id INTEGER NOT NULL REFERENCES subjects(id) ON DELETE CASCADE,
  purposes TEXT NOT NULL,
  given_ms INTEGER NOT NULL,
  operator TEXT NOT NULL,
  withdrawn_ms INTEGER,
  withdrawn_by TEXT);
CREATE INDEX consents_subject ON consents(subject_id);
CREATE TABLE sessions(
  id INTEGER PRIMARY KEY,
  subject_id INTEGER NOT NULL REFERENCES subjects(id) ON DELETE CASCADE,
  station TEXT NOT NULL,
  operator TEXT NOT NULL,
  mode TEXT NOT NULL CHECK(mode IN ('kiosk','operator')),
  state TEXT NOT NULL CHECK(state IN ('open','completed','aborted')),
  started_ms INTEGER NOT NULL,
  ended_ms INTEGER);
CREATE INDEX sessions_subject ON sessions(subject_id);
CREATE TABLE captures(
  id INTEGER PRIMARY KEY,
  session_id INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  pose TEXT NOT NULL,
  attempt INTEGER NOT NULL,
  device_serials TEXT NOT NULL,
  settings TEXT NOT NULL,
  captured_ms INTEGER NOT NULL,
  quality TEXT NOT NULL,
  verdict TEXT NOT NULL CHECK(verdict IN ('pending','accepted','rejected')),
  verdict_reason TEXT NOT NULL DEFAULT '',
  UNIQUE(session_id, pose, attempt));
CREATE TABLE raw_files(
  sha256 TEXT PRIMARY KEY,
  size INTEGER NOT NULL,
  kind TEXT NOT NULL,
  created_ms INTEGER NOT NULL) WITHOUT ROWID;
CREATE TABLE capture_files(
  capture_id INTEGER NOT NULL REFERENCES captures(id) ON DELETE CASCADE,
  role TEXT NOT NULL,
  sha256 TEXT NOT NULL REFERENCES raw_files(sha256),
  PRIMARY KEY(capture_id, role)) WITHOUT ROWID;
CREATE INDEX capture_files_sha256 ON capture_files(sha256);
CREATE TABLE landmark_sets(
  id INTEGER PRIMARY KEY,
  capture_id INTEGER NOT NULL REFERENCES captures(id) ON DELETE CASCADE,
  source TEXT NOT NULL CHECK(source IN ('manual','auto','simulated')),
  author TEXT NOT NULL,
  created_ms INTEGER NOT NULL);
CREATE INDEX landmark_sets_capture ON landmark_sets(capture_id);
CREATE TABLE landmarks(
  set_id INTEGER NOT NULL REFERENCES landmark_sets(id) ON DELETE CASCADE,
  idx INTEGER NOT NULL,
  name TEXT NOT NULL,
  x REAL NOT NULL, y REAL NOT NULL, z REAL NOT NULL,
  PRIMARY KEY(set_id, idx)) WITHOUT ROWID;
CREATE TABLE mesh_topologies(
  id INTEGER PRIMARY KEY,
  sha256 TEXT NOT NULL UNIQUE,
  triangle_count INTEGER NOT NULL,
  blob BLOB NOT NULL);
CREATE TABLE meshes(
  id INTEGER PRIMARY KEY,
  capture_id INTEGER NOT NULL REFERENCES captures(id) ON DELETE CASCADE,
  level INTEGER NOT NULL,
  vertex_count INTEGER NOT NULL,
  topology_id INTEGER NOT NULL REFERENCES mesh_topologies(id),
  vertices BLOB NOT NULL,
  created_ms INTEGER NOT NULL,
  UNIQUE(capture_id, level));
CREATE INDEX meshes_topology ON meshes(topology_id);
CREATE TABLE displacements(
  id INTEGER PRIMARY KEY,
  subject_id INTEGER NOT NULL REFERENCES subjects(id) ON DELETE CASCADE,
  pose TEXT NOT NULL,
  capture_id INTEGER REFERENCES captures(id) ON DELETE SET NULL,
  rows INTEGER NOT NULL,
  blob BLOB NOT NULL,
  created_ms INTEGER NOT NULL,
  UNIQUE(subject_id, pose));
CREATE INDEX displacements_capture ON displacements(capture_id);
)sql";

constexpr const char* kVersion2 = R"sql(
ALTER TABLE displacements ADD COLUMN provenance TEXT NOT NULL DEFAULT 'own'
  CHECK(provenance IN ('own','base','transfer'));
ALTER TABLE displacements ADD COLUMN provenance_detail TEXT NOT NULL DEFAULT '';
CREATE TABLE models(
  id INTEGER PRIMARY KEY,
  kind TEXT NOT NULL CHECK(kind IN ('average_face','pca')),
  name TEXT NOT NULL,
  created_ms INTEGER NOT NULL,
  stale INTEGER NOT NULL DEFAULT 0,
  blob BLOB NOT NULL);
CREATE TABLE model_training_set(
  model_id INTEGER NOT NULL REFERENCES models(id) ON DELETE CASCADE,
  subject_id INTEGER NOT NULL REFERENCES subjects(id) ON DELETE CASCADE,
  PRIMARY KEY(model_id, subject_id)) WITHOUT ROWID;
CREATE INDEX model_training_set_subject ON model_training_set(subject_id);
CREATE TABLE jobs(
  id INTEGER PRIMARY KEY,
  kind TEXT NOT NULL,
  subject_id INTEGER REFERENCES subjects(id) ON DELETE CASCADE,
  capture_id INTEGER REFERENCES captures(id) ON DELETE CASCADE,
  state TEXT NOT NULL CHECK(state IN ('queued','running','done','failed')),
  attempts INTEGER NOT NULL DEFAULT 0,
  last_error TEXT NOT NULL DEFAULT '',
  created_ms INTEGER NOT NULL,
  updated_ms INTEGER NOT NULL);
CREATE INDEX jobs_state ON jobs(state, id);
CREATE INDEX jobs_subject ON jobs(subject_id);
CREATE INDEX jobs_capture ON jobs(capture_id);
CREATE TABLE audit_log(
  id INTEGER PRIMARY KEY,
  time_ms INTEGER NOT NULL,
  actor TEXT NOT NULL,
  action TEXT NOT NULL,
  target_kind TEXT NOT NULL,
  target_id INTEGER NOT NULL,
  detail TEXT NOT NULL DEFAULT '{}');
)sql";

// Version 3: where a subject's face came from (scanned, reconstructed from a photo, artificial) and
// what a model is for, with the format version of its blob.
constexpr const char* kVersion3 = R"sql(
ALTER TABLE subjects ADD COLUMN kind TEXT NOT NULL DEFAULT 'scanned'
  CHECK(kind IN ('scanned','reconstructed','artificial'));
ALTER TABLE subjects ADD COLUMN provenance TEXT NOT NULL DEFAULT '{}';
ALTER TABLE models ADD COLUMN purpose TEXT NOT NULL DEFAULT '';
ALTER TABLE models ADD COLUMN format_version INTEGER NOT NULL DEFAULT 1;
)sql";

// Version 4: automatic landmarks. A set placed by a landmarks model names it (SET NULL when
// the model row goes: the positions stay valid), keeps the fit's confidences and whether an operator
// must review, or has reviewed, it. Sets written before have no confidences and need no review.
constexpr const char* kVersion4 = R"sql(
ALTER TABLE landmark_sets ADD COLUMN model_id INTEGER REFERENCES models(id) ON DELETE SET NULL;
ALTER TABLE landmark_sets ADD COLUMN overall_confidence REAL;
ALTER TABLE landmark_sets ADD COLUMN review TEXT NOT NULL DEFAULT 'none'
  CHECK(review IN ('none','needed','reviewed'));
ALTER TABLE landmark_sets ADD COLUMN review_reasons TEXT NOT NULL DEFAULT '';
CREATE INDEX landmark_sets_model ON landmark_sets(model_id);
ALTER TABLE landmarks ADD COLUMN confidence REAL;
)sql";

// Version 5: the fleet outbox, station-local bookkeeping (not catalogue concepts; the tables are
// named fleet_*). Triggers enqueue a subject in the same transaction as any write to its rows, so
// a write the catalogue acknowledged cannot be missed by the uploader whatever code path made it,
// and erasing a subject leaves a tombstone (its id and the time: no personal data). A station that
// never joins a fleet pays one small upsert per write. `generation` counts changes;
// `synced_generation` is the last one the centre has; `changed_ms` is the first unsent change. The
// triggers that fill the outbox are generated (fleet_outbox_triggers, below).
// Self-contained so that it can be renumbered when merged after other steps.
constexpr const char* kVersion5 = R"sql(
CREATE TABLE fleet_outbox(
  subject_id INTEGER PRIMARY KEY,
  generation INTEGER NOT NULL DEFAULT 1,
  synced_generation INTEGER NOT NULL DEFAULT 0,
  changed_ms INTEGER NOT NULL,
  synced_ms INTEGER);
CREATE TABLE fleet_tombstones(
  subject_id INTEGER PRIMARY KEY,
  erased_ms INTEGER NOT NULL,
  sent_ms INTEGER);
CREATE TABLE fleet_state(key TEXT PRIMARY KEY, value TEXT NOT NULL) WITHOUT ROWID;
CREATE TRIGGER fleet_subjects_delete AFTER DELETE ON subjects BEGIN
  DELETE FROM fleet_outbox WHERE subject_id = OLD.id;
  INSERT OR REPLACE INTO fleet_tombstones(subject_id, erased_ms) VALUES (OLD.id, CAST((julianday('now') - 2440587.5) * 86400000 AS INTEGER));
END;
)sql";

// Version 5's outbox triggers: one per table and kind of write, differing only in how the written row
// names its subject. Landmarks go in with their set, in its transaction, so the set's trigger covers
// them; a review (set_landmark_review) updates the set, so it travels too; capture files are only
// ever inserted.
std::string fleet_outbox_triggers() {
    constexpr const char* kViaSession = "(SELECT subject_id FROM sessions WHERE id = NEW.session_id)";
    constexpr const char* kViaCapture =
        "(SELECT s.subject_id FROM captures c JOIN sessions s ON s.id = c.session_id WHERE c.id = NEW.capture_id)";
    struct Source {
        const char* table;
        const char* subject;
        bool updates;
    };
    constexpr Source kSources[] = {{"subjects", "NEW.id", true},           {"consents", "NEW.subject_id", true},
                                   {"sessions", "NEW.subject_id", true},   {"captures", kViaSession, true},
                                   {"capture_files", kViaCapture, false},  {"landmark_sets", kViaCapture, true},
                                   {"meshes", kViaCapture, true},          {"displacements", "NEW.subject_id", true}};
    std::string sql;
    for (const Source& source : kSources) {
        for (const std::string event : {"INSERT", "UPDATE"}) {
            if (event == "UPDATE" && !source.updates) continue;
            const std::string subject = source.subject;
            sql += "CREATE TRIGGER fleet_" + std::string(source.table) + (event == "INSERT" ? "_insert" : "_update") +
                   " AFTER " + event + " ON " + source.table + " BEGIN\n"
                   "  INSERT INTO fleet_outbox(subject_id, changed_ms) SELECT " + subject +
                   ", CAST((julianday('now') - 2440587.5) * 86400000 AS INTEGER) WHERE " + subject + " IS NOT NULL\n"
                   "    ON CONFLICT(subject_id) DO UPDATE SET generation = generation + 1,\n"
                   "      changed_ms = CASE WHEN synced_generation >= generation THEN excluded.changed_ms ELSE changed_ms END;\n"
                   "END;\n";
        }
    }
    return sql;
}

// Version 6: ids are never given twice. Without AUTOINCREMENT SQLite hands out max(id) + 1, so after
// an erasure the next person's capture, session or consent got the erased person's id, and the audit
// log, which keeps ids after the rows are gone, mixed the two. SQLite can only add AUTOINCREMENT by
// rebuilding a table: each is copied into a new table whose stored definition differs only in
// AUTOINCREMENT, and its high-water mark is set to the largest id the table or the audit log ever
// named. No column changes: the fleet's centre mirrors these tables.
constexpr const char* kVersion6 = "";

void rebuild_with_autoincrement(Database& db) {
    // Triggers name the tables being rebuilt: they go first and are made again at the end.
    std::vector<std::string> triggers;
    {
        auto st = db.prepare("SELECT name FROM sqlite_master WHERE type = 'trigger' AND substr(name, 1, 6) = 'fleet_' "
                             "AND name <> 'fleet_subjects_delete'");
        while (st.step()) triggers.push_back(st.text(0));
    }
    for (const auto& t : triggers) db.exec(("DROP TRIGGER " + t).c_str());
    struct Table {
        const char* name;
        const char* audit_max;  // the largest id of this table the audit log names
    };
    constexpr Table kTables[] = {
        {"consents", "SELECT max(CAST(json_extract(detail, '$.consent') AS INTEGER)) FROM audit_log WHERE action = 'consent.record'"},
        {"sessions", "SELECT max(target_id) FROM audit_log WHERE target_kind = 'session'"},
        {"captures", "SELECT max(target_id) FROM audit_log WHERE target_kind = 'capture'"},
        {"landmark_sets", "SELECT max(CAST(json_extract(detail, '$.set') AS INTEGER)) FROM audit_log WHERE action = 'landmarks.review'"},
        {"mesh_topologies", nullptr},
        {"meshes", nullptr},
        {"displacements", nullptr},
        {"models", "SELECT max(target_id) FROM audit_log WHERE target_kind = 'model'"},
        {"jobs", "SELECT max(target_id) FROM audit_log WHERE target_kind = 'job'"},
        {"audit_log", nullptr},
    };
    for (const Table& t : kTables) {
        const std::string name = t.name;
        std::string sql, indexes;
        {
            auto st = db.prepare("SELECT sql FROM sqlite_master WHERE type = 'table' AND name = ?");
            st.bind(1, name);
            if (!st.step()) throw_error(ErrorCode::kCorrupt, "schema 6: table " + name + " is missing");
            sql = st.text(0);
        }
        const std::string head = "CREATE TABLE " + name + "(", key = "id INTEGER PRIMARY KEY,";
        if (sql.rfind(head, 0) != 0 || sql.find(key) == std::string::npos)
            throw_error(ErrorCode::kCorrupt, "schema 6: unexpected definition of table " + name);
        sql.replace(sql.find(key), key.size(), "id INTEGER PRIMARY KEY AUTOINCREMENT,");
        sql.replace(0, head.size(), "CREATE TABLE new_" + name + "(");
        std::vector<std::string> index_sql;
        {
            auto st = db.prepare("SELECT sql FROM sqlite_master WHERE type = 'index' AND tbl_name = ? AND sql IS NOT NULL");
            st.bind(1, name);
            while (st.step()) index_sql.push_back(st.text(0));
        }
        db.exec(sql.c_str());
        db.exec(("INSERT INTO new_" + name + " SELECT * FROM " + name).c_str());
        db.exec(("DROP TABLE " + name).c_str());
        db.exec(("ALTER TABLE new_" + name + " RENAME TO " + name).c_str());
        for (const auto& i : index_sql) db.exec(i.c_str());
        std::int64_t high = db.query_int(("SELECT coalesce(max(id), 0) FROM " + name).c_str());
        if (t.audit_max) high = std::max<std::int64_t>(high, db.query_int((std::string("SELECT coalesce((") + t.audit_max + "), 0)").c_str()));
        db.exec(("DELETE FROM sqlite_sequence WHERE name = '" + name + "'").c_str());
        db.exec(("INSERT INTO sqlite_sequence(name, seq) VALUES ('" + name + "', " + std::to_string(high) + ")").c_str());
    }
    // Subjects had AUTOINCREMENT from the start; their mark still learns from the audit log.
    db.exec("UPDATE sqlite_sequence SET seq = max(seq, coalesce((SELECT max(target_id) FROM audit_log WHERE target_kind = 'subject'), 0)) "
            "WHERE name = 'subjects'");
    if (!triggers.empty()) db.exec(fleet_outbox_triggers().c_str());
}

struct Step {
    int version;
    const char* sql;
    std::string (*generated_sql)() = nullptr;  // run after sql, in the same transaction
    void (*rebuild)(Database&) = nullptr;      // run last, with foreign keys off (a table rebuild)
};
constexpr Step kSteps[] = {{1, kVersion1}, {2, kVersion2}, {3, kVersion3}, {4, kVersion4}, {5, kVersion5, fleet_outbox_triggers},
                           {6, kVersion6, nullptr, rebuild_with_autoincrement}};

}  // namespace

void migrate(Database& db, int target, const std::string& actor) {
    static_assert(sizeof(kSteps) / sizeof(kSteps[0]) == kSchemaVersion, "one step per schema version");
    const auto current = db.query_int("PRAGMA user_version");
    if (current > kSchemaVersion)
        throw_error(ErrorCode::kUnsupported, "catalogue " + db.path().string() + " has schema version " +
                                                 std::to_string(current) + ", newer than this build (" +
                                                 std::to_string(kSchemaVersion) + ")");
    // Up to date: no write lock at all, so that opening a reader never queues behind the writer.
    if (current >= target) return;
    for (const Step& step : kSteps) {
        if (step.version > target) break;
        if (step.version <= current) continue;
        // A rebuild drops tables that others reference: with foreign keys on, the drop would delete
        // the referencing rows. The pragma has no effect inside a transaction, so it is set outside.
        if (step.rebuild) {
            db.exec("PRAGMA foreign_keys = OFF");
            db.exec("PRAGMA legacy_alter_table = ON");
        }
        struct Restore {
            Database& db;
            bool on;
            ~Restore() {
                if (!on) return;
                try {
                    db.exec("PRAGMA legacy_alter_table = OFF");
                    db.exec("PRAGMA foreign_keys = ON");
                } catch (...) {
                }
            }
        } restore{db, step.rebuild != nullptr};
        int depth = 0;
        Transaction tx(db, Transaction::Kind::kWrite, depth);
        // Re-read under the write lock: another process may have migrated meanwhile.
        if (db.query_int("PRAGMA user_version") >= step.version) continue;
        db.exec(step.sql);
        if (step.generated_sql) db.exec(step.generated_sql().c_str());
        if (step.rebuild) {
            step.rebuild(db);
            auto st = db.prepare("PRAGMA foreign_key_check");
            if (st.step()) throw_error(ErrorCode::kCorrupt, "schema " + std::to_string(step.version) + ": a row of " + st.text(0) +
                                                                " refers to a missing row of " + st.text(2));
        }
        const std::string set_version = "PRAGMA user_version = " + std::to_string(step.version);
        db.exec(set_version.c_str());
        if (step.version >= 2) {
            auto st = db.prepare(
                "INSERT INTO audit_log(time_ms, actor, action, target_kind, target_id, detail) "
                "VALUES (?, ?, 'schema.migrate', 'catalogue', 0, ?)");
            st.bind(1, now_ms()).bind(2, actor).bind(3, "{\"to\":" + std::to_string(step.version) + "}").run();
        }
        tx.commit();
    }
}

}  // namespace facestation::storage::detail
