// The one export path from a Face to the files people open: .glb (the neutral with uv and texture, a
// morph target per pose, a weight animation), .ply (one pose, or one file per frame), .png (a frontal
// render) and .mp4 (rendered frames, optionally with speech audio). The command line, the web server
// and speech all write faces through these functions; the timelines they animate along are sampled
// here too.
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <initializer_list>
#include <optional>
#include <string>
#include <vector>

#include "facestation/faces/face.h"
#include "facestation/processing/animation.h"
#include "facestation/processing/gltf_export.h"
#include "facestation/processing/mesh_render.h"

namespace facestation::faces {

enum class OutputFormat { kGlb, kPly, kPng, kMp4 };
// "glb", "ply", "png", "mp4".
const char* output_format_name(OutputFormat format);
// The format of `out` by its extension (case-insensitive). Throws Error(kInvalidArgument) "--out FILE:
// the file must end in .glb, .ply" unless it is one of `allowed`.
OutputFormat output_format(const std::filesystem::path& out, std::initializer_list<OutputFormat> allowed);

// --- timelines
// Each pose in turn rises from rest to full and back, `seconds_per_pose` each, eased (the export's
// default animation).
processing::Timeline every_pose_in_turn(const std::vector<std::string>& poses, double seconds_per_pose = 1.0);
inline constexpr const char* kEveryPoseInTurn = "every pose in turn";
// Reads and parses a timeline JSON file. Throws Error(kNotFound) for a missing file, kInvalidArgument as
// parse_timeline().
processing::Timeline read_timeline_file(const std::filesystem::path& path);

// Per-frame weights of an animation as rows over basis.names (0 for poses it does not drive).
struct FrameWeights {
    std::vector<double> times_s;
    Eigen::MatrixXd weights;  // #frames x #basis poses
};
// `timeline` sampled at `fps` (0: the timeline's own). Throws Error(kInvalidArgument) for a pose the
// basis does not have.
FrameWeights timeline_frames(const processing::PoseBasis& basis, const processing::Timeline& timeline, double fps);

// --- what to write
// A face animated: the face's topology, uv and texture with `basis` (the face's own, transferred,
// caricatured or speech poses) along `frames`.
struct Animation {
    processing::PoseBasis basis;
    FrameWeights frames;
    double fps = 30.0;
    std::string name = kEveryPoseInTurn;  // the glTF animation's name
    std::filesystem::path audio;          // a WAV muxed into .mp4 outputs, when given
};
// The face's own poses along every_pose_in_turn at 30 fps (what `export` and the demo write).
Animation default_animation(const Face& face);

// The glTF face: `face`'s triangles (uv and texture when it has them) with `basis` as morph targets
// and, when `animation` has frames, its weights as an animation.
processing::GltfFace gltf_face(const Face& face, const Animation& animation);
// The same encoded as .glb bytes (what the web server sends).
std::string encode_face_glb(const Face& face, const Animation& animation);

// Writes `animation` of `face` as `format`: .glb (morph targets + animation), .mp4 (every frame
// rendered), .png (the last frame rendered), .ply (one frame: the file itself; several: NAME-0000.ply
// ...). Creates the parent folder. Returns the files written.
std::vector<std::filesystem::path> write_face(const std::filesystem::path& out, OutputFormat format, const Face& face,
                                              const Animation& animation);
// One pose of the face as positions `V` (a blend, a caricature): .glb without morph targets, .ply or
// .png (framed by `framing`, else by V's own box). Creates the parent folder.
void write_face_shape(const std::filesystem::path& out, OutputFormat format, const Face& face, const Positions& V,
                      const std::optional<Eigen::AlignedBox3d>& framing = std::nullopt);

// `dir`/face.glb (the face's poses along `animation`) and `dir`/neutral.ply plus one <pose>.ply per
// pose, every .ply with the .glb's uv and, for a textured face, `dir`/texture.png named in each .ply.
// Returns the file names written, face.glb first.
std::vector<std::string> write_face_folder(const std::filesystem::path& dir, const Face& face, const Animation& animation);

// --- renders
// The box every frame of an animation of `basis` is framed in (neutral and each full pose), so the
// camera stays put.
Eigen::AlignedBox3d framing_box(const processing::PoseBasis& basis);
struct RenderSize {
    int width = 640, height = 480;
};
// Per-vertex colours of a textured face (the texel at each vertex's uv, bilinear); empty without.
Colours texture_colours(const Face& face);
// One frontal render of the face's triangles at positions V (per-vertex colours when given).
ColourImage render_face(const Face& face, const Positions& V, const Colours& colours, const Eigen::AlignedBox3d& framing,
                        RenderSize size = {}, const processing::LineSegments& lines = {});
// Tiles of equal size in a grid of `columns`, row-major, with a gap of background between them.
ColourImage tile_grid(const std::vector<ColourImage>& tiles, int columns, int gap_px = 4);

}  // namespace facestation::faces
