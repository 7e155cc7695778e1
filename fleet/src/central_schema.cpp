// Migrations of the central catalogue (PostgreSQL 15), one per row of schema_migrations, like the
// station's PRAGMA user_version steps (schema.cpp). The tables are the station's concepts
// (schema_concepts.h) with the `station` that produced each row: a row's key is (station, its id on
// that station), so rows from many stations never collide and an upload is idempotent by that key.
// Content-addressed rows (raw_files) are keyed by their hash alone. Types: INTEGER -> bigint,
// REAL -> double precision, TEXT -> text, BLOB -> bytea. Never edit a released step: add the next one.
#include "central_schema.h"

namespace facestation::fleet::detail {

namespace {

// Version 1: the station's schema at its version 3, per station.
constexpr const char* kCentral1 = R"sql(
CREATE SEQUENCE central_ids;
CREATE TABLE subjects(
  station text NOT NULL,
  id bigint NOT NULL,
  pseudonym text NOT NULL,
  display_name text,
  created_ms bigint NOT NULL,
  kind text NOT NULL DEFAULT 'scanned' CHECK(kind IN ('scanned','reconstructed','artificial')),
  provenance text NOT NULL DEFAULT '{}',
  PRIMARY KEY(station, id),
  UNIQUE(station, pseudonym));
CREATE TABLE consents(
  station text NOT NULL,
  id bigint NOT NULL,
  subject_id bigint NOT NULL,
  purposes text NOT NULL,
  given_ms bigint NOT NULL,
  operator text NOT NULL,
  withdrawn_ms bigint,
  withdrawn_by text,
  PRIMARY KEY(station, id),
  FOREIGN KEY(station, subject_id) REFERENCES subjects(station, id) ON DELETE CASCADE);
CREATE INDEX consents_subject ON consents(station, subject_id);
CREATE TABLE sessions(
  id bigint NOT NULL,
  subject_id bigint NOT NULL,
  station text NOT NULL,
  operator text NOT NULL,
  mode text NOT NULL CHECK(mode IN ('kiosk','operator')),
  state text NOT NULL CHECK(state IN ('open','completed','aborted')),
  started_ms bigint NOT NULL,
  ended_ms bigint,
  PRIMARY KEY(station, id),
  FOREIGN KEY(station, subject_id) REFERENCES subjects(station, id) ON DELETE CASCADE);
CREATE INDEX sessions_subject ON sessions(station, subject_id);
CREATE TABLE captures(
  station text NOT NULL,
  id bigint NOT NULL,
  session_id bigint NOT NULL,
  pose text NOT NULL,
  attempt bigint NOT NULL,
  device_serials text NOT NULL,
  settings text NOT NULL,
  captured_ms bigint NOT NULL,
  quality text NOT NULL,
  verdict text NOT NULL CHECK(verdict IN ('pending','accepted','rejected')),
  verdict_reason text NOT NULL DEFAULT '',
  PRIMARY KEY(station, id),
  UNIQUE(station, session_id, pose, attempt),
  FOREIGN KEY(station, session_id) REFERENCES sessions(station, id) ON DELETE CASCADE);
CREATE TABLE raw_files(
  sha256 text PRIMARY KEY CHECK(sha256 ~ '^[0-9a-f]{64}$'),
  station text NOT NULL,
  size bigint NOT NULL,
  kind text NOT NULL,
  created_ms bigint NOT NULL);
CREATE TABLE capture_files(
  station text NOT NULL,
  capture_id bigint NOT NULL,
  role text NOT NULL,
  sha256 text NOT NULL REFERENCES raw_files(sha256),
  PRIMARY KEY(station, capture_id, role),
  FOREIGN KEY(station, capture_id) REFERENCES captures(station, id) ON DELETE CASCADE);
CREATE INDEX capture_files_sha256 ON capture_files(sha256);
CREATE TABLE landmark_sets(
  station text NOT NULL,
  id bigint NOT NULL,
  capture_id bigint NOT NULL,
  source text NOT NULL CHECK(source IN ('manual','auto','simulated')),
  author text NOT NULL,
  created_ms bigint NOT NULL,
  PRIMARY KEY(station, id),
  FOREIGN KEY(station, capture_id) REFERENCES captures(station, id) ON DELETE CASCADE);
CREATE INDEX landmark_sets_capture ON landmark_sets(station, capture_id);
CREATE TABLE landmarks(
  station text NOT NULL,
  set_id bigint NOT NULL,
  idx bigint NOT NULL,
  name text NOT NULL,
  x double precision NOT NULL, y double precision NOT NULL, z double precision NOT NULL,
  PRIMARY KEY(station, set_id, idx),
  FOREIGN KEY(station, set_id) REFERENCES landmark_sets(station, id) ON DELETE CASCADE);
CREATE TABLE mesh_topologies(
  station text NOT NULL,
  id bigint NOT NULL,
  sha256 text NOT NULL,
  triangle_count bigint NOT NULL,
  blob bytea NOT NULL,
  PRIMARY KEY(station, id),
  UNIQUE(station, sha256));
CREATE TABLE meshes(
  station text NOT NULL,
  id bigint NOT NULL,
  capture_id bigint NOT NULL,
  level bigint NOT NULL,
  vertex_count bigint NOT NULL,
  topology_id bigint NOT NULL,
  vertices bytea NOT NULL,
  created_ms bigint NOT NULL,
  PRIMARY KEY(station, id),
  UNIQUE(station, capture_id, level),
  FOREIGN KEY(station, capture_id) REFERENCES captures(station, id) ON DELETE CASCADE,
  FOREIGN KEY(station, topology_id) REFERENCES mesh_topologies(station, id));
CREATE INDEX meshes_topology ON meshes(station, topology_id);
CREATE TABLE displacements(
  station text NOT NULL,
  id bigint NOT NULL,
  subject_id bigint NOT NULL,
  pose text NOT NULL,
  capture_id bigint,
  rows bigint NOT NULL,
  blob bytea NOT NULL,
  created_ms bigint NOT NULL,
  provenance text NOT NULL DEFAULT 'own' CHECK(provenance IN ('own','base','transfer')),
  provenance_detail text NOT NULL DEFAULT '',
  PRIMARY KEY(station, id),
  UNIQUE(station, subject_id, pose),
  FOREIGN KEY(station, subject_id) REFERENCES subjects(station, id) ON DELETE CASCADE,
  -- PostgreSQL 15's column list: only capture_id becomes NULL, the station stays.
  FOREIGN KEY(station, capture_id) REFERENCES captures(station, id) ON DELETE SET NULL (capture_id));
CREATE INDEX displacements_capture ON displacements(station, capture_id);
CREATE TABLE models(
  station text NOT NULL,
  id bigint NOT NULL,
  kind text NOT NULL CHECK(kind IN ('average_face','pca')),
  name text NOT NULL,
  created_ms bigint NOT NULL,
  stale bigint NOT NULL DEFAULT 0,
  blob bytea NOT NULL,
  purpose text NOT NULL DEFAULT '',
  format_version bigint NOT NULL DEFAULT 1,
  PRIMARY KEY(station, id));
CREATE TABLE model_training_set(
  station text NOT NULL,
  model_id bigint NOT NULL,
  subject_id bigint NOT NULL,
  PRIMARY KEY(station, model_id, subject_id),
  FOREIGN KEY(station, model_id) REFERENCES models(station, id) ON DELETE CASCADE,
  FOREIGN KEY(station, subject_id) REFERENCES subjects(station, id) ON DELETE CASCADE);
CREATE INDEX model_training_set_subject ON model_training_set(station, subject_id);
CREATE TABLE jobs(
  station text NOT NULL,
  id bigint NOT NULL,
  kind text NOT NULL,
  subject_id bigint,
  capture_id bigint,
  state text NOT NULL CHECK(state IN ('queued','running','done','failed')),
  attempts bigint NOT NULL DEFAULT 0,
  last_error text NOT NULL DEFAULT '',
  created_ms bigint NOT NULL,
  updated_ms bigint NOT NULL,
  PRIMARY KEY(station, id),
  FOREIGN KEY(station, subject_id) REFERENCES subjects(station, id) ON DELETE CASCADE,
  FOREIGN KEY(station, capture_id) REFERENCES captures(station, id) ON DELETE CASCADE);
CREATE INDEX jobs_state ON jobs(state, station, id);
CREATE INDEX jobs_subject ON jobs(station, subject_id);
CREATE INDEX jobs_capture ON jobs(station, capture_id);
-- The centre's own entries (migrations, later fleet-wide actions) take ids from central_ids under
-- the station name 'central'.
CREATE TABLE audit_log(
  station text NOT NULL,
  id bigint NOT NULL,
  time_ms bigint NOT NULL,
  actor text NOT NULL,
  action text NOT NULL,
  target_kind text NOT NULL,
  target_id bigint NOT NULL,
  detail text NOT NULL DEFAULT '{}',
  PRIMARY KEY(station, id));
)sql";

// Step 2: the station's schema 4 (automatic landmarks). The model id names the producing station's
// model row; models do not travel to the centre yet, so it carries no foreign key here.
constexpr const char* kCentral2 = R"sql(
ALTER TABLE landmark_sets ADD COLUMN model_id bigint;
ALTER TABLE landmark_sets ADD COLUMN overall_confidence double precision;
ALTER TABLE landmark_sets ADD COLUMN review text NOT NULL DEFAULT 'none' CHECK(review IN ('none','needed','reviewed'));
ALTER TABLE landmark_sets ADD COLUMN review_reasons text NOT NULL DEFAULT '';
ALTER TABLE landmarks ADD COLUMN confidence double precision;
)sql";

