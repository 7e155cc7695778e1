// A catalogue subject as a Face: its corresponded neutral with the uv stored at processing time, its
// displacement matrices in enrolment order, and its texture (the neutral capture's colour image).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "facestation/faces/face.h"
#include "facestation/storage/catalogue.h"

namespace facestation::faces {

// Opens the catalogue of `dir` read-only. Throws Error(kNotFound) "no catalogue in DIR" when there is none.
storage::Catalogue open_catalogue_read_only(const std::filesystem::path& dir);

// Loads a subject (pseudonym or numeric id) with its matrices and corresponded neutral. Throws
// Error(kNotFound) "unknown subject ..." or "subject S-... has no displacement matrices: enrol and
// process it first", Error(kCorrupt) when a matrix does not fit the neutral mesh.
Face load_face(const storage::Catalogue& catalogue, const std::string& subject_key, bool with_texture);
Face load_face(const storage::Catalogue& catalogue, const storage::Subject& subject, bool with_texture);

// The subject's corresponded neutral alone (basis without poses): the one its matrices name, else its
// newest accepted neutral capture with a corresponded mesh (a subject enrolled with the neutral only, a
// face reconstructed from a photo). Throws Error(kNotFound) for an unknown subject or one without a
// corresponded neutral.
Face load_neutral(const storage::Catalogue& catalogue, const std::string& subject_key, bool with_texture);

// Every subject that has displacement matrices, in catalogue order (artificial sets left out: they
// are bases for speech, not people to average or animate).
std::vector<storage::Subject> processed_subjects(const storage::Catalogue& catalogue);

// Sets face.texture to the neutral capture's colour image and, for a mesh stored before uv were kept
// with it, gives face.mesh its uv from the raw neutral scan.
void add_texture(const storage::Catalogue& catalogue, Face& face);
// The same from the neutral's range and colour images however they were read (a fleet subject's come
// from the object store).
void add_texture_from_scan(Face& face, const RangeImage& range, ColourImage colour);

}  // namespace facestation::faces
