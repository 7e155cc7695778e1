// A catalogue subject as a Face (catalogue_faces.h).
#include "facestation/faces/catalogue_faces.h"

#include <algorithm>

#include "facestation/core/error.h"
#include "facestation/core/pose.h"
#include "facestation/processing/scan_mesh.h"
#include "facestation/processing/texture_coordinates.h"
#include "facestation/storage/capture_files.h"
#include "facestation/storage/provenance.h"

namespace facestation::faces {

namespace fs = std::filesystem;

storage::Catalogue open_catalogue_read_only(const fs::path& dir) {
    std::error_code ec;
    if (!fs::exists(dir / "catalogue.db", ec))
        throw_error(ErrorCode::kNotFound, "no catalogue in " + dir.string() + " (give --data, or enrol someone first)");
    storage::CatalogueOptions o;
    o.read_only = true;
    return storage::Catalogue(dir, o);
}

namespace {

storage::CaptureId neutral_capture_of(const storage::Subject& subject, const storage::StoredDisplacements& d) {
    const auto neutral = storage::decode_provenance(d.provenance_detail).neutral_capture;
    if (!neutral)
        throw_error(ErrorCode::kCorrupt, "subject " + subject.pseudonym + ": the " + d.pose +
                                             " matrix does not name its neutral capture (provenance_detail); reprocess the subject");
    return *neutral;
}

// The newest accepted neutral capture that has a corresponded mesh: the neutral of a subject enrolled
// with the neutral only (no matrices), e.g. a transfer target.
std::optional<storage::CaptureId> newest_corresponded_neutral(const storage::Catalogue& catalogue, const storage::Subject& subject) {
    std::optional<storage::CaptureId> best;
    for (const auto& c : catalogue.records().subject_captures(subject.id)) {
        if (!is_neutral(c.pose) || c.verdict != storage::CaptureVerdict::kAccepted) continue;
        const auto levels = catalogue.records().mesh_levels(c.id);
        if (std::find(levels.begin(), levels.end(), 4) == levels.end()) continue;
        if (!best || *best < c.id) best = c.id;
    }
    return best;
}

Mesh corresponded_mesh(const storage::Catalogue& catalogue, const storage::Subject& subject, storage::CaptureId capture) {
    auto mesh = catalogue.records().mesh(capture, 4);
    if (!mesh)
        throw_error(ErrorCode::kNotFound, "subject " + subject.pseudonym + " has no corresponded neutral mesh (capture " +
                                              std::to_string(capture.value) + "): process it first");
    return std::move(*mesh);
}

}  // namespace

Face load_face(const storage::Catalogue& catalogue, const storage::Subject& subject, bool with_texture) {
    auto matrices = catalogue.records().displacements(subject.id);
    if (matrices.empty())
        throw_error(ErrorCode::kNotFound, "subject " + subject.pseudonym + " has no displacement matrices: enrol and process it first");
    std::stable_sort(matrices.begin(), matrices.end(), [](const auto& a, const auto& b) {
        const int ra = pose_rank(a.pose), rb = pose_rank(b.pose);
        return ra != rb ? ra < rb : a.pose < b.pose;
    });
    Face face;
    face.subject = subject;
    face.neutral_capture = neutral_capture_of(subject, matrices.front());
    for (const auto& m : matrices)
        if (neutral_capture_of(subject, m) != face.neutral_capture)
            throw_error(ErrorCode::kCorrupt, "subject " + subject.pseudonym +
                                                 ": its matrices refer to different neutral captures; reprocess the subject");
    face.mesh = corresponded_mesh(catalogue, subject, face.neutral_capture);
    face.basis.neutral = face.mesh.V;
    for (const auto& m : matrices) {
        if (m.D.rows() != face.mesh.V.rows())
            throw_error(ErrorCode::kCorrupt, "subject " + subject.pseudonym + ": the " + m.pose + " matrix has " +
                                                 std::to_string(m.D.rows()) + " rows, its neutral mesh " +
                                                 std::to_string(face.mesh.V.rows()) + " vertices");
        face.basis.names.push_back(m.pose);
        face.basis.displacements.emplace_back(m.D.cast<double>());
    }
    processing::validate_pose_basis(face.basis);
    if (with_texture) add_texture(catalogue, face);
    return face;
}

Face load_face(const storage::Catalogue& catalogue, const std::string& subject_key, bool with_texture) {
    return load_face(catalogue, catalogue.registry().resolve_subject(subject_key), with_texture);
}

Face load_neutral(const storage::Catalogue& catalogue, const std::string& subject_key, bool with_texture) {
    const auto subject = catalogue.registry().resolve_subject(subject_key);
    if (!catalogue.records().displacements(subject.id).empty()) {
        auto face = load_face(catalogue, subject, with_texture);
        face.basis.names.clear();
        face.basis.displacements.clear();
        return face;
    }
    const auto capture = newest_corresponded_neutral(catalogue, subject);
    if (!capture)
        throw_error(ErrorCode::kNotFound, "subject " + subject.pseudonym + " has no corresponded neutral mesh: enrol and process it first");
    Face face;
    face.subject = subject;
    face.neutral_capture = *capture;
    face.mesh = corresponded_mesh(catalogue, subject, *capture);
    face.basis.neutral = face.mesh.V;
    if (with_texture) add_texture(catalogue, face);
    return face;
}

std::vector<storage::Subject> processed_subjects(const storage::Catalogue& catalogue) {
    std::vector<storage::Subject> out;
    for (auto& s : catalogue.registry().subjects())
        if (s.kind != storage::SubjectKind::kArtificial && !catalogue.records().displacements(s.id).empty()) out.push_back(std::move(s));
    return out;
}

void add_texture(const storage::Catalogue& catalogue, Face& face) {
    const auto capture = catalogue.records().capture(face.neutral_capture);
    if (face.mesh.uv.rows() == face.mesh.V.rows() && face.mesh.V.rows() > 0) {
        // The uv were stored with the corresponded mesh (processing/texture_coordinates.h), or a face
        // reconstructed from a photo carries uv into its stored texture: the colour image is all it needs.
        face.texture = storage::read_capture_colour_image(catalogue, capture);
        return;
    }
    // A mesh corresponded before its uv were kept: take them from the raw scan as processing does.
    add_texture_from_scan(face, storage::read_capture_range_image(catalogue, capture), storage::read_capture_colour_image(catalogue, capture));
}

void add_texture_from_scan(Face& face, const RangeImage& range, ColourImage colour) {
    if (face.mesh.uv.rows() != face.mesh.V.rows() || face.mesh.V.rows() == 0) {
        const processing::ScanMesh raw = processing::mesh_from_range_image(range, &colour);
        face.mesh.uv = processing::texture_coordinates(raw.mesh, face.mesh.V);
    }
    face.texture = std::move(colour);
}

}  // namespace facestation::faces
