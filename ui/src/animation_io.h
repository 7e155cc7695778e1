// Internal to ui/: what the animation commands (animation_commands.cpp) and the demo share: a catalogue
// subject loaded as a PoseBasis with its corresponded neutral mesh and texture, timelines, and the
// writers of .glb / .ply / .png / .mp4 outputs and of the paper's figures.
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/core/range_image.h"
#include "facestation/processing/animation.h"
#include "facestation/processing/gltf_export.h"
#include "facestation/processing/mesh_render.h"
#include "facestation/storage/catalogue.h"

namespace facestation::ui {

// The six universal expressions in the enrolment plan's order (the paper's Fig. 4 and 5 rows).
const std::vector<std::string>& expression_poses();

// A pose's place in the enrolment plan (plan order, then any others after it): the order of a basis's poses.
int pose_plan_rank(const std::string& pose);

// --data as given, else storage::default_data_dir().
std::filesystem::path data_dir_or_default(const std::string& data);

// Opens the catalogue of `dir` read-only. Throws Error(kNotFound) "no catalogue in DIR" when there is none.
storage::Catalogue open_catalogue_read_only(const std::filesystem::path& dir);

// A catalogue subject as the animation functions want it.
struct SubjectFace {
    storage::Subject subject;
    storage::CaptureId neutral_capture;
    Mesh mesh;                    // corresponded neutral: 9,648 vertices, mm, scanner frame; uv when textured
    processing::PoseBasis basis;  // mesh.V and one displacement matrix per pose (plan order, then others)
    std::optional<ColourImage> texture;  // the neutral's registered colour image, when textured
};

// Loads a subject (pseudonym or numeric id) with its matrices and corresponded neutral. Throws
// Error(kNotFound) "unknown subject ..." or "subject S-... has no displacement matrices: enrol and
// process it first", Error(kCorrupt) when a matrix does not fit the neutral mesh.
SubjectFace load_subject_face(const storage::Catalogue& catalogue, const std::string& subject_key, bool with_texture);
SubjectFace load_subject_face(const storage::Catalogue& catalogue, const storage::Subject& subject, bool with_texture);

// The subject's corresponded neutral alone (basis without poses): the one its matrices name, else its
// newest accepted neutral capture with a corresponded mesh (a subject enrolled with the neutral only).
// Throws Error(kNotFound) for an unknown subject or one without a corresponded neutral.
SubjectFace load_subject_neutral(const storage::Catalogue& catalogue, const std::string& subject_key, bool with_texture);

// Every subject that has displacement matrices, in catalogue order.
std::vector<storage::Subject> processed_subjects(const storage::Catalogue& catalogue);

// Gives face.mesh per-vertex uv into the neutral capture's colour image and sets face.texture.
void add_texture(const storage::Catalogue& catalogue, SubjectFace& face);
// The same from the neutral's range and colour images however they were read (a fleet subject's
// come from the object store).
void add_texture_from_scan(SubjectFace& face, const RangeImage& range, ColourImage colour);

// Per-vertex colours of a textured mesh (the texel at each vertex's uv); empty without uv/texture.
Colours texture_colours(const Mesh& mesh, const std::optional<ColourImage>& texture);

// --- timelines
// Each pose in turn rises from rest to full and back, `seconds_per_pose` each, eased (the export's
// default animation).
processing::Timeline demo_timeline(const std::vector<std::string>& poses, double seconds_per_pose = 1.0);
// Reads and parses a timeline JSON file. Throws Error(kNotFound) for a missing file, kInvalidArgument as
// parse_timeline().
processing::Timeline read_timeline_file(const std::filesystem::path& path);
// Per-frame weights of `timeline` at `fps` as rows over basis.names (0 for poses it does not name).
// Throws Error(kInvalidArgument) for a pose the basis does not have.
struct FrameWeights {
    std::vector<double> times_s;
    Eigen::MatrixXd weights;  // #frames x #basis poses
};
FrameWeights timeline_frames(const processing::PoseBasis& basis, const processing::Timeline& timeline, double fps);
// The same as a glTF morph-weight animation.
processing::WeightTimeline to_gltf_animation(const FrameWeights& frames, const std::string& name);

// --- outputs
// The glTF face: the mesh's triangles (and uv, texture when given) with `basis` as morph targets.
processing::GltfFace gltf_face(const Mesh& topology, const processing::PoseBasis& basis, const std::optional<ColourImage>& texture);

// The box every frame of an animation of `basis` is framed in (neutral and each full pose), so the
// camera stays put.
Eigen::AlignedBox3d framing_box(const processing::PoseBasis& basis);

struct RenderSize {
    int width = 640, height = 480;
};
// One frontal render of `topology` with positions V (per-vertex colours when given).
ColourImage render_face(const Mesh& topology, const Positions& V, const Colours& colours, const Eigen::AlignedBox3d& framing,
                        RenderSize size = {}, const processing::LineSegments& lines = {});

// Renders every frame (neutral + weights row * M) into an H.264 MP4 (VideoWriter).
// With `audio` (a WAV file), its track is muxed in as AAC, in sync from frame 0.
void write_video(const std::filesystem::path& path, const Mesh& topology, const processing::PoseBasis& basis,
                 const Colours& colours, const FrameWeights& frames, double fps, RenderSize size = {},
                 const std::filesystem::path& audio = {});

// Tiles of equal size in a grid of `columns`, row-major, with a gap of background between them.
ColourImage tile_grid(const std::vector<ColourImage>& tiles, int columns, int gap_px = 4);

// Lower-cased extension without the dot ("glb"), for choosing the output format.
std::string output_kind(const std::filesystem::path& out);

// The demo's animation outputs into out_dir: per subject <pseudonym>/face.glb (morph target per pose,
// texture, the demo timeline), the paper's figures fig3-heatmaps.png, fig3-vectors.png, fig4-poses.png,
// fig5-transfer.png, fig8-caricature.png, animation-joy-surprise.mp4 and figures.json describing them.
// Throws Error(kNotFound) when no subject has displacement matrices.
void write_animation_outputs(const std::filesystem::path& data_dir, const std::filesystem::path& out_dir);

}  // namespace facestation::ui
