// The artificial viseme head (the paper's speech extension): the paper exported visemes and eyes closed from
// FaceGen models of about 6,000 vertices whose topology differs from the scans. Here the face region of
// the ICT model is decimated to about 6,000 vertices with OpenMesh's decimater (quadric error), each
// pose is made from the model's expression shapes by a recipe (processing/data/viseme_recipes.json),
// the 48 landmarks are the decimated head's vertices that the known landmark vertices became, and
// every pose goes through the same subdivision and projection as a scan, giving a 9,648-vertex neutral
// and one displacement matrix per pose: a base that transfer_poses() moves to any subject.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/processing/animation.h"
#include "facestation/processing/correspondence.h"
#include "facestation/processing/face_model.h"

namespace facestation::processing {

// One pose of the head: ICT expression shapes and weights. A name without an _L/_R suffix means both
// sides when the model has the pair (mouthSmile -> mouthSmile_L + mouthSmile_R).
struct PoseRecipe {
    std::string pose;
    std::vector<std::pair<std::string, double>> shapes;
};

// {"poses": {"viseme_pp": {"mouthPress": 0.5, ...}, ...}}. Throws Error(kInvalidArgument) for JSON that
// does not parse, a weight outside -1..1.5 or not a number.
std::vector<PoseRecipe> parse_pose_recipes(std::string_view json);
// The compiled-in recipes: the 14 visemes (viseme_pose(1..14)) and eyes_closed.
const std::vector<PoseRecipe>& default_viseme_recipes();

// The expression weights of a recipe on `model` (53 entries). Throws Error(kInvalidArgument) naming an
// unknown shape.
Eigen::VectorXd recipe_weights(const FaceModel& model, const PoseRecipe& recipe);

struct ArtificialHeadOptions {
    int target_vertices = 6000;
    std::vector<PoseRecipe> recipes = default_viseme_recipes();
    CorrespondenceOptions correspondence;
};

struct ArtificialHead {
    Mesh mesh;                          // the decimated neutral head (mm, model frame): its own topology
    std::vector<int> model_vertex;      // per head vertex, the ICT vertex it is (decimation keeps vertices)
    std::vector<int> landmark_vertex;   // per base-face landmark (48), the head vertex marking it
    std::vector<std::string> poses;     // recipe order
    std::vector<Positions> pose_vertices;  // per pose, the head's vertices making it (same topology)
};

// Decimates the model's face region and makes every pose. `landmark_model_vertices` are the ICT
// vertices of the 48 landmarks (base-face order); they are locked so they survive the decimation.
// Throws Error(kInvalidArgument) for a target outside 500..9,000 or a landmark id outside the face region.
ArtificialHead build_artificial_head(const FaceModel& model, const std::vector<int>& landmark_model_vertices,
                                     const ArtificialHeadOptions& options = {});

// The head's 48 landmarks in pose p (-1: neutral).
Positions head_landmarks(const ArtificialHead& head, int pose = -1);

struct VisemeSet {
    Mesh neutral;      // the corresponded neutral: 9,648 vertices, the base-face topology
    PoseBasis basis;   // neutral.V and one displacement matrix per pose (corresponded pose - neutral)
    int head_vertices = 0, head_triangles = 0;
};

// Runs every pose of the head through correspond() (the head is its own scan; the landmarks are exact)
// and differences it from the neutral. No rigid alignment: every pose of the artificial head shares the
// neutral's frame exactly (the model's shapes do not move the skull), which ICP could only disturb.
VisemeSet correspond_artificial_head(const ArtificialHead& head, const CorrespondenceOptions& options = {});

}  // namespace facestation::processing
