// The automatic landmarks' catalogue glue (landmark_models.h).
#include "facestation/capture/landmark_models.h"

#include <algorithm>
#include <map>

#include "facestation/core/error.h"
#include "facestation/core/pose.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/correspondence.h"

namespace facestation::capture {

bool trains_landmark_model(const storage::LandmarkSet& set) {
    switch (set.source) {
        case storage::LandmarkSource::kManual:
        case storage::LandmarkSource::kSimulated: return true;
        case storage::LandmarkSource::kAuto: return set.review == storage::LandmarkReview::kReviewed;
    }
    return false;
}

std::string join_reasons(const std::vector<std::string>& reasons) {
    std::string out;
    for (const auto& r : reasons) out += (out.empty() ? "" : "; ") + r;
    return out;
}

LandmarkTrainingSet landmark_training_set(const storage::Catalogue& catalogue, const std::vector<storage::Subject>& subjects,
                                          const std::function<void(const std::string&)>& progress) {
    LandmarkTrainingSet out;
    const int vertices = processing::kTableOne[4].vertices;
    for (const auto& s : subjects) {
        if (s.kind != storage::SubjectKind::kScanned) {
            out.skipped.push_back(s.pseudonym + ": not a scanned subject (" + std::string(storage::to_string(s.kind)) + ")");
            continue;
        }
        std::map<std::string, storage::Capture> newest;  // per pose, the newest accepted capture with a level-4 mesh
        for (const auto& c : catalogue.records().subject_captures(s.id)) {
            if (c.verdict != storage::CaptureVerdict::kAccepted) continue;
            const auto levels = catalogue.records().mesh_levels(c.id);
            if (std::find(levels.begin(), levels.end(), 4) == levels.end()) continue;
            auto it = newest.find(c.pose);
            if (it == newest.end() || it->second.id < c.id) newest[c.pose] = c;
        }
        std::vector<processing::LandmarkTrainingFace> faces;
        bool has_neutral = false;
        for (const auto& [pose, c] : newest) {
            const auto sets = catalogue.records().landmarks(c.id);
            if (sets.empty()) {
                out.skipped.push_back(s.pseudonym + " " + pose + ": no landmarks");
                continue;
            }
            if (!trains_landmark_model(sets.back())) {
                out.skipped.push_back(s.pseudonym + " " + pose + ": automatic landmarks not reviewed by an operator");
                continue;
            }
            const auto mesh = catalogue.records().mesh(c.id, 4);
            if (!mesh || mesh->V.rows() != vertices) {
                out.skipped.push_back(s.pseudonym + " " + pose + ": level-4 mesh of " + std::to_string(mesh ? mesh->V.rows() : 0) +
                                      " vertices, not " + std::to_string(vertices));
                continue;
            }
            has_neutral = has_neutral || is_neutral(pose);
            faces.push_back({s.pseudonym, pose, mesh->V});
        }
        if (!has_neutral) {
            // Say it once: the neutral's own reason is listed already when it was there but unusable.
            if (newest.count(std::string(kNeutralPoseName)) == 0) out.skipped.push_back(s.pseudonym + ": no accepted neutral with a corresponded mesh");
            if (!faces.empty()) out.skipped.push_back(s.pseudonym + ": " + std::to_string(faces.size()) + " expression(s) left out with the neutral");
            continue;
        }
        // The neutral first: the expression space is measured from it.
        std::stable_partition(faces.begin(), faces.end(), [](const auto& f) { return is_neutral(f.pose); });
        if (progress) progress("read " + s.pseudonym + " (" + std::to_string(faces.size()) + " poses)");
        for (auto& f : faces) out.faces.push_back(std::move(f));
        out.subjects.push_back(s.id);
    }
    return out;
}

std::optional<StoredLandmarkModel> find_landmark_model(const storage::Catalogue& catalogue, const std::string& name) {
    std::optional<storage::ModelInfo> best;
    for (const auto& m : catalogue.records().models())
        if (m.purpose == kLandmarksPurpose && (name.empty() || m.name == name) && (!best || best->id < m.id)) best = m;
    if (!best) return std::nullopt;
    if (best->format_version != processing::LandmarkModel::kFormatVersion)
        throw_error(ErrorCode::kCorrupt, "landmarks model \"" + best->name + "\" has format version " + std::to_string(best->format_version) +
                                             "; retrain it with `facestation model train --kind landmarks`");
    // Erasing a subject marks the models trained on them stale (catalogue_maintenance.cpp): the model's
    // mean and modes carry that person's face, so it must not place anybody's landmarks any more.
    if (best->stale)
        throw_error(ErrorCode::kUnsupported, "landmarks model \"" + best->name +
                                                 "\" is stale (a subject it was trained on was erased); retrain it with "
                                                 "`facestation model train --kind landmarks`");
    return StoredLandmarkModel{*best, processing::deserialise_landmark_model(catalogue.records().model_blob(best->id))};
}

StoredLandmarkModel load_landmark_model(const storage::Catalogue& catalogue, const std::string& name) {
    auto found = find_landmark_model(catalogue, name);
    if (!found)
        throw_error(ErrorCode::kNotFound,
                    name.empty() ? std::string("no landmarks model in the catalogue: run `facestation model train --kind landmarks`")
                                 : "no landmarks model named \"" + name + "\" (see `facestation model list`)");
    return std::move(*found);
}

storage::ModelId store_landmark_model(storage::Catalogue& catalogue, const std::string& name, const processing::LandmarkModel& model,
                                      const std::vector<storage::SubjectId>& training_set) {
    return catalogue.records().add_model(storage::NewModel(storage::ModelKind::kPca, name, processing::serialise_landmark_model(model), training_set,
                                                 kLandmarksPurpose, processing::LandmarkModel::kFormatVersion));
}

std::string_view auto_landmark_mode_name(AutoLandmarkMode mode) {
    switch (mode) {
        case AutoLandmarkMode::kOff: return "off";
        case AutoLandmarkMode::kAuto: return "auto";
        case AutoLandmarkMode::kOn: return "on";
    }
    return "auto";
}

std::optional<AutoLandmarkMode> parse_auto_landmark_mode(const std::string& text) {
    for (auto m : {AutoLandmarkMode::kOff, AutoLandmarkMode::kAuto, AutoLandmarkMode::kOn})
        if (auto_landmark_mode_name(m) == text) return m;
    return std::nullopt;
}

std::optional<StoredLandmarkModel> station_landmark_model(const storage::Catalogue& catalogue, AutoLandmarkMode mode, int min_subjects,
                                                          const std::string& name, std::string* why) {
    if (mode == AutoLandmarkMode::kOff) return std::nullopt;
    const bool required = mode == AutoLandmarkMode::kOn;
    std::string reason;
    std::optional<StoredLandmarkModel> found;
    try {
        found = find_landmark_model(catalogue, name);
    } catch (const Error& e) {
        if (required || (e.code() != ErrorCode::kCorrupt && e.code() != ErrorCode::kUnsupported)) throw;
        reason = e.what();  // an older format, or stale: the operator places the landmarks until it is retrained
    }
    if (found) {
        const int n = static_cast<int>(found->model.training_subjects.size());
        if (n >= min_subjects) return found;
        reason = "landmarks model \"" + found->info.name + "\" has " + std::to_string(n) + " subjects, needs >= " + std::to_string(min_subjects);
        if (required) throw_error(ErrorCode::kInvalidArgument, reason);
    } else if (reason.empty()) {
        reason = name.empty() ? std::string("no landmarks model in the catalogue: run `facestation model train --kind landmarks`")
                              : "no landmarks model named \"" + name + "\" (see `facestation model list`)";
        if (required) throw_error(ErrorCode::kNotFound, reason);
    }
    if (why) *why = reason;
    return std::nullopt;
}

storage::LandmarkSet landmark_set_from_fit(storage::CaptureId capture, const processing::AutoLandmarks& fit,
                                           const storage::ModelInfo& model) {
    storage::LandmarkSet set;
    set.capture = capture;
    set.source = storage::LandmarkSource::kAuto;
    set.author = "landmarks model \"" + model.name + "\"";
    for (const auto& l : processing::base_face().landmarks) set.names.push_back(l.name);
    set.positions = fit.positions;
    set.model = model.id;
    // The catalogue refuses values outside [0, 1]; a NaN from a degenerate fit counts as no confidence.
    auto unit = [](double c) { return c >= 0.0 ? std::min(c, 1.0) : 0.0; };
    set.confidence.reserve(fit.confidence.size());
    for (double c : fit.confidence) set.confidence.push_back(unit(c));
    set.overall_confidence = unit(fit.overall_confidence);
    set.review = fit.needs_review ? storage::LandmarkReview::kNeeded : storage::LandmarkReview::kNone;
    set.review_reasons = join_reasons(fit.review_reasons);
    return set;
}

}  // namespace facestation::capture
