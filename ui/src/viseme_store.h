// Internal to ui/: the artificial viseme set in the catalogue (visemes_command.cpp), shared with `speak`.
// It is a subject of kind artificial whose neutral capture holds the corresponded 9,648-vertex head and
// whose displacement matrices are the visemes (viseme_pp ...) and eyes_closed, like any other base.
#pragma once

#include <string>

#include "animation_io.h"
#include "facestation/processing/visemes.h"
#include "facestation/storage/catalogue.h"

namespace facestation::ui {

// The pseudonym the default set is stored under.
inline constexpr const char* kVisemeSetName = "VISEMES-ICT";

// Builds the head from the face model (decimated to `target_vertices`), corresponds every pose and
// stores the set under `name` (replacing the matrices of an earlier build). Returns the stored subject.
struct StoredVisemeSet {
    storage::Subject subject;
    processing::VisemeSet set;
};
StoredVisemeSet build_and_store_viseme_set(storage::Catalogue& catalogue, const std::string& name, int target_vertices, bool quiet);

// Loads a stored set. Throws Error(kNotFound) "no viseme set NAME in the catalogue: run `facestation
// visemes build`" when there is none, kInvalidArgument when NAME is a subject but not an artificial one.
SubjectFace load_viseme_set(const storage::Catalogue& catalogue, const std::string& name = kVisemeSetName);

}  // namespace facestation::ui
