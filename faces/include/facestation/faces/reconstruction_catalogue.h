// The reconstruction's catalogue glue (processing/reconstruction.h knows no SQL).
// Training faces read from catalogue subjects (corresponded meshes with their registered colour
// images), models stored in and read from the `models` table, and a reconstruction stored as a subject
// of kind "reconstructed" that `transfer` and `export` load like a scanned one: a session, one accepted
// "neutral" capture whose files are the input photo ("photo"), the texture its uv point into
// ("colour") and the 2D landmark file ("landmarks_2d"), the fitted landmarks on the mesh as its
// landmark set, and the reconstruction as its level-4 mesh (with uv and colours).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "facestation/processing/reconstruction.h"
#include "facestation/storage/catalogue.h"

namespace facestation::faces {

inline constexpr const char* kReconstructionPurpose = "reconstruction";

// Training faces of the given subjects: per subject and pose, the newest accepted capture with a
// level-4 mesh; vertex pixels from the registered uv of its raw scan (as catalogue_faces' add_texture
// does). Throws Error(kNotFound) when a subject has no such capture.
struct CatalogueTrainingSet {
    std::vector<processing::TrainingFace> faces;
    std::vector<storage::SubjectId> subjects;
    Triangles F;
};
CatalogueTrainingSet training_set_from_catalogue(const storage::Catalogue& catalogue, const std::vector<storage::Subject>& subjects,
                                                 const std::function<void(const std::string&)>& progress = {});

// The newest reconstruction model named `name` (empty: the newest of any name). Throws
// Error(kNotFound) when there is none, kCorrupt for a blob of another format version, kUnsupported for a
// stale model (a subject it was trained on has been erased).
struct StoredReconstructionModel {
    storage::ModelInfo info;
    processing::ReconstructionModel model;
};
StoredReconstructionModel load_reconstruction_model(const storage::Catalogue& catalogue, const std::string& name);

// Stores the reconstruction in one transaction and returns the new subject.
storage::Subject store_reconstructed_subject(storage::Catalogue& catalogue, const processing::Reconstruction& r,
                                             const processing::ReconstructionModel& model, const std::string& photo_png,
                                             const processing::Landmarks2D& landmarks, const std::string& provenance_json);

}  // namespace facestation::faces
