// The catalogue (see catalogue.h): opening and migrating the database, and its facades' reads and
// writes of subjects and consent (SubjectRegistry), sessions, captures, landmarks, meshes,
// displacement matrices and models (CaptureRecords), jobs (JobQueue) and the audit log (AuditLog),
// each through a cached prepared statement. Maintenance is in catalogue_maintenance.cpp.
#include "facestation/storage/catalogue.h"

#include <chrono>
#include <nlohmann/json.hpp>
#include <map>
#include <random>

#include <unistd.h>

#include "catalogue_impl.h"
#include "facestation/core/error.h"
#include "facestation/storage/sha256.h"
#include "schema.h"
#include "worker_lock.h"

namespace facestation::storage {

namespace fs = std::filesystem;
using detail::Statement;


namespace {

template <typename E, std::size_t N>
E parse_enum(const std::string& text, const E (&values)[N], const char* what) {
    for (E v : values)
        if (to_string(v) == text) return v;
    throw_error(ErrorCode::kCorrupt, std::string("catalogue: unknown ") + what + " \"" + text + "\"");
}
constexpr SessionMode kModes[] = {SessionMode::kKiosk, SessionMode::kOperator};
constexpr SessionState kStates[] = {SessionState::kOpen, SessionState::kCompleted, SessionState::kAborted};
constexpr CaptureVerdict kVerdicts[] = {CaptureVerdict::kPending, CaptureVerdict::kAccepted, CaptureVerdict::kRejected};
constexpr LandmarkSource kSources[] = {LandmarkSource::kManual, LandmarkSource::kAuto, LandmarkSource::kSimulated};
constexpr LandmarkReview kReviews[] = {LandmarkReview::kNone, LandmarkReview::kNeeded, LandmarkReview::kReviewed};
constexpr Provenance kProvenances[] = {Provenance::kOwn, Provenance::kBase, Provenance::kTransfer};
constexpr ModelKind kModelKinds[] = {ModelKind::kAverageFace, ModelKind::kPca};
constexpr SubjectKind kSubjectKinds[] = {SubjectKind::kScanned, SubjectKind::kReconstructed, SubjectKind::kArtificial};
constexpr JobState kJobStates[] = {JobState::kQueued, JobState::kRunning, JobState::kDone, JobState::kFailed};

std::string random_pseudonym() {
    // Crockford base32 without I, L, O, U: easy to read aloud and to type at the kiosk.
    static constexpr char kAlphabet[] = "0123456789ABCDEFGHJKMNPQRSTVWXYZ";
    std::random_device rd;
    std::string out = "S-";
    for (int i = 0; i < 8; ++i) out += kAlphabet[rd() % 32];
    return out;
}

nlohmann::json parse_json(const std::string& text, const char* what) {
    try {
        return nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {
        throw_error(ErrorCode::kCorrupt, std::string("catalogue: malformed ") + what + ": " + e.what());
    }
}

Subject read_subject(const Statement& st) {
    // columns: id, pseudonym, display_name, created_ms, kind, provenance (the statement cache is keyed by
    // the SQL literal's address, so every query spells them out)
    return Subject{SubjectId(st.int64(0)), st.text(1), st.optional_text(2), st.int64(3),
                   parse_enum(st.text(4), kSubjectKinds, "subject kind"), st.text(5)};
}

constexpr const char* kSelectCapture =
    "SELECT c.id, c.session_id, s.subject_id, c.pose, c.attempt, c.device_serials, c.settings, c.captured_ms, "
    "c.quality, c.verdict, c.verdict_reason FROM captures c JOIN sessions s ON s.id = c.session_id ";

Capture read_capture(const Statement& st) {
    Capture c;
    c.id = CaptureId(st.int64(0));
    c.session = SessionId(st.int64(1));
    c.subject = SubjectId(st.int64(2));
    c.pose = st.text(3);
    c.attempt = static_cast<int>(st.int64(4));
    c.device_serials = parse_json(st.text(5), "device serials").get<std::map<std::string, std::string>>();
    c.settings_json = st.text(6);
    c.captured_ms = st.int64(7);
    c.quality = parse_json(st.text(8), "quality figures").get<std::map<std::string, double>>();
    c.verdict = parse_enum(st.text(9), kVerdicts, "verdict");
    c.verdict_reason = st.text(10);
    return c;
}

}  // namespace

namespace detail {
fs::path database_path(const fs::path& data_dir) { return data_dir / "catalogue.db"; }
fs::path file_store_path(const fs::path& data_dir) { return data_dir / "files"; }
}  // namespace detail

detail::CatalogueImpl::CatalogueImpl(const fs::path& dir, const CatalogueOptions& opts)
    : data_dir(dir), options(opts), files(detail::file_store_path(dir), opts.file_store) {
    const fs::path db_path = detail::database_path(dir);
    std::error_code ec;
    // A catalogue that is missing or empty beside a file store that holds scans was lost, not never
    // made: opening it would start a new, empty one, and garbage collection would then take every
    // scan for an orphan. Nothing opens such a folder (init neither); the database must come back.
    const auto size_or_zero = [](const fs::path& p) {
        std::error_code e;
        const auto n = fs::file_size(p, e);
        return e ? std::uintmax_t{0} : n;
    };
    const bool db_missing = !fs::exists(db_path, ec);
    const bool db_empty = !db_missing && size_or_zero(db_path) == 0 && size_or_zero(db_path.string() + "-wal") == 0;
    if (db_missing || db_empty) {
        const auto stored = files.list().size();
        if (stored > 0)
            throw_error(ErrorCode::kCorrupt, db_path.string() + (db_missing ? " is missing" : " is empty (0 bytes)") + " but the file store " +
                                                 detail::file_store_path(dir).string() + " holds " + std::to_string(stored) +
                                                 " files: the catalogue was lost or damaged; restore catalogue.db from a backup "
                                                 "(nothing will start a new catalogue over these files)");
    }
    if (db_empty && (!options.create || options.read_only))
        throw_error(ErrorCode::kCorrupt, db_path.string() + " is empty (0 bytes): not a catalogue (`facestation catalogue init` starts a new one)");
    if (db_missing) {
        if (!options.create || options.read_only)
            throw_error(ErrorCode::kNotFound,
                        "no catalogue in " + dir.string() + " (run `facestation catalogue init`)");
        fs::create_directories(detail::file_store_path(dir), ec);
        if (ec) throw_error(ErrorCode::kIo, "cannot create " + dir.string() + ": " + ec.message());
    }
    if (options.database_fault) vfs = std::make_unique<detail::FaultVfs>(options.database_fault);
    db = std::make_unique<detail::Database>(db_path, options.create, options.read_only, vfs ? vfs->name() : nullptr);
    sqlite3_busy_timeout(db->handle(), options.busy_timeout_ms);
    db->exec("PRAGMA foreign_keys = ON");
    // secure_delete: deleted content is overwritten with zeros, so erasure leaves no trace in
    // free pages even before the VACUUM.
    db->exec("PRAGMA secure_delete = ON");
    // FULL: in WAL mode NORMAL may lose the last commits on power loss; a returned capture id is
    // an acknowledgement to the operator, so every commit syncs the WAL.
    db->exec("PRAGMA synchronous = FULL");
    db->exec("PRAGMA trusted_schema = OFF");
    // Blob-heavy rows (116 KB matrices, 230 KB meshes): 16 KB pages cut the overflow chains a load
    // walks by four (only effective when the file is created), and memory-mapped reads save a copy.
    db->exec("PRAGMA page_size = 16384");
    db->exec("PRAGMA mmap_size = 1073741824");
    db->exec("PRAGMA cache_size = -16384");
    if (!options.read_only) {
        db->exec("PRAGMA journal_mode = WAL");
        detail::migrate(*db, options.schema_version, options.actor);
    }
    schema_version = static_cast<int>(db->query_int("PRAGMA user_version"));
    if (schema_version > kSchemaVersion)
        throw_error(ErrorCode::kUnsupported, "catalogue " + db_path.string() + " has schema version " +
                                                 std::to_string(schema_version) + ", newer than this build");
    if (options.read_only && schema_version < kSchemaVersion)
        throw_error(ErrorCode::kUnsupported, "catalogue " + db_path.string() + " needs an upgrade (schema " +
                                                 std::to_string(schema_version) + "); open it writable once");
}

void detail::CatalogueImpl::audit(const char* action, const char* target_kind, std::int64_t target_id,
                            const std::string& detail_json) {
    if (schema_version < 2) return;  // the audit log arrived with schema 2
    db->prepare("INSERT INTO audit_log(time_ms, actor, action, target_kind, target_id, detail) VALUES (?,?,?,?,?,?)")
        .bind(1, now_ms())
        .bind(2, options.actor)
        .bind(3, action)
        .bind(4, target_kind)
        .bind(5, target_id)
        .bind(6, detail_json)
        .run();
}

void detail::CatalogueImpl::require_writable() const {
    if (options.read_only) throw_error(ErrorCode::kInvalidArgument, "catalogue opened read-only");
}

Catalogue::Catalogue(const fs::path& data_dir, const CatalogueOptions& options)
    : impl_(std::make_unique<detail::CatalogueImpl>(data_dir, options)) {}
Catalogue::~Catalogue() = default;
Catalogue::Catalogue(Catalogue&&) noexcept = default;
Catalogue& Catalogue::operator=(Catalogue&&) noexcept = default;

const fs::path& Catalogue::data_dir() const { return impl_->data_dir; }
const FileStore& Catalogue::files() const { return impl_->files; }
int Catalogue::schema_version() const { return impl_->schema_version; }

void Catalogue::write_batch(const std::function<void()>& body) {
    impl_->require_writable();
    auto tx = impl_->write();
    body();
    tx.commit();
}

void Catalogue::read_batch(const std::function<void()>& body) {
    auto tx = impl_->read();
    body();
    tx.commit();
}

detail::Database& Catalogue::database() { return *impl_->db; }

SubjectRegistry& Catalogue::registry() { return impl_->registry; }
const SubjectRegistry& Catalogue::registry() const { return impl_->registry; }
CaptureRecords& Catalogue::records() { return impl_->records; }
const CaptureRecords& Catalogue::records() const { return impl_->records; }
JobQueue& Catalogue::job_queue() { return impl_->job_queue; }
const JobQueue& Catalogue::job_queue() const { return impl_->job_queue; }
AuditLog& Catalogue::audit() { return impl_->audit_log; }
const AuditLog& Catalogue::audit() const { return impl_->audit_log; }
Maintenance& Catalogue::maintenance() { return impl_->maintenance; }
const Maintenance& Catalogue::maintenance() const { return impl_->maintenance; }

CatalogueInfo Catalogue::info() const {
    CatalogueInfo out;
    out.data_dir = impl_->data_dir;
    out.schema_version = impl_->schema_version;
    auto& db = *impl_->db;
    auto tx = impl_->read();
    out.subjects = db.query_int("SELECT count(*) FROM subjects");
    out.sessions = db.query_int("SELECT count(*) FROM sessions");
    out.captures = db.query_int("SELECT count(*) FROM captures");
    out.landmark_sets = db.query_int("SELECT count(*) FROM landmark_sets");
    out.meshes = db.query_int("SELECT count(*) FROM meshes");
    out.displacements = db.query_int("SELECT count(*) FROM displacements");
    out.raw_files = db.query_int("SELECT count(*) FROM raw_files");
    if (impl_->schema_version >= 2) {
        out.models = db.query_int("SELECT count(*) FROM models");
        out.jobs_queued = db.query_int("SELECT count(*) FROM jobs WHERE state = 'queued'");
        out.audit_entries = db.query_int("SELECT count(*) FROM audit_log");
    }
    tx.commit();
    std::error_code ec;
    for (const char* suffix : {"", "-wal"}) {
        const auto p = fs::path(detail::database_path(impl_->data_dir).string() + suffix);
        const auto n = fs::file_size(p, ec);
        if (!ec) out.database_bytes += static_cast<std::int64_t>(n);
    }
    for (const auto& name : impl_->files.list()) {
        const auto n = fs::file_size(impl_->files.path_of(name), ec);
        if (!ec) out.file_store_bytes += static_cast<std::int64_t>(n);
    }
    return out;
}

// --- subjects

SubjectId SubjectRegistry::add_subject(const NewSubject& s) {
    impl_->require_writable();
    auto& db = *impl_->db;
    auto tx = impl_->write();
    std::string pseudonym = s.pseudonym;
    if (pseudonym.empty()) {
        do pseudonym = random_pseudonym();
        while (find_subject(pseudonym));
    } else if (find_subject(pseudonym)) {
        throw_error(ErrorCode::kInvalidArgument, "subject " + pseudonym + " already exists");
    }
    if (!nlohmann::json::parse(s.provenance_json, nullptr, /*allow_exceptions=*/false).is_object())
        throw_error(ErrorCode::kInvalidArgument, "a subject's provenance must be a JSON object");
    db.prepare("INSERT INTO subjects(pseudonym, display_name, created_ms, kind, provenance) VALUES (?, ?, ?, ?, ?)")
        .bind(1, pseudonym)
        .bind(2, s.display_name)
        .bind(3, now_ms())
        .bind(4, to_string(s.kind))
        .bind(5, s.provenance_json)
        .run();
    const SubjectId id(db.last_insert_rowid());
    impl_->audit("subject.create", "subject", id.value, nlohmann::json{{"kind", to_string(s.kind)}}.dump());
    tx.commit();
    return id;
}

std::optional<Subject> SubjectRegistry::find_subject(SubjectId id) const {
    auto st = impl_->db->prepare(
        "SELECT id, pseudonym, display_name, created_ms, kind, provenance FROM subjects WHERE id = ?");
    st.bind(1, id.value);
    if (!st.step()) return std::nullopt;
    return read_subject(st);
}

std::optional<Subject> SubjectRegistry::find_subject(const std::string& pseudonym) const {
    auto st = impl_->db->prepare(
        "SELECT id, pseudonym, display_name, created_ms, kind, provenance FROM subjects WHERE pseudonym = ?");
    st.bind(1, pseudonym);
    if (!st.step()) return std::nullopt;
    return read_subject(st);
}

Subject SubjectRegistry::subject(SubjectId id) const {
    auto s = find_subject(id);
    if (!s) throw_error(ErrorCode::kNotFound, "unknown subject " + std::to_string(id.value));
    return *s;
}

Subject SubjectRegistry::resolve_subject(const std::string& key) const {
    if (auto s = find_subject(key)) return *s;
    if (!key.empty() && key.find_first_not_of("0123456789") == std::string::npos && key.size() < 19)
        if (auto s = find_subject(SubjectId(std::stoll(key)))) return *s;
    throw_error(ErrorCode::kNotFound, "unknown subject \"" + key + "\"");
}

std::vector<Subject> SubjectRegistry::subjects(const SubjectQuery& q) const {
    auto st = impl_->db->prepare(
        "SELECT id, pseudonym, display_name, created_ms, kind, provenance FROM subjects "
        "WHERE ?1 = '' OR instr(lower(pseudonym), lower(?1)) > 0 OR instr(lower(coalesce(display_name, '')), "
        "lower(?1)) > 0 "
        "ORDER BY id LIMIT ?2 OFFSET ?3");
    st.bind(1, q.text).bind(2, q.limit).bind(3, q.offset);
    std::vector<Subject> out;
    while (st.step()) out.push_back(read_subject(st));
    return out;
}

// --- consent

ConsentId SubjectRegistry::record_consent(SubjectId subject_id, const std::vector<std::string>& purposes,
                                    const std::string& operator_name, std::optional<TimeMs> given_ms) {
    impl_->require_writable();
    if (purposes.empty()) throw_error(ErrorCode::kInvalidArgument, "a consent record needs at least one purpose");
    auto tx = impl_->write();
    subject(subject_id);
    auto& db = *impl_->db;
    db.prepare("INSERT INTO consents(subject_id, purposes, given_ms, operator) VALUES (?, ?, ?, ?)")
        .bind(1, subject_id.value)
        .bind(2, nlohmann::json(purposes).dump())
        .bind(3, given_ms.value_or(now_ms()))
        .bind(4, operator_name)
        .run();
    const ConsentId id(db.last_insert_rowid());
    impl_->audit("consent.record", "subject", subject_id.value, nlohmann::json{{"consent", id.value}}.dump());
    tx.commit();
    return id;
}

void SubjectRegistry::withdraw_consent(ConsentId consent, const std::string& operator_name) {
    impl_->require_writable();
    auto tx = impl_->write();
    auto& db = *impl_->db;
    db.prepare("UPDATE consents SET withdrawn_ms = ?, withdrawn_by = ? WHERE id = ? AND withdrawn_ms IS NULL")
        .bind(1, now_ms())
        .bind(2, operator_name)
        .bind(3, consent.value)
        .run();
    if (db.changes() == 0)
        throw_error(ErrorCode::kNotFound, "no unwithdrawn consent record " + std::to_string(consent.value));
    impl_->audit("consent.withdraw", "consent", consent.value);
    tx.commit();
}

std::vector<ConsentRecord> SubjectRegistry::consents(SubjectId subject_id) const {
    auto st = impl_->db->prepare(
        "SELECT id, subject_id, purposes, given_ms, operator, withdrawn_ms, withdrawn_by FROM consents "
        "WHERE subject_id = ? ORDER BY id");
    st.bind(1, subject_id.value);
    std::vector<ConsentRecord> out;
    while (st.step()) {
        ConsentRecord c;
        c.id = ConsentId(st.int64(0));
        c.subject = SubjectId(st.int64(1));
        c.purposes = parse_json(st.text(2), "consent purposes").get<std::vector<std::string>>();
        c.given_ms = st.int64(3);
        c.operator_name = st.text(4);
        c.withdrawn_ms = st.optional_int64(5);
        c.withdrawn_by = st.optional_text(6);
        out.push_back(std::move(c));
    }
    return out;
}

bool SubjectRegistry::has_consent(SubjectId subject_id, const std::string& purpose) const {
    for (const auto& c : consents(subject_id))
        if (!c.withdrawn_ms)
            for (const auto& p : c.purposes)
                if (p == purpose) return true;
    return false;
}

// --- sessions

SessionId CaptureRecords::open_session(const NewSession& s) {
    impl_->require_writable();
    auto tx = impl_->write();
    impl_->registry.subject(s.subject);
    auto& db = *impl_->db;
    db.prepare("INSERT INTO sessions(subject_id, station, operator, mode, state, started_ms) VALUES (?,?,?,?,'open',?)")
        .bind(1, s.subject.value)
        .bind(2, s.station)
        .bind(3, s.operator_name)
        .bind(4, to_string(s.mode))
        .bind(5, s.started_ms.value_or(now_ms()))
        .run();
    const SessionId id(db.last_insert_rowid());
    impl_->audit("session.open", "session", id.value, nlohmann::json{{"subject", s.subject.value}}.dump());
    tx.commit();
    return id;
}

void CaptureRecords::set_session_state(SessionId session, SessionState state) {
    impl_->require_writable();
    auto tx = impl_->write();
    auto& db = *impl_->db;
    auto st = db.prepare("UPDATE sessions SET state = ?, ended_ms = ? WHERE id = ?");
    st.bind(1, to_string(state)).bind(3, session.value);
    if (state == SessionState::kOpen)
        st.bind_null(2);
    else
        st.bind(2, now_ms());
    st.run();
    if (db.changes() == 0) throw_error(ErrorCode::kNotFound, "unknown session " + std::to_string(session.value));
    impl_->audit("session.state", "session", session.value, nlohmann::json{{"state", to_string(state)}}.dump());
    tx.commit();
}

std::vector<Session> CaptureRecords::sessions(SubjectId subject_id) const {
    auto st = impl_->db->prepare(
        "SELECT id, subject_id, station, operator, mode, state, started_ms, ended_ms FROM sessions "
        "WHERE subject_id = ? ORDER BY id");
    st.bind(1, subject_id.value);
    std::vector<Session> out;
    while (st.step()) {
        Session s;
        s.id = SessionId(st.int64(0));
        s.subject = SubjectId(st.int64(1));
        s.station = st.text(2);
        s.operator_name = st.text(3);
        s.mode = parse_enum(st.text(4), kModes, "session mode");
        s.state = parse_enum(st.text(5), kStates, "session state");
        s.started_ms = st.int64(6);
        s.ended_ms = st.optional_int64(7);
        out.push_back(std::move(s));
    }
    return out;
}

// --- captures

CaptureId CaptureRecords::add_capture(const NewCapture& c) {
    impl_->require_writable();
    auto& db = *impl_->db;
    // Files go to the store inside the write transaction: garbage collection also runs under the
    // write lock, so it can never see a file as unreferenced between its write and its row.
    auto tx = impl_->write();
    {
        auto st = db.prepare("SELECT 1 FROM sessions WHERE id = ?");
        st.bind(1, c.session.value);
        if (!st.step()) throw_error(ErrorCode::kNotFound, "unknown session " + std::to_string(c.session.value));
    }
    {
        auto st = db.prepare("SELECT id FROM captures WHERE session_id = ? AND pose = ? AND attempt = ?");
        st.bind(1, c.session.value).bind(2, c.pose).bind(3, c.attempt);
        if (st.step())
            throw_error(ErrorCode::kInvalidArgument, "duplicate capture: session " + std::to_string(c.session.value) +
                                                         " pose " + c.pose + " attempt " + std::to_string(c.attempt) +
                                                         " is capture " + std::to_string(st.int64(0)));
    }
    if (!nlohmann::json::accept(c.settings_json))
        throw_error(ErrorCode::kInvalidArgument, "capture settings are not JSON");
    db.prepare(
          "INSERT INTO captures(session_id, pose, attempt, device_serials, settings, captured_ms, quality, verdict, "
          "verdict_reason) VALUES (?,?,?,?,?,?,?,?,?)")
        .bind(1, c.session.value)
        .bind(2, c.pose)
        .bind(3, c.attempt)
        .bind(4, nlohmann::json(c.device_serials).dump())
        .bind(5, c.settings_json)
        .bind(6, c.captured_ms.value_or(now_ms()))
        .bind(7, nlohmann::json(c.quality).dump())
        .bind(8, to_string(c.verdict))
        .bind(9, c.verdict_reason)
        .run();
    const CaptureId id(db.last_insert_rowid());
    for (const auto& f : c.files) {
        if (f.role.empty() || f.kind.empty())
            throw_error(ErrorCode::kInvalidArgument, "a raw file needs a role and a kind");
        const std::string sha = impl_->files.put(f.bytes);
        db.prepare("INSERT OR IGNORE INTO raw_files(sha256, size, kind, created_ms) VALUES (?,?,?,?)")
            .bind(1, sha)
            .bind(2, static_cast<std::int64_t>(f.bytes.size()))
            .bind(3, f.kind)
            .bind(4, now_ms())
            .run();
        auto st = db.prepare("INSERT OR IGNORE INTO capture_files(capture_id, role, sha256) VALUES (?,?,?)");
        st.bind(1, id.value).bind(2, f.role).bind(3, sha).run();
        if (db.changes() == 0) throw_error(ErrorCode::kInvalidArgument, "two raw files with role " + f.role);
    }
    impl_->audit("capture.add", "capture", id.value,
                 nlohmann::json{{"session", c.session.value}, {"files", c.files.size()}}.dump());
    tx.commit();
    return id;
}

namespace {
void load_files(detail::Database& db, Capture& c) {
    auto st = db.prepare(
        "SELECT cf.role, r.kind, cf.sha256, r.size FROM capture_files cf JOIN raw_files r ON r.sha256 = cf.sha256 "
        "WHERE cf.capture_id = ? ORDER BY cf.role");
    st.bind(1, c.id.value);
    while (st.step()) c.files.push_back(RawFileRef{st.text(0), st.text(1), st.text(2), st.int64(3)});
}
}  // namespace

Capture CaptureRecords::capture(CaptureId id) const {
    auto tx = impl_->read();
    Capture c;
    {
        static const std::string sql = std::string(kSelectCapture) + "WHERE c.id = ?";
        auto st = impl_->db->prepare(sql.c_str());
        st.bind(1, id.value);
        if (!st.step()) throw_error(ErrorCode::kNotFound, "unknown capture " + std::to_string(id.value));
        c = read_capture(st);
    }
    load_files(*impl_->db, c);
    tx.commit();
    return c;
}

void CaptureRecords::keep_capture_ids_above(CaptureId id) {
    impl_->require_writable();
    if (impl_->schema_version < 6) return;
    auto& db = *impl_->db;
    auto tx = impl_->write();
    if (db.query_int("SELECT count(*) FROM sqlite_sequence WHERE name = 'captures'") == 0)
        db.prepare("INSERT INTO sqlite_sequence(name, seq) VALUES ('captures', ?)").bind(1, id.value).run();
    else
        db.prepare("UPDATE sqlite_sequence SET seq = max(seq, ?) WHERE name = 'captures'").bind(1, id.value).run();
    tx.commit();
}

std::vector<Capture> CaptureRecords::captures(SessionId session) const {
    auto tx = impl_->read();
    std::vector<Capture> out;
    {
        static const std::string sql = std::string(kSelectCapture) + "WHERE c.session_id = ? ORDER BY c.id";
        auto st = impl_->db->prepare(sql.c_str());
        st.bind(1, session.value);
        while (st.step()) out.push_back(read_capture(st));
    }
    for (auto& c : out) load_files(*impl_->db, c);
    tx.commit();
    return out;
}

std::vector<Capture> CaptureRecords::subject_captures(SubjectId subject_id) const {
    auto tx = impl_->read();
    std::vector<Capture> out;
    {
        static const std::string sql = std::string(kSelectCapture) + "WHERE s.subject_id = ? ORDER BY c.id";
        auto st = impl_->db->prepare(sql.c_str());
        st.bind(1, subject_id.value);
        while (st.step()) out.push_back(read_capture(st));
    }
    for (auto& c : out) load_files(*impl_->db, c);
    tx.commit();
    return out;
}

void CaptureRecords::set_capture_verdict(CaptureId capture_id, CaptureVerdict verdict, const std::string& reason) {
    impl_->require_writable();
    auto tx = impl_->write();
    auto& db = *impl_->db;
    db.prepare("UPDATE captures SET verdict = ?, verdict_reason = ? WHERE id = ?")
        .bind(1, to_string(verdict))
        .bind(2, reason)
        .bind(3, capture_id.value)
        .run();
    if (db.changes() == 0) throw_error(ErrorCode::kNotFound, "unknown capture " + std::to_string(capture_id.value));
    impl_->audit("capture.verdict", "capture", capture_id.value,
                 nlohmann::json{{"verdict", to_string(verdict)}}.dump());
    tx.commit();
}

std::string CaptureRecords::read_raw_file(const RawFileRef& file) const { return impl_->files.get(file.sha256); }

// --- landmarks

LandmarkSetId CaptureRecords::add_landmarks(const LandmarkSet& set) {
    impl_->require_writable();
    if (static_cast<Eigen::Index>(set.names.size()) != set.positions.rows())
        throw_error(ErrorCode::kInvalidArgument, "landmark set: " + std::to_string(set.names.size()) + " names for " +
                                                     std::to_string(set.positions.rows()) + " positions");
    if (!set.positions.allFinite()) throw_error(ErrorCode::kInvalidArgument, "landmark set: non-finite position");
    if (!set.confidence.empty() && set.confidence.size() != set.names.size())
        throw_error(ErrorCode::kInvalidArgument, "landmark set: " + std::to_string(set.confidence.size()) + " confidences for " +
                                                     std::to_string(set.names.size()) + " landmarks");
    auto in_unit = [](double c) { return c >= 0.0 && c <= 1.0; };  // false for NaN too
    for (double c : set.confidence)
        if (!in_unit(c)) throw_error(ErrorCode::kInvalidArgument, "landmark set: confidence " + std::to_string(c) + " outside [0, 1]");
    if (set.overall_confidence && !in_unit(*set.overall_confidence))
        throw_error(ErrorCode::kInvalidArgument, "landmark set: overall confidence outside [0, 1]");
    const bool fit_fields = set.model || !set.confidence.empty() || set.overall_confidence || set.review != LandmarkReview::kNone ||
                            !set.review_reasons.empty();
    const bool v4 = impl_->schema_version >= 4;
    if (fit_fields && !v4)
        throw_error(ErrorCode::kInvalidArgument, "landmark set: this catalogue (schema " + std::to_string(impl_->schema_version) +
                                                     ") keeps no model, confidence or review; open it writable to upgrade");
    auto& db = *impl_->db;
    auto tx = impl_->write();
    {
        auto st = db.prepare("SELECT 1 FROM captures WHERE id = ?");
        st.bind(1, set.capture.value);
        if (!st.step()) throw_error(ErrorCode::kNotFound, "unknown capture " + std::to_string(set.capture.value));
    }
    if (set.model) {
        auto st = db.prepare("SELECT 1 FROM models WHERE id = ?");
        st.bind(1, set.model->value);
        if (!st.step()) throw_error(ErrorCode::kNotFound, "unknown model " + std::to_string(set.model->value));
    }
    if (v4) {
        std::optional<std::int64_t> model;
        if (set.model) model = set.model->value;
        db.prepare("INSERT INTO landmark_sets(capture_id, source, author, created_ms, model_id, overall_confidence, review, review_reasons) "
                   "VALUES (?,?,?,?,?,?,?,?)")
            .bind(1, set.capture.value)
            .bind(2, to_string(set.source))
            .bind(3, set.author)
            .bind(4, set.created_ms ? set.created_ms : now_ms())
            .bind(5, model)
            .bind(6, set.overall_confidence)
            .bind(7, to_string(set.review))
            .bind(8, set.review_reasons)
            .run();
    } else {
        db.prepare("INSERT INTO landmark_sets(capture_id, source, author, created_ms) VALUES (?,?,?,?)")
            .bind(1, set.capture.value)
            .bind(2, to_string(set.source))
            .bind(3, set.author)
            .bind(4, set.created_ms ? set.created_ms : now_ms())
            .run();
    }
    const LandmarkSetId id(db.last_insert_rowid());
    for (std::size_t i = 0; i < set.names.size(); ++i) {
        const auto r = static_cast<Eigen::Index>(i);
        if (v4) {
            std::optional<double> confidence;
            if (!set.confidence.empty()) confidence = set.confidence[i];
            db.prepare("INSERT INTO landmarks(set_id, idx, name, x, y, z, confidence) VALUES (?,?,?,?,?,?,?)")
                .bind(1, id.value)
                .bind(2, static_cast<std::int64_t>(i))
                .bind(3, set.names[i])
                .bind(4, set.positions(r, 0))
                .bind(5, set.positions(r, 1))
                .bind(6, set.positions(r, 2))
                .bind(7, confidence)
                .run();
        } else {
            db.prepare("INSERT INTO landmarks(set_id, idx, name, x, y, z) VALUES (?,?,?,?,?,?)")
                .bind(1, id.value)
                .bind(2, static_cast<std::int64_t>(i))
                .bind(3, set.names[i])
                .bind(4, set.positions(r, 0))
                .bind(5, set.positions(r, 1))
                .bind(6, set.positions(r, 2))
                .run();
        }
    }
    nlohmann::json detail{{"set", id.value}};
    if (set.model) detail["model"] = set.model->value;
    if (set.review != LandmarkReview::kNone) detail["review"] = to_string(set.review);
    impl_->audit("landmarks.add", "capture", set.capture.value, detail.dump());
    tx.commit();
    return id;
}

std::vector<LandmarkSet> CaptureRecords::landmarks(CaptureId capture_id) const {
    auto& db = *impl_->db;
    auto tx = impl_->read();
    const bool v4 = impl_->schema_version >= 4;
    std::vector<LandmarkSet> out;
    {
        auto st = db.prepare(v4 ? "SELECT id, source, author, created_ms, model_id, overall_confidence, review, review_reasons "
                                  "FROM landmark_sets WHERE capture_id = ? ORDER BY id"
                                : "SELECT id, source, author, created_ms FROM landmark_sets WHERE capture_id = ? ORDER BY id");
        st.bind(1, capture_id.value);
        while (st.step()) {
            LandmarkSet s;
            s.id = LandmarkSetId(st.int64(0));
            s.capture = capture_id;
            s.source = parse_enum(st.text(1), kSources, "landmark source");
            s.author = st.text(2);
            s.created_ms = st.int64(3);
            if (v4) {
                if (const auto m = st.optional_int64(4)) s.model = ModelId(*m);
                if (!st.is_null(5)) s.overall_confidence = st.real(5);
                s.review = parse_enum(st.text(6), kReviews, "landmark review");
                s.review_reasons = st.text(7);
            }
            out.push_back(std::move(s));
        }
    }
    for (auto& s : out) {
        auto st = db.prepare(v4 ? "SELECT name, x, y, z, confidence FROM landmarks WHERE set_id = ? ORDER BY idx"
                                : "SELECT name, x, y, z FROM landmarks WHERE set_id = ? ORDER BY idx");
        st.bind(1, s.id.value);
        std::vector<std::array<double, 3>> rows;
        bool any_confidence = false;
        while (st.step()) {
            s.names.push_back(st.text(0));
            rows.push_back({st.real(1), st.real(2), st.real(3)});
            const bool has = v4 && !st.is_null(4);
            any_confidence = any_confidence || has;
            s.confidence.push_back(has ? st.real(4) : 0.0);
        }
        if (!any_confidence) s.confidence.clear();
        s.positions.resize(static_cast<Eigen::Index>(rows.size()), 3);
        for (std::size_t i = 0; i < rows.size(); ++i)
            for (int k = 0; k < 3; ++k)
                s.positions(static_cast<Eigen::Index>(i), k) = rows[i][static_cast<std::size_t>(k)];
    }
    tx.commit();
    return out;
}

void CaptureRecords::set_landmark_review(LandmarkSetId set, LandmarkReview review) {
    impl_->require_writable();
    if (impl_->schema_version < 4)
        throw_error(ErrorCode::kInvalidArgument, "landmark review: this catalogue (schema " + std::to_string(impl_->schema_version) +
                                                     ") keeps no review state");
    auto& db = *impl_->db;
    auto tx = impl_->write();
    std::int64_t capture = 0;
    {
        auto st = db.prepare("SELECT capture_id FROM landmark_sets WHERE id = ?");
        st.bind(1, set.value);
        if (!st.step()) throw_error(ErrorCode::kNotFound, "unknown landmark set " + std::to_string(set.value));
        capture = st.int64(0);
    }
    db.prepare("UPDATE landmark_sets SET review = ? WHERE id = ?").bind(1, to_string(review)).bind(2, set.value).run();
    impl_->audit("landmarks.review", "capture", capture, nlohmann::json{{"set", set.value}, {"review", to_string(review)}}.dump());
    tx.commit();
}

std::vector<CaptureId> CaptureRecords::captures_needing_landmark_review() const {
    std::vector<CaptureId> out;
    if (impl_->schema_version < 4) return out;
    auto& db = *impl_->db;
    auto tx = impl_->read();
    auto st = db.prepare(
        "SELECT s.capture_id FROM landmark_sets s WHERE s.review = 'needed' "
        "AND s.id = (SELECT max(id) FROM landmark_sets WHERE capture_id = s.capture_id) ORDER BY s.capture_id");
    while (st.step()) out.emplace_back(st.int64(0));
    tx.commit();
    return out;
}

// --- meshes

void CaptureRecords::put_mesh(CaptureId capture_id, int level, const Mesh& mesh) {
    impl_->require_writable();
    if (mesh.V.rows() == 0) throw_error(ErrorCode::kInvalidArgument, "put_mesh: empty mesh");
    auto& db = *impl_->db;
    const std::string topology = encode_topology(mesh.F);
    const std::string topology_sha = sha256_hex(topology);
    const std::string vertices = encode_vertices(mesh);
    auto tx = impl_->write();
    {
        auto st = db.prepare("SELECT 1 FROM captures WHERE id = ?");
        st.bind(1, capture_id.value);
        if (!st.step()) throw_error(ErrorCode::kNotFound, "unknown capture " + std::to_string(capture_id.value));
    }
    // Meshes in correspondence share their triangles: one topology row serves them all.
    db.prepare("INSERT OR IGNORE INTO mesh_topologies(sha256, triangle_count, blob) VALUES (?,?,?)")
        .bind(1, topology_sha)
        .bind(2, static_cast<std::int64_t>(mesh.F.rows()))
        .bind_blob(3, topology)
        .run();
    std::int64_t topology_id = 0;
    {
        auto st = db.prepare("SELECT id FROM mesh_topologies WHERE sha256 = ?");
        st.bind(1, topology_sha);
        st.step();
        topology_id = st.int64(0);
    }
    db.prepare(
          "INSERT INTO meshes(capture_id, level, vertex_count, topology_id, vertices, created_ms) VALUES (?,?,?,?,?,?) "
          "ON CONFLICT(capture_id, level) DO UPDATE SET vertex_count = excluded.vertex_count, "
          "topology_id = excluded.topology_id, vertices = excluded.vertices, created_ms = excluded.created_ms")
        .bind(1, capture_id.value)
        .bind(2, level)
        .bind(3, static_cast<std::int64_t>(mesh.V.rows()))
        .bind(4, topology_id)
        .bind_blob(5, vertices)
        .bind(6, now_ms())
        .run();
    impl_->audit("mesh.put", "capture", capture_id.value, nlohmann::json{{"level", level}}.dump());
    tx.commit();
}

std::optional<Mesh> CaptureRecords::mesh(CaptureId capture_id, int level) const {
    auto st = impl_->db->prepare(
        "SELECT m.vertices, t.blob FROM meshes m JOIN mesh_topologies t ON t.id = m.topology_id "
        "WHERE m.capture_id = ? AND m.level = ?");
    st.bind(1, capture_id.value).bind(2, level);
    if (!st.step()) return std::nullopt;
    const std::string what = "capture " + std::to_string(capture_id.value) + " level " + std::to_string(level);
    Mesh m;
    decode_vertices(st.blob(0), what, m);
    m.F = decode_topology(st.blob(1), what);
    return m;
}

std::vector<int> CaptureRecords::mesh_levels(CaptureId capture_id) const {
    auto st = impl_->db->prepare("SELECT level FROM meshes WHERE capture_id = ? ORDER BY level");
    st.bind(1, capture_id.value);
    std::vector<int> out;
    while (st.step()) out.push_back(static_cast<int>(st.int64(0)));
    return out;
}

// --- displacement matrices

void CaptureRecords::put_displacements(const NewDisplacements& d) {
    impl_->require_writable();
    if (!d.D.allFinite()) throw_error(ErrorCode::kInvalidArgument, "displacement matrix has non-finite entries");
    const std::string blob = encode_displacements(d.D);
    auto& db = *impl_->db;
    auto tx = impl_->write();
    impl_->registry.subject(d.subject);
    db.prepare(
          "INSERT INTO displacements(subject_id, pose, capture_id, rows, blob, created_ms, provenance, "
          "provenance_detail) VALUES (?,?,?,?,?,?,?,?) ON CONFLICT(subject_id, pose) DO UPDATE SET "
          "capture_id = excluded.capture_id, rows = excluded.rows, blob = excluded.blob, "
          "created_ms = excluded.created_ms, provenance = excluded.provenance, "
          "provenance_detail = excluded.provenance_detail")
        .bind(1, d.subject.value)
        .bind(2, d.pose)
        .bind(3, d.capture ? std::optional<std::int64_t>(d.capture->value) : std::nullopt)
        .bind(4, static_cast<std::int64_t>(d.D.rows()))
        .bind_blob(5, blob)
        .bind(6, now_ms())
        .bind(7, to_string(d.provenance))
        .bind(8, d.provenance_detail)
        .run();
    impl_->audit("displacements.put", "subject", d.subject.value, nlohmann::json{{"rows", d.D.rows()}}.dump());
    tx.commit();
}

std::vector<StoredDisplacements> CaptureRecords::displacements(SubjectId subject_id) const {
    std::vector<StoredDisplacements> out;
    if (impl_->schema_version < 2) {
        auto st = impl_->db->prepare(
            "SELECT pose, capture_id, created_ms, blob FROM displacements WHERE subject_id = ? ORDER BY pose");
        st.bind(1, subject_id.value);
        while (st.step()) {
            StoredDisplacements s{subject_id, st.text(0), {}, Provenance::kOwn, {}, st.int64(2), {}};
            if (auto c = st.optional_int64(1)) s.capture = CaptureId(*c);
            s.D = decode_displacements(st.blob(3), "subject " + std::to_string(subject_id.value) + " pose " + s.pose);
            out.push_back(std::move(s));
        }
        return out;
    }
    auto st = impl_->db->prepare(
        "SELECT pose, capture_id, provenance, provenance_detail, created_ms, blob FROM displacements "
        "WHERE subject_id = ? ORDER BY pose");
    st.bind(1, subject_id.value);
    while (st.step()) {
        StoredDisplacements s;
        s.subject = subject_id;
        s.pose = st.text(0);
        if (auto c = st.optional_int64(1)) s.capture = CaptureId(*c);
        s.provenance = parse_enum(st.text(2), kProvenances, "provenance");
        s.provenance_detail = st.text(3);
        s.created_ms = st.int64(4);
        s.D = decode_displacements(st.blob(5), "subject " + std::to_string(subject_id.value) + " pose " + s.pose);
        out.push_back(std::move(s));
    }
    return out;
}

// --- models

ModelId CaptureRecords::add_model(const NewModel& m) {
    impl_->require_writable();
    auto& db = *impl_->db;
    auto tx = impl_->write();
    db.prepare("INSERT INTO models(kind, name, created_ms, blob, purpose, format_version) VALUES (?,?,?,?,?,?)")
        .bind(1, to_string(m.kind))
        .bind(2, m.name)
        .bind(3, now_ms())
        .bind_blob(4, m.blob)
        .bind(5, m.purpose)
        .bind(6, m.format_version)
        .run();
    const ModelId id(db.last_insert_rowid());
    for (SubjectId s : m.training_set) {
        impl_->registry.subject(s);
        db.prepare("INSERT OR IGNORE INTO model_training_set(model_id, subject_id) VALUES (?,?)")
            .bind(1, id.value)
            .bind(2, s.value)
            .run();
    }
    impl_->audit("model.add", "model", id.value, nlohmann::json{{"training_set", m.training_set.size()}}.dump());
    tx.commit();
    return id;
}

std::vector<ModelInfo> CaptureRecords::models() const {
    auto& db = *impl_->db;
    auto tx = impl_->read();
    std::vector<ModelInfo> out;
    {
        auto st = db.prepare(
            "SELECT id, kind, name, created_ms, stale, purpose, format_version FROM models ORDER BY id");
        while (st.step())
            out.push_back(ModelInfo{ModelId(st.int64(0)),
                                    parse_enum(st.text(1), kModelKinds, "model kind"),
                                    st.text(5),
                                    static_cast<int>(st.int64(6)),
                                    st.text(2),
                                    st.int64(3),
                                    st.int64(4) != 0,
                                    {}});
    }
    for (auto& m : out) {
        auto st = db.prepare("SELECT subject_id FROM model_training_set WHERE model_id = ? ORDER BY subject_id");
        st.bind(1, m.id.value);
        while (st.step()) m.training_set.emplace_back(st.int64(0));
    }
    tx.commit();
    return out;
}

std::string CaptureRecords::model_blob(ModelId model) const {
    auto st = impl_->db->prepare("SELECT blob FROM models WHERE id = ?");
    st.bind(1, model.value);
    if (!st.step()) throw_error(ErrorCode::kNotFound, "unknown model " + std::to_string(model.value));
    return std::string(st.blob(0));
}

// --- jobs

JobId JobQueue::enqueue_job(const std::string& kind, std::optional<SubjectId> subject_id,
                             std::optional<CaptureId> capture_id) {
    impl_->require_writable();
    auto& db = *impl_->db;
    auto tx = impl_->write();
    const TimeMs t = now_ms();
    db.prepare(
          "INSERT INTO jobs(kind, subject_id, capture_id, state, created_ms, updated_ms) VALUES (?,?,?,'queued',?,?)")
        .bind(1, kind)
        .bind(2, subject_id ? std::optional<std::int64_t>(subject_id->value) : std::nullopt)
        .bind(3, capture_id ? std::optional<std::int64_t>(capture_id->value) : std::nullopt)
        .bind(4, t)
        .bind(5, t)
        .run();
    const JobId id(db.last_insert_rowid());
    impl_->audit("job.enqueue", "job", id.value);
    tx.commit();
    return id;
}

namespace {
constexpr const char* kJobColumns =
    "id, kind, subject_id, capture_id, state, attempts, last_error, created_ms, updated_ms";
Job read_job(const Statement& st) {
    Job j;
    j.id = JobId(st.int64(0));
    j.kind = st.text(1);
    if (auto s = st.optional_int64(2)) j.subject = SubjectId(*s);
    if (auto c = st.optional_int64(3)) j.capture = CaptureId(*c);
    j.state = parse_enum(st.text(4), kJobStates, "job state");
    j.attempts = static_cast<int>(st.int64(5));
    j.last_error = st.text(6);
    j.created_ms = st.int64(7);
    j.updated_ms = st.int64(8);
    return j;
}
}  // namespace

std::optional<Job> JobQueue::claim_job() {
    impl_->require_writable();
    auto tx = impl_->write();
    static const std::string sql =
        "UPDATE jobs SET state = 'running', attempts = attempts + 1, updated_ms = ? WHERE id = "
        "(SELECT id FROM jobs WHERE state = 'queued' ORDER BY id LIMIT 1) RETURNING " +
        std::string(kJobColumns);
    std::optional<Job> job;
    {
        auto st = impl_->db->prepare(sql.c_str());
        st.bind(1, now_ms());
        if (st.step()) job = read_job(st);
        st.run();
    }
    // Listed as this process's, inside the transaction: a requeuer (also under the write lock) sees
    // the job running and owned, or queued, never running and nobody's.
    if (job) {
        detail::register_job(impl_->data_dir, job->id.value);
        job->worker_pid = ::getpid();
    }
    tx.commit();
    return job;
}

void JobQueue::finish_job(JobId job, bool succeeded, const std::string& error) {
    impl_->require_writable();
    auto& db = *impl_->db;
    auto tx = impl_->write();
    db.prepare("UPDATE jobs SET state = ?, last_error = ?, updated_ms = ? WHERE id = ?")
        .bind(1, succeeded ? "done" : "failed")
        .bind(2, error)
        .bind(3, now_ms())
        .bind(4, job.value)
        .run();
    if (db.changes() == 0) throw_error(ErrorCode::kNotFound, "unknown job " + std::to_string(job.value));
    impl_->audit(succeeded ? "job.done" : "job.failed", "job", job.value);
    detail::unregister_job(impl_->data_dir, job.value);
    tx.commit();
}

int JobQueue::requeue_stale_jobs(TimeMs stale_after_ms) {
    impl_->require_writable();
    auto& db = *impl_->db;
    auto tx = impl_->write();
    db.prepare("UPDATE jobs SET state = 'queued', last_error = 'requeued: its worker stopped', updated_ms = ? "
               "WHERE state = 'running' AND updated_ms <= ?")
        .bind(1, now_ms())
        .bind(2, now_ms() - stale_after_ms)
        .run();
    const int n = static_cast<int>(db.changes());
    if (n > 0) impl_->audit("job.requeue", "job", 0, "{\"count\":" + std::to_string(n) + "}");
    tx.commit();
    return n;
}

int JobQueue::requeue_orphaned_jobs() {
    impl_->require_writable();
    auto& db = *impl_->db;
    auto tx = impl_->write();
    const auto owners = detail::job_owners(impl_->data_dir);
    std::map<std::int64_t, bool> alive;  // by pid, asked once
    std::vector<std::int64_t> orphaned;
    {
        auto st = db.prepare("SELECT id FROM jobs WHERE state = 'running'");
        while (st.step()) {
            const std::int64_t id = st.int64(0);
            const auto owner = owners.find(id);
            if (owner == owners.end()) {
                orphaned.push_back(id);  // nobody lists it: claimed by a worker that died (or an older build)
                continue;
            }
            auto [it, fresh] = alive.try_emplace(owner->second, false);
            if (fresh) it->second = detail::worker_alive(impl_->data_dir, owner->second);
            if (!it->second) orphaned.push_back(id);
        }
    }
    for (const auto id : orphaned)
        db.prepare("UPDATE jobs SET state = 'queued', last_error = 'requeued: its worker stopped', updated_ms = ? WHERE id = ?")
            .bind(1, now_ms())
            .bind(2, id)
            .run();
    const int n = static_cast<int>(orphaned.size());
    if (n > 0) impl_->audit("job.requeue", "job", 0, "{\"count\":" + std::to_string(n) + "}");
    tx.commit();
    return n;
}

int JobQueue::retry_failed_jobs(int max_attempts) {
    impl_->require_writable();
    auto& db = *impl_->db;
    auto tx = impl_->write();
    db.prepare("UPDATE jobs SET state = 'queued', updated_ms = ? WHERE state = 'failed' AND attempts < ?")
        .bind(1, now_ms())
        .bind(2, static_cast<std::int64_t>(max_attempts))
        .run();
    const int n = static_cast<int>(db.changes());
    if (n > 0) impl_->audit("job.retry", "job", 0, "{\"count\":" + std::to_string(n) + "}");
    tx.commit();
    return n;
}

std::vector<Job> JobQueue::jobs() const {
    static const std::string sql = "SELECT " + std::string(kJobColumns) + " FROM jobs ORDER BY id";
    auto st = impl_->db->prepare(sql.c_str());
    std::vector<Job> out;
    const auto owners = detail::job_owners(impl_->data_dir);
    while (st.step()) {
        out.push_back(read_job(st));
        if (out.back().state != JobState::kRunning) continue;
        if (const auto it = owners.find(out.back().id.value); it != owners.end()) out.back().worker_pid = it->second;
    }
    return out;
}

void AuditLog::record_action(const std::string& action, const std::string& target_kind, std::int64_t target_id,
                              const std::string& detail_json) {
    impl_->require_writable();
    auto tx = impl_->write();
    impl_->audit(action.c_str(), target_kind.c_str(), target_id, detail_json);
    tx.commit();
}

std::vector<AuditEntry> AuditLog::audit_log(int limit) const {
    std::vector<AuditEntry> out;
    if (impl_->schema_version < 2) return out;
    auto st = impl_->db->prepare(
        "SELECT id, time_ms, actor, action, target_kind, target_id, detail FROM audit_log ORDER BY id DESC LIMIT ?");
    st.bind(1, limit);
    while (st.step())
        out.push_back(
            AuditEntry{st.int64(0), st.int64(1), st.text(2), st.text(3), st.text(4), st.int64(5), st.text(6)});
    return out;
}

}  // namespace facestation::storage
