// Eyes and an inner mouth for a corresponded face: the face model's generic eyeballs (sclera, iris,
// pupil), mouth socket, gums and tongue, and teeth, fitted to the face's landmarks and moved with it in
// every pose, so that the eye openings show eyes and an open mouth shows a mouth instead of the
// background. They are generic parts, not anyone's measured eyes or teeth.
//
// Fit: one similarity (Umeyama, with scale) from the model's Multi-PIE landmark vertices to the face's
// 48 landmark vertices (eyes, brows, nose, lips, chin) in the neutral; then each eyeball is moved so its
// eye's four landmarks' centre matches, and pushed back along the face's forward direction until no
// vertex is in front of the eye opening's surface; the mouth parts are moved so the inner-lip centres
// match. Motion at positions V of the face: the head's similarity from the neutral's stable landmarks
// (temples, nose, eye corners) to V's carries everything; the jaw's parts (lower teeth,
// lower gums, tongue, the socket's lower half) also follow the chin's displacement.
//
// The face's own vertices, uv and poses are never changed; `face_triangles` leaves out the triangles
// spanning each eye opening (the children of the base face's two triangles between the eye's corners and
// lids) so the eyeball behind them shows. Renders draw them again for an eye that is closed at the
// frame (they are the closed lid's skin then); the .glb cannot switch triangles per pose, so its face
// always leaves them out.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/faces/face.h"
#include "facestation/processing/face_model.h"
#include "facestation/processing/mesh_render.h"

namespace facestation::faces {

// A plain-coloured piece of a part (sclera, iris, pupil, cavity, gums, teeth).
struct PartPiece {
    std::string material;  // "sclera_l", "iris_l", "pupil_l", "mouth_cavity", "gums", "teeth", ...
    Triangles F;           // ids into FacePart::V
    processing::Rgb colour{255, 255, 255};
};

struct FacePart {
    std::string name;      // "eye_l", "eye_r", "mouth", "teeth"
    Positions V;           // #V x 3, mm, the face's frame, at the face's neutral
    Eigen::VectorXd jaw;   // #V, 0: moves with the head, 1: with the jaw (in between for the socket)
    std::vector<PartPiece> pieces;
};

struct FaceParts {
    std::vector<FacePart> parts;
    Triangles face_triangles;  // the face's triangles without the eye openings
    Triangles openings[2];     // the face's triangles spanning each eye's opening (right, left)
    Positions neutral;         // the face neutral the parts were fitted to (#V x 3)
};

// How open each eye is at positions V (right, left): the gap between its lid landmarks over the neutral's.
std::array<double, 2> eye_openness(const FaceParts& parts, const Positions& V);
// Below this openness a render draws the eye's opening triangles again: they are the closed lid's skin then.
inline constexpr double kClosedEyeOpenness = 0.5;

// Whether `face` has the corresponded topology (9,648 vertices, 18,944 triangles) the parts fit to.
bool has_part_topology(const Face& face);

// Fits the parts to `face` (its mesh.V as the neutral; iris and sclera colours from its texture when it
// has one, else plain). Throws Error(kInvalidArgument) unless has_part_topology(face).
FaceParts fit_face_parts(const Face& face, const processing::FaceModel& model);

// The parts of `face` for export and renders: nullptr when face.eyes_and_mouth is false or the face has
// not the corresponded topology; else fit_face_parts() with the default face model, kept for the faces
// seen last (keyed by the neutral's positions), so an animation fits once. Throws Error(kNotFound) from
// the face model's finder, saying that --bare leaves the parts out, when the model is missing. Thread-safe.
std::shared_ptr<const FaceParts> face_parts(const Face& face);

// Each part's vertices with the face at positions V (#face vertices x 3), in parts order.
std::vector<Positions> part_positions(const FaceParts& parts, const Positions& V);

// The face's triangles (each eye's opening left out unless the eye is closed at V, eye_openness() below
// kClosedEyeOpenness) and every part appended as one mesh at positions V, with per-vertex colours:
// `face_colours` for the face's vertices (or `base` where it is empty), each piece's colour for the
// parts. What the offscreen renders draw.
Mesh mesh_with_parts(const FaceParts& parts, const Positions& V, const Colours& face_colours, processing::Rgb base);

}  // namespace facestation::faces