// Step 3: fleet bookkeeping (not catalogue concepts, named fleet_*): the erasure tombstones every
// station sends and pulls, in arrival order (seq), with no personal data: a station, its subject id
// and the time.
constexpr const char* kCentral3 = R"sql(
CREATE TABLE fleet_tombstones(
  seq bigserial PRIMARY KEY,
  station text NOT NULL,
  subject_id bigint NOT NULL,
  erased_ms bigint NOT NULL,
  received_ms bigint NOT NULL,
  UNIQUE(station, subject_id));
)sql";

// Step 4: the processing pool (fleet_jobs.h), centre-only bookkeeping named fleet_*. No foreign key
// to the mirrored subject tree: each station sync deletes and reinserts a subject's tree, which would
// cascade into these rows. Times are the database server's clock (ms since the epoch), so workers on
// other machines never compare their own clocks. A job's inputs_sha256 digests what it reads (the
// chosen captures' files, their landmark sets and the options), so a second submit of the same work
// while one is queued or leased finds the first (the partial unique index). Results are written in
// the transaction that marks the job done, under its lease token: one result set per job.
constexpr const char* kCentral4 = R"sql(
CREATE TABLE fleet_jobs(
  id bigserial PRIMARY KEY,
  station text NOT NULL,
  subject_id bigint NOT NULL,
  kind text NOT NULL,
  options text NOT NULL DEFAULT '{}',
  inputs_sha256 text NOT NULL,
  state text NOT NULL DEFAULT 'queued' CHECK(state IN ('queued','leased','done','failed','dead')),
  attempts bigint NOT NULL DEFAULT 0,
  max_attempts bigint NOT NULL DEFAULT 3 CHECK(max_attempts >= 1),
  not_before_ms bigint NOT NULL DEFAULT 0,
  lease_owner text,
  lease_token text,
  lease_expires_ms bigint,
  heartbeat_ms bigint,
  last_error text NOT NULL DEFAULT '',
  created_ms bigint NOT NULL,
  updated_ms bigint NOT NULL,
  finished_ms bigint,
  applied_ms bigint);
