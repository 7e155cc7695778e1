// What the station makes of faces beyond their own poses, on Faces from the catalogue: a base's poses
// transferred onto another face's neutral (one subject's, or the average of many), and a face's
// neutral exaggerated away from the average face (caricature). The geometry is processing's
// (transfer.h, caricature.h); this is where the command line and the web server pick the faces.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "facestation/faces/face.h"
#include "facestation/processing/transfer.h"
#include "facestation/storage/catalogue.h"

namespace facestation::faces {

// The base for a transfer onto `target`: the average of every processed subject's basis except the
// target's own (a person's own expressions must not help predict them). `names` receives the averaged
// subjects' pseudonyms. Throws Error(kNotFound) when no other subject is processed.
processing::PoseBasis average_base(const storage::Catalogue& catalogue, const storage::Subject& target, std::vector<std::string>* names = nullptr,
                                   const std::function<void(const std::string&)>& progress = {});

// `base`'s poses on the target's neutral (processing::transfer_poses, by `method`: the paper's
// bounding-box scaling, the default, or deformation transfer, which folds far fewer triangles: see
// processing/README.md): the target face with the transferred basis. `result` (optional) receives the
// fit and the box scale.
Face transferred(const processing::PoseBasis& base, Face target, processing::TransferResult* result = nullptr,
                 processing::TransferMethod method = processing::TransferMethod::kBoundingBox);

// A subject's face to animate: its own poses; a face reconstructed from a photo has none of its own,
// so it gets the average base's poses transferred onto its neutral (what `transfer --base average`
// gives it), and `poses_from` (optional) says so. Throws what load_face throws for any other subject
// without matrices, and Error(kNotFound) naming what to do when no processed subject gives a base.
Face load_animatable_face(const storage::Catalogue& catalogue, const std::string& subject_key, bool with_texture,
                          std::string* poses_from = nullptr);

// The average neutral of the catalogue's processed subjects (caricature.h's average_face); `names`
// receives their pseudonyms.
Positions average_neutral(const storage::Catalogue& catalogue, std::vector<std::string>* names = nullptr);

// The face with its neutral moved from `average` by `factor` (1 returns it, 0 the average), its poses
// kept: v' = a + factor (v - a).
Face caricatured(Face face, const Positions& average, double factor);

}  // namespace facestation::faces
