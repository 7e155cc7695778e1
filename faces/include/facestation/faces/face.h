// A face ready to animate or export, whatever it came from: a subject scanned at this station, one
// fetched from the fleet's centre, one reconstructed from a photo, or the artificial viseme head. Pure
// data: the corresponded neutral (9,648 vertices, with the uv into its texture), the poses as a
// PoseBasis, the texture, and where it came from.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "facestation/core/mesh.h"
#include "facestation/core/range_image.h"
#include "facestation/processing/animation.h"
#include "facestation/storage/records.h"

namespace facestation::faces {

// A subject taken from the fleet's central catalogue: its station and id there, and the centre's URL.
struct FleetOrigin {
    std::string station;
    std::int64_t id = 0;
    std::string central;
};

struct Face {
    storage::Subject subject;
    storage::CaptureId neutral_capture;
    Mesh mesh;                           // corresponded neutral: mm, scanner frame; uv when textured
    processing::PoseBasis basis;         // mesh.V and one displacement matrix per pose (enrolment order, then others)
    std::optional<ColourImage> texture;  // the neutral's registered colour image (or a photo's texture)
    std::optional<FleetOrigin> origin;   // set for a subject from the fleet's centre
    // Exports and renders add the face model's generic eyeballs and inner mouth (face_parts.h) to a face
    // of the corresponded topology; false writes the bare face mesh.
    bool eyes_and_mouth = true;
};

}  // namespace facestation::faces
