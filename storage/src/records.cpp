// The record values' names as the database and the subject archive store them, and the clock the
// catalogue stamps its rows with (records.h). Kept apart from the catalogue so that the archive reader
// builds without SQLite (its fuzzer does).
#include <chrono>

#include "facestation/storage/records.h"

namespace facestation::storage {

TimeMs now_ms() {
    return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
        .count();
}

// --- enum names, as stored in the database
std::string_view to_string(SessionMode v) { return v == SessionMode::kKiosk ? "kiosk" : "operator"; }
std::string_view to_string(SessionState v) {
    switch (v) {
        case SessionState::kOpen: return "open";
        case SessionState::kCompleted: return "completed";
        case SessionState::kAborted: return "aborted";
    }
    return "open";
}
std::string_view to_string(CaptureVerdict v) {
    switch (v) {
        case CaptureVerdict::kPending: return "pending";
        case CaptureVerdict::kAccepted: return "accepted";
        case CaptureVerdict::kRejected: return "rejected";
    }
    return "pending";
}
std::string_view to_string(LandmarkSource v) {
    switch (v) {
        case LandmarkSource::kManual: return "manual";
        case LandmarkSource::kAuto: return "auto";
        case LandmarkSource::kSimulated: return "simulated";
    }
    return "auto";
}
std::string_view to_string(LandmarkReview v) {
    switch (v) {
        case LandmarkReview::kNone: return "none";
        case LandmarkReview::kNeeded: return "needed";
        case LandmarkReview::kReviewed: return "reviewed";
    }
    return "none";
}
std::string_view to_string(Provenance v) {
    switch (v) {
        case Provenance::kOwn: return "own";
        case Provenance::kBase: return "base";
        case Provenance::kTransfer: return "transfer";
    }
    return "own";
}
std::string_view to_string(ModelKind v) { return v == ModelKind::kPca ? "pca" : "average_face"; }
std::string_view to_string(SubjectKind v) {
    switch (v) {
        case SubjectKind::kScanned: return "scanned";
        case SubjectKind::kReconstructed: return "reconstructed";
        case SubjectKind::kArtificial: return "artificial";
    }
    return "scanned";
}
std::string_view to_string(JobState v) {
    switch (v) {
        case JobState::kQueued: return "queued";
        case JobState::kRunning: return "running";
        case JobState::kDone: return "done";
        case JobState::kFailed: return "failed";
    }
    return "queued";
}

}  // namespace facestation::storage
