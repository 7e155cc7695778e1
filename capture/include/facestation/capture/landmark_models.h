// The automatic landmarks' catalogue glue, shared by the station and the commands: which
// landmark sets may train the landmarks model, the training faces read from the catalogue's corresponded
// meshes, the model stored in and read from the `models` table (purpose "landmarks"), and an automatic
// fit turned into the landmark set the catalogue keeps. processing/auto_landmarks.h knows no SQL.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "facestation/processing/auto_landmarks.h"
#include "facestation/storage/catalogue.h"

namespace facestation::capture {

inline constexpr const char* kLandmarksPurpose = "landmarks";

// Whether a capture whose newest landmark set is `set` may train the landmarks model: placed by an
// operator or the simulated operator, or an automatic fit an operator has reviewed. Never an automatic
// set nobody looked at, confident or not: the model must not learn its own mistakes (the operator's
// corrections are what it learns from).
bool trains_landmark_model(const storage::LandmarkSet& set);

struct LandmarkTrainingSet {
    std::vector<processing::LandmarkTrainingFace> faces;
    std::vector<storage::SubjectId> subjects;  // those with at least one face, in the order given
    std::vector<std::string> skipped;          // "<pseudonym> <pose>: <why>", for the report
};

// Per scanned subject and pose, the newest accepted capture with a level-4 mesh; its face is used when
// its newest landmark set trains the model (trains_landmark_model). A subject's expressions are used
// only with its neutral (the expression space is displacements from it). Subjects of other kinds
// (reconstructed, artificial) are skipped: their meshes are a model's output, not a scan.
LandmarkTrainingSet landmark_training_set(const storage::Catalogue& catalogue, const std::vector<storage::Subject>& subjects,
                                          const std::function<void(const std::string&)>& progress = {});

struct StoredLandmarkModel {
    storage::ModelInfo info;
    processing::LandmarkModel model;
};

// The newest landmarks model named `name` (empty: the newest of any name); nullopt when there is none.
// Throws Error(kCorrupt) for a blob of another format version, Error(kUnsupported) for a stale model (a
// subject it was trained on has been erased).
std::optional<StoredLandmarkModel> find_landmark_model(const storage::Catalogue& catalogue, const std::string& name = {});
// The same, but Error(kNotFound) when there is none ("no landmarks model in the catalogue: run
// `facestation model train --kind landmarks`").
StoredLandmarkModel load_landmark_model(const storage::Catalogue& catalogue, const std::string& name = {});

// Stores a trained model with its training set (purpose "landmarks", LandmarkModel::kFormatVersion).
storage::ModelId store_landmark_model(storage::Catalogue& catalogue, const std::string& name, const processing::LandmarkModel& model,
                                      const std::vector<storage::SubjectId>& training_set);

// When the station places landmarks itself: never, whenever the catalogue has a fitting model, or
// always (an enrolment refuses to start without one).
enum class AutoLandmarkMode { kOff, kAuto, kOn };
std::string_view auto_landmark_mode_name(AutoLandmarkMode mode);  // "off", "auto", "on"
std::optional<AutoLandmarkMode> parse_auto_landmark_mode(const std::string& text);

// The model a station uses: the newest landmarks model named `name` (empty: any) trained on at least
// `min_subjects` subjects. nullopt (with `why` saying why, when given) in mode kOff or when there is
// none; in mode kOn that is an error instead: Error(kNotFound) for no model, Error(kInvalidArgument)
// for too few subjects, Error(kCorrupt) for an older format, Error(kUnsupported) for a stale model (in
// kAuto such models are passed over).
std::optional<StoredLandmarkModel> station_landmark_model(const storage::Catalogue& catalogue, AutoLandmarkMode mode, int min_subjects,
                                                          const std::string& name, std::string* why = nullptr);

// The landmark set of an automatic fit: source auto, the model, per-landmark confidences, and the
// review state (kNeeded when the fit asks for an operator, else kNone) with its reasons.
storage::LandmarkSet landmark_set_from_fit(storage::CaptureId capture, const processing::AutoLandmarks& fit,
                                           const storage::ModelInfo& model);

// "; "-joined reasons, as the catalogue keeps them.
std::string join_reasons(const std::vector<std::string>& reasons);

}  // namespace facestation::capture