CREATE INDEX fleet_jobs_claimable ON fleet_jobs(id) WHERE state IN ('queued','failed','leased');
CREATE INDEX fleet_jobs_station ON fleet_jobs(station, subject_id);
CREATE UNIQUE INDEX fleet_jobs_pending ON fleet_jobs(station, subject_id, inputs_sha256)
  WHERE state IN ('queued','leased','failed');
CREATE TABLE fleet_job_results(
  job_id bigint NOT NULL REFERENCES fleet_jobs(id) ON DELETE CASCADE,
  seq bigint NOT NULL,
  pose text NOT NULL,
  kind text NOT NULL CHECK(kind IN ('mesh','matrix')),
  capture_id bigint,
  level bigint,
  object_key text NOT NULL CHECK(object_key ~ '^[0-9a-f]{64}$'),
  topology_key text CHECK(topology_key ~ '^[0-9a-f]{64}$'),
  provenance text NOT NULL DEFAULT '{}',
  PRIMARY KEY(job_id, seq));
)sql";

// Step 5: models, their training sets and the stations' jobs travel as station-level tables (not with
// a subject's tree: fleet_sync.cpp sends them when their fingerprint changes). Each subject sync
// deletes and reinserts the subject's tree, so a foreign key from these rows to subjects or captures
// with ON DELETE CASCADE would wipe them on every sync; and a training subject may be another
// station's subject copied here, or not yet at the centre. The keys go, the indexes stay; erasure
// (send_tombstone) deletes the erased subject's training-set rows and jobs explicitly and marks its
// models stale, as the station's own erasure does. The kinds of models.kind are the station's
// ('average_face','pca'; a landmarks model is a pca with purpose 'landmarks'), so no CHECK changes.
constexpr const char* kCentral5 = R"sql(
ALTER TABLE model_training_set DROP CONSTRAINT model_training_set_station_subject_id_fkey;
ALTER TABLE jobs DROP CONSTRAINT jobs_station_subject_id_fkey;
ALTER TABLE jobs DROP CONSTRAINT jobs_station_capture_id_fkey;
)sql";

// Step 6: the pool's result keys indexed. Removing a result blob (fleet_jobs.cpp
// remove_unreferenced_blobs, after an erasure or a failed attempt) asks whether any row still names
// the key; without these that question scans every result row of the fleet.
constexpr const char* kCentral6 = R"sql(
CREATE INDEX fleet_job_results_object_key ON fleet_job_results(object_key);
CREATE INDEX fleet_job_results_topology_key ON fleet_job_results(topology_key);
)sql";

constexpr CentralStep kSteps[] = {{1, kCentral1}, {2, kCentral2}, {3, kCentral3}, {4, kCentral4}, {5, kCentral5}, {6, kCentral6}};
static_assert(sizeof(kSteps) / sizeof(kSteps[0]) == kCentralSchemaVersion, "one step per schema version");

}  // namespace

std::span<const CentralStep> central_steps() { return kSteps; }

}  // namespace facestation::fleet::detail
