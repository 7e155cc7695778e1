// The values the catalogue stores and returns: plain aggregates, one per table (README.md gives the
// schema). Times are milliseconds since the Unix epoch, UTC. Positions are millimetres, face frame.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/storage/blob_format.h"
#include "facestation/storage/ids.h"

namespace facestation::storage {

using TimeMs = std::int64_t;
TimeMs now_ms();

// Where a subject's face came from: scanned at a station, reconstructed from one photograph, or an
// artificial head (the viseme set of the speech feature). Transfer and export treat them alike.
enum class SubjectKind { kScanned, kReconstructed, kArtificial };

struct Subject {
    SubjectId id;
    std::string pseudonym;                    // unique, pseudonymous ("S-4K7Q2M"), never a real name
    std::optional<std::string> display_name;  // personal data: erased with the subject
    TimeMs created_ms = 0;
    SubjectKind kind = SubjectKind::kScanned;
    std::string provenance_json = "{}";  // how a non-scanned face was made (photo hash, method, model, ...)
};

struct NewSubject {
    // A constructor rather than an aggregate so that {pseudonym, name} still reads as a scanned
    // subject without -Wmissing-field-initializers at every call site.
    NewSubject(std::string pseudonym_ = {}, std::optional<std::string> display_name_ = {},
               SubjectKind kind_ = SubjectKind::kScanned, std::string provenance_json_ = "{}")
        : pseudonym(std::move(pseudonym_)),
          display_name(std::move(display_name_)),
          kind(kind_),
          provenance_json(std::move(provenance_json_)) {}
    std::string pseudonym;  // empty: the catalogue generates one
    std::optional<std::string> display_name;
    SubjectKind kind = SubjectKind::kScanned;
    std::string provenance_json = "{}";  // must be a JSON object
};

struct ConsentRecord {
    ConsentId id;
    SubjectId subject;
    std::vector<std::string> purposes;  // e.g. "capture", "research", "model_training"
    TimeMs given_ms = 0;
    std::string operator_name;
    std::optional<TimeMs> withdrawn_ms;
    std::optional<std::string> withdrawn_by;
};

enum class SessionMode { kKiosk, kOperator };
enum class SessionState { kOpen, kCompleted, kAborted };

struct Session {
    SessionId id;
    SubjectId subject;
    std::string station;
    std::string operator_name;
    SessionMode mode = SessionMode::kOperator;
    SessionState state = SessionState::kOpen;
    TimeMs started_ms = 0;
    std::optional<TimeMs> ended_ms;
};

enum class CaptureVerdict { kPending, kAccepted, kRejected };

// A raw file handed to add_capture: stored in the file store, referenced by the capture under `role`.
struct NewRawFile {
    std::string role;  // "scan", "texture", ... unique within the capture
    std::string kind;  // file format, used as the extension on export: "ply", "png", "bin"
    std::string bytes;
};

struct RawFileRef {
    std::string role;
    std::string kind;
    std::string sha256;
    std::int64_t size = 0;
};

struct NewCapture {
    SessionId session;
    std::string pose;                                   // "neutral", "smile", ...
    int attempt = 1;                                    // (session, pose, attempt) is unique
    std::map<std::string, std::string> device_serials;  // device role -> serial
    std::string settings_json = "{}";                   // device settings as a JSON object
    std::map<std::string, double> quality;              // quality figures by name
    std::optional<TimeMs> captured_ms;                  // default: now
    CaptureVerdict verdict = CaptureVerdict::kPending;
    std::string verdict_reason;
    std::vector<NewRawFile> files;
};

struct Capture {
    CaptureId id;
    SessionId session;
    SubjectId subject;
    std::string pose;
    int attempt = 1;
    std::map<std::string, std::string> device_serials;
    std::string settings_json;
    std::map<std::string, double> quality;
    TimeMs captured_ms = 0;
    CaptureVerdict verdict = CaptureVerdict::kPending;
    std::string verdict_reason;
    std::vector<RawFileRef> files;
};

enum class LandmarkSource { kManual, kAuto, kSimulated };

// Whether somebody looked at a set: kNone (nobody was asked: an operator's or the simulator's set, or
// an automatic one the fit was sure of), kNeeded (an automatic fit below its confidence threshold,
// waiting for an operator), kReviewed (an operator confirmed or corrected it). Only sets placed by a
// person or reviewed by one train the landmarks model, so that it never learns its own mistakes.
enum class LandmarkReview { kNone, kNeeded, kReviewed };

struct LandmarkSet {
    LandmarkSetId id;  // ignored by add_landmarks
    CaptureId capture;
    LandmarkSource source = LandmarkSource::kAuto;
    std::string author;              // operator or algorithm name
    TimeMs created_ms = 0;           // 0: now
    std::vector<std::string> names;  // one per row of positions (storage does not know the base face)
    Positions positions;             // #L x 3, mm
    // Since schema version 4 (defaults keep the older brace-initialised call sites valid):
    std::optional<ModelId> model = {};                 // the landmarks model that placed an automatic set
    std::vector<double> confidence = {};               // per row of positions, [0, 1]; empty: not measured
    std::optional<double> overall_confidence = {};     // [0, 1], the fit's own
    LandmarkReview review = LandmarkReview::kNone;
    std::string review_reasons = {};                   // why a review is needed, "; "-separated
};

enum class Provenance { kOwn, kBase, kTransfer };

struct NewDisplacements {
    SubjectId subject;
    std::string pose;
    std::optional<CaptureId> capture;  // the capture it was computed from (kOwn)
    Provenance provenance = Provenance::kOwn;
    std::string provenance_detail;  // stored form of a MatrixProvenance: encode_provenance/decode_provenance (provenance.h)
    Displacements D;                // #V x 3 float32, mm
};

struct StoredDisplacements {
    SubjectId subject;
    std::string pose;
    std::optional<CaptureId> capture;
    Provenance provenance = Provenance::kOwn;
    std::string provenance_detail;
    TimeMs created_ms = 0;
    Displacements D;
};

enum class ModelKind { kAverageFace, kPca };

struct NewModel {
    // A constructor for the same reason as NewSubject's: purpose and format version are optional.
    NewModel(ModelKind kind_ = ModelKind::kAverageFace, std::string name_ = {}, std::string blob_ = {},
             std::vector<SubjectId> training_set_ = {}, std::string purpose_ = {}, int format_version_ = 1)
        : kind(kind_),
          name(std::move(name_)),
          blob(std::move(blob_)),
          training_set(std::move(training_set_)),
          purpose(std::move(purpose_)),
          format_version(format_version_) {}
    ModelKind kind = ModelKind::kAverageFace;
    std::string name;
    std::string blob;  // the model's own serialisation (opaque to storage)
    std::vector<SubjectId> training_set;
    std::string purpose;     // what the model is for: "reconstruction", "landmarks", ... ("" for none)
    int format_version = 1;  // of the blob's serialisation, checked by its reader
};

struct ModelInfo {
    ModelId id;
    ModelKind kind = ModelKind::kAverageFace;
    std::string purpose;
    int format_version = 1;
    std::string name;
    TimeMs created_ms = 0;
    bool stale = false;  // a training subject was erased since it was built
    std::vector<SubjectId> training_set;
};

enum class JobState { kQueued, kRunning, kDone, kFailed };

struct Job {
    JobId id;
    std::string kind;  // "correspond", "displacements", ...
    std::optional<SubjectId> subject;
    std::optional<CaptureId> capture;
    JobState state = JobState::kQueued;
    int attempts = 0;
    std::string last_error;
    TimeMs created_ms = 0;
    TimeMs updated_ms = 0;
    std::optional<std::int64_t> worker_pid;  // running: the process running it (from its worker file)
};

struct AuditEntry {
    std::int64_t id = 0;
    TimeMs time_ms = 0;
    std::string actor;
    std::string action;       // "subject.create", "capture.add", "subject.erase", ...
    std::string target_kind;  // "subject", "capture", ...
    std::int64_t target_id = 0;
    std::string detail_json;  // never personal data: ids and counts only
};

std::string_view to_string(SessionMode v);
std::string_view to_string(SessionState v);
std::string_view to_string(CaptureVerdict v);
std::string_view to_string(LandmarkSource v);
std::string_view to_string(LandmarkReview v);
std::string_view to_string(Provenance v);
std::string_view to_string(ModelKind v);
std::string_view to_string(SubjectKind v);
std::string_view to_string(JobState v);

}  // namespace facestation::storage
