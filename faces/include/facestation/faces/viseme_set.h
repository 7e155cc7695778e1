// The artificial viseme set in the catalogue, the base that speech takes its mouth shapes from: a
// subject of kind artificial whose neutral capture holds the corresponded 9,648-vertex head built from
// the face model and whose displacement matrices are the visemes (viseme_pp ...) and eyes_closed, like
// any other base.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "facestation/faces/face.h"
#include "facestation/processing/face_model.h"
#include "facestation/processing/visemes.h"
#include "facestation/storage/catalogue.h"

namespace facestation::faces {

// The pseudonym the default set is stored under.
inline constexpr const char* kVisemeSetName = "VISEMES-ICT";
// The head's vertex count a default build decimates the model's face region to.
inline constexpr int kVisemeHeadVertices = 6000;

// Builds the head from `model` (its face region decimated to `target_vertices`, keeping the model's 48
// landmark vertices `landmark_vertices`), corresponds every pose and stores the set under `name`
// (replacing the matrices of an earlier build) in one transaction. Returns the stored subject.
struct StoredVisemeSet {
    storage::Subject subject;
    processing::VisemeSet set;
};
StoredVisemeSet build_and_store_viseme_set(storage::Catalogue& catalogue, const std::string& name, const processing::FaceModel& model,
                                           const std::vector<int>& landmark_vertices, int target_vertices,
                                           const std::function<void(const std::string&)>& progress = {});

// Loads a stored set. Throws Error(kNotFound) "no viseme set NAME in the catalogue: run `facestation
// visemes build`" when there is none, kInvalidArgument when NAME is a subject but not an artificial one,
// kCorrupt when it lacks a viseme.
Face load_viseme_set(const storage::Catalogue& catalogue, const std::string& name = kVisemeSetName);

}  // namespace facestation::faces
