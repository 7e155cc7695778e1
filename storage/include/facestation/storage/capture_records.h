// The catalogue's sessions, captures and what processing made of them (catalogue.records()): raw
// files, landmark sets, meshes, displacement matrices and the models trained on them. One facade of
// the Catalogue's database (catalogue.h gives the durability, thread and error rules).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "facestation/storage/records.h"

namespace facestation::storage {

namespace detail {
struct CatalogueImpl;
}  // namespace detail

struct NewSession {
    SubjectId subject;
    std::string station;
    std::string operator_name;
    SessionMode mode = SessionMode::kOperator;
    std::optional<TimeMs> started_ms;  // default: now
};

class CaptureRecords {
public:
    CaptureRecords(const CaptureRecords&) = delete;
    CaptureRecords& operator=(const CaptureRecords&) = delete;

    // --- sessions and captures
    SessionId open_session(const NewSession& session);
    void set_session_state(SessionId session, SessionState state);
    std::vector<Session> sessions(SubjectId subject) const;

    // Stores the files, then the capture, in one transaction. Throws kNotFound (unknown session),
    // kInvalidArgument ("duplicate capture: ..." for a (session, pose, attempt) already present).
    CaptureId add_capture(const NewCapture& capture);
    // No capture id up to `id` is given again (schema 6 on): for a resume that found acknowledged
    // captures missing, whose loss took the id counter with it.
    void keep_capture_ids_above(CaptureId id);
    Capture capture(CaptureId id) const;  // throws kNotFound
    std::vector<Capture> captures(SessionId session) const;
    std::vector<Capture> subject_captures(SubjectId subject) const;
    void set_capture_verdict(CaptureId capture, CaptureVerdict verdict, const std::string& reason);
    // The verified bytes of a capture's raw file (kNotFound, kCorrupt).
    std::string read_raw_file(const RawFileRef& file) const;

    // --- landmarks, meshes, displacement matrices
    // Throws Error(kInvalidArgument) for names, positions and confidences that disagree in count, a
    // confidence outside [0, 1], or a model/confidence/review on a catalogue older than version 4;
    // kNotFound for an unknown capture or model.
    LandmarkSetId add_landmarks(const LandmarkSet& set);
    std::vector<LandmarkSet> landmarks(CaptureId capture) const;  // oldest first
    // An operator confirmed a set as it is (kReviewed), or asks for a review (kNeeded). kNotFound.
    void set_landmark_review(LandmarkSetId set, LandmarkReview review);
    // Captures whose newest landmark set waits for an operator's review, oldest first.
    std::vector<CaptureId> captures_needing_landmark_review() const;

    // The mesh of a capture at a subdivision level (replacing one stored before).
    void put_mesh(CaptureId capture, int level, const Mesh& mesh);
    std::optional<Mesh> mesh(CaptureId capture, int level) const;
    std::vector<int> mesh_levels(CaptureId capture) const;

    // One matrix per (subject, pose); a new one replaces the old.
    void put_displacements(const NewDisplacements& displacements);
    std::vector<StoredDisplacements> displacements(SubjectId subject) const;  // by pose

    // --- models trained on the catalogue's subjects
    ModelId add_model(const NewModel& model);
    std::vector<ModelInfo> models() const;
    std::string model_blob(ModelId model) const;

private:
    friend struct detail::CatalogueImpl;
    explicit CaptureRecords(detail::CatalogueImpl& impl) : impl_(&impl) {}
    detail::CatalogueImpl* impl_;
};

}  // namespace facestation::storage
