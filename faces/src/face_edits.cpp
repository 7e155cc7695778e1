// Transfer and caricature on catalogue faces (face_edits.h).
#include "facestation/faces/face_edits.h"

#include "facestation/core/error.h"
#include "facestation/faces/catalogue_faces.h"
#include "facestation/processing/caricature.h"

namespace facestation::faces {

processing::PoseBasis average_base(const storage::Catalogue& catalogue, const storage::Subject& target, std::vector<std::string>* names,
                                   const std::function<void(const std::string&)>& progress) {
    std::vector<processing::PoseBasis> bases;
    for (const auto& s : processed_subjects(catalogue)) {
        if (s.id == target.id) continue;
        if (progress) progress("loading " + s.pseudonym + " for the average base");
        bases.push_back(load_face(catalogue, s, false).basis);
        if (names) names->push_back(s.pseudonym);
    }
    if (bases.empty()) throw_error(ErrorCode::kNotFound, "the average base needs at least one processed subject besides " + target.pseudonym);
    return processing::average_pose_basis(bases);
}

Face transferred(const processing::PoseBasis& base, Face target, processing::TransferResult* result, processing::TransferMethod method) {
    processing::TransferOptions o;
    o.method = method;
    auto r = processing::transfer_poses(base, target.mesh.V, o);
    target.basis = std::move(r.target);
    if (result) {
        result->target_to_base = r.target_to_base;
        result->scale = r.scale;
    }
    return target;
}

Face load_animatable_face(const storage::Catalogue& catalogue, const std::string& subject_key, bool with_texture, std::string* poses_from) {
    const auto subject = catalogue.registry().resolve_subject(subject_key);
    if (subject.kind != storage::SubjectKind::kReconstructed || !catalogue.records().displacements(subject.id).empty()) {
        if (poses_from) *poses_from = "own";
        return load_face(catalogue, subject, with_texture);
    }
    Face face = load_neutral(catalogue, subject.pseudonym, with_texture);
    std::vector<std::string> names;
    processing::PoseBasis base;
    try {
        base = average_base(catalogue, subject, &names);
    } catch (const Error& e) {
        if (e.code() != ErrorCode::kNotFound) throw;
        throw_error(ErrorCode::kNotFound, "subject " + subject.pseudonym +
                                              " was reconstructed from a photo and has no poses of its own; they come from the average of "
                                              "the processed subjects, and there is none: enrol and process someone first");
    }
    if (poses_from) *poses_from = "average base of " + std::to_string(names.size()) + " subjects";
    return transferred(base, std::move(face));
}

Positions average_neutral(const storage::Catalogue& catalogue, std::vector<std::string>* names) {
    std::vector<Positions> neutrals;
    for (const auto& s : processed_subjects(catalogue)) {
        neutrals.push_back(load_neutral(catalogue, s.pseudonym, false).mesh.V);
        if (names) names->push_back(s.pseudonym);
    }
    if (neutrals.empty()) throw_error(ErrorCode::kNotFound, "the average face needs at least one processed subject");
    return processing::average_face(neutrals);
}

Face caricatured(Face face, const Positions& average, double factor) {
    face.basis.neutral = processing::caricature(face.basis.neutral, average, factor);
    face.mesh.V = face.basis.neutral;
    return face;
}

}  // namespace facestation::faces
