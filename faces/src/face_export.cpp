// Writing a Face as .glb, .ply, .png or .mp4 (face_export.h).
#include "facestation/faces/face_export.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "facestation/core/error.h"
#include "facestation/core/image_io.h"
#include "facestation/core/mesh_io.h"
#include "facestation/core/video_writer.h"
#include "facestation/faces/face_parts.h"

namespace facestation::faces {

namespace fs = std::filesystem;
using processing::PoseBasis;

const char* output_format_name(OutputFormat format) {
    switch (format) {
        case OutputFormat::kGlb: return "glb";
        case OutputFormat::kPly: return "ply";
        case OutputFormat::kPng: return "png";
        case OutputFormat::kMp4: return "mp4";
    }
    return "?";
}

OutputFormat output_format(const fs::path& out, std::initializer_list<OutputFormat> allowed) {
    std::string ext = out.extension().string();
    if (!ext.empty() && ext[0] == '.') ext.erase(0, 1);
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    std::string list;
    for (const OutputFormat f : allowed) {
        if (ext == output_format_name(f)) return f;
        list += (list.empty() ? "." : ", .") + std::string(output_format_name(f));
    }
    throw_error(ErrorCode::kInvalidArgument, "--out " + out.string() + ": the file must end in " + list);
}

processing::Timeline every_pose_in_turn(const std::vector<std::string>& poses, double seconds_per_pose) {
    processing::Timeline t;
    t.curve = processing::Curve::kEaseInOut;
    auto rest = [&](double at) {
        processing::Keyframe k{at, {}};
        for (const auto& p : poses) k.weights.push_back({p, 0.0});
        return k;
    };
    t.keys.push_back(rest(0.0));
    for (std::size_t i = 0; i < poses.size(); ++i) {
        const double start = static_cast<double>(i) * seconds_per_pose;
        auto peak = rest(start + 0.5 * seconds_per_pose);
        peak.weights[i].weight = 1.0;
        t.keys.push_back(peak);
        t.keys.push_back(rest(start + seconds_per_pose));
    }
    processing::validate_timeline(t);
    return t;
}

processing::Timeline read_timeline_file(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw_error(ErrorCode::kNotFound, "cannot read the timeline " + path.string());
    std::stringstream ss;
    ss << in.rdbuf();
    try {
        return processing::parse_timeline(ss.str());
    } catch (const Error& e) {
        throw_error(e.code(), path.filename().string() + ": " + e.what());
    }
}

FrameWeights timeline_frames(const PoseBasis& basis, const processing::Timeline& timeline, double fps) {
    const auto samples = processing::sample_frames(timeline, fps);
    const auto index = processing::pose_indices(basis, samples.poses);
    FrameWeights out;
    out.times_s = samples.times_s;
    out.weights = Eigen::MatrixXd::Zero(samples.weights.rows(), static_cast<Eigen::Index>(basis.names.size()));
    for (std::size_t j = 0; j < index.size(); ++j) out.weights.col(index[j]) = samples.weights.col(static_cast<Eigen::Index>(j));
    return out;
}

Animation default_animation(const Face& face) {
    Animation a;
    a.basis = face.basis;
    a.fps = 30.0;
    a.frames = timeline_frames(a.basis, every_pose_in_turn(a.basis.names), a.fps);
    return a;
}

namespace {

bool textured(const Face& face) { return face.texture && face.mesh.uv.rows() == face.mesh.V.rows() && face.mesh.V.rows() > 0; }

Mesh with_positions(const Face& face, const Positions& V) {
    Mesh m;
    m.V = V;
    m.F = face.mesh.F;
    if (face.mesh.uv.rows() == V.rows()) m.uv = face.mesh.uv;
    return m;
}

void make_parent(const fs::path& out) {
    if (out.has_parent_path()) fs::create_directories(out.parent_path());
}

processing::WeightTimeline weight_timeline(const FrameWeights& frames, const std::string& name) {
    processing::WeightTimeline t;
    t.name = name;
    t.times_s = Eigen::Map<const Eigen::VectorXd>(frames.times_s.data(), static_cast<Eigen::Index>(frames.times_s.size()));
    t.weights = frames.weights;
    return t;
}

void write_video(const fs::path& path, const Face& face, const Animation& a) {
    if (a.frames.weights.rows() < 1) throw_error(ErrorCode::kInvalidArgument, "an animation needs at least one frame");
    const auto packed = processing::pack_poses(a.basis);
    const auto box = framing_box(a.basis);
    const Colours colours = texture_colours(face);
    const RenderSize size;
    VideoOptions vo;
    vo.fps = a.fps;
    vo.preset = "veryfast";  // the renders dominate; a slower preset would only shrink a small file
    vo.audio = a.audio;
    VideoWriter writer(path, size.width, size.height, vo);
    Positions V;
    for (Eigen::Index f = 0; f < a.frames.weights.rows(); ++f) {
        processing::blend_into(packed, a.frames.weights.row(f).transpose(), V);
        writer.write(render_face(face, V, colours, box, size));
    }
    writer.finish();
}

}  // namespace

processing::GltfFace gltf_face(const Face& face, const Animation& animation) {
    processing::GltfFace g;
    g.neutral.V = animation.basis.neutral;
    g.neutral.F = face.mesh.F;
    if (textured(face)) {
        g.neutral.uv = face.mesh.uv;
        g.texture = face.texture;
    }
    for (std::size_t k = 0; k < animation.basis.names.size(); ++k) g.poses.emplace_back(animation.basis.names[k], animation.basis.displacements[k]);
    if (const auto parts = face_parts(face); parts && animation.basis.neutral.rows() == face.mesh.V.rows()) {
        // The eyes show through their openings; every part moves with the face in each pose.
        g.neutral.F = parts->face_triangles;
        const auto rest = part_positions(*parts, animation.basis.neutral);
        std::vector<std::vector<Positions>> posed(rest.size());
        for (const auto& D : animation.basis.displacements) {
            const auto at = part_positions(*parts, animation.basis.neutral + D);
            for (std::size_t p = 0; p < rest.size(); ++p) posed[p].push_back(at[p] - rest[p]);
        }
        for (std::size_t p = 0; p < rest.size(); ++p) {
            const FacePart& part = parts->parts[p];
            processing::GltfPart gp;
            gp.name = part.name;
            gp.V = rest[p];
            gp.poses = std::move(posed[p]);
            for (const auto& piece : part.pieces)
                gp.pieces.push_back({piece.material, piece.F, {piece.colour[0] / 255.0, piece.colour[1] / 255.0, piece.colour[2] / 255.0},
                                     piece.material == "teeth" || piece.material.rfind("iris", 0) == 0 ? 0.4 : 0.8});
            g.parts.push_back(std::move(gp));
        }
    }
    if (animation.frames.weights.rows() > 0 && !animation.basis.names.empty())
        g.animations.push_back(weight_timeline(animation.frames, animation.name));
    return g;
}

std::string encode_face_glb(const Face& face, const Animation& animation) { return processing::encode_glb(gltf_face(face, animation)); }

std::vector<fs::path> write_face(const fs::path& out, OutputFormat format, const Face& face, const Animation& a) {
    make_parent(out);
    switch (format) {
        case OutputFormat::kGlb: processing::write_glb(out, gltf_face(face, a)); return {out};
        case OutputFormat::kMp4: write_video(out, face, a); return {out};
        case OutputFormat::kPng:
        case OutputFormat::kPly: break;
    }
    const Eigen::Index n = a.frames.weights.rows();
    if (n < 1) throw_error(ErrorCode::kInvalidArgument, "an animation needs at least one frame");
    const auto packed = processing::pack_poses(a.basis);
    Positions V;
    if (format == OutputFormat::kPng) {
        processing::blend_into(packed, a.frames.weights.row(n - 1).transpose(), V);
        write_png(out, render_face(face, V, texture_colours(face), framing_box(a.basis)));
        return {out};
    }
    std::vector<fs::path> files;
    for (Eigen::Index f = 0; f < n; ++f) {
        processing::blend_into(packed, a.frames.weights.row(f).transpose(), V);
        char suffix[32];
        std::snprintf(suffix, sizeof suffix, "-%04lld", static_cast<long long>(f));
        files.push_back(n == 1 ? out : out.parent_path() / (out.stem().string() + suffix + ".ply"));
        write_ply(files.back(), with_positions(face, V));
    }
    return files;
}

void write_face_shape(const fs::path& out, OutputFormat format, const Face& face, const Positions& V,
                      const std::optional<Eigen::AlignedBox3d>& framing) {
    make_parent(out);
    switch (format) {
        case OutputFormat::kPly: write_ply(out, with_positions(face, V)); return;
        case OutputFormat::kPng: {
            Eigen::AlignedBox3d box;
            if (framing) box = *framing;
            else
                for (Eigen::Index i = 0; i < V.rows(); ++i) box.extend(V.row(i).transpose());
            write_png(out, render_face(face, V, texture_colours(face), box));
            return;
        }
        case OutputFormat::kGlb: {
            // The shape itself as the file's geometry (textured, no morph targets): what opens is what was asked for.
            Animation still;
            still.basis.neutral = V;
            processing::write_glb(out, gltf_face(face, still));
            return;
        }
        case OutputFormat::kMp4: break;
    }
    throw_error(ErrorCode::kInvalidArgument, "--out " + out.string() + ": one shape is written as .glb, .ply or .png");
}

std::vector<std::string> write_face_folder(const fs::path& dir, const Face& face, const Animation& a) {
    fs::create_directories(dir);
    processing::write_glb(dir / "face.glb", gltf_face(face, a));
    std::vector<std::string> files{"face.glb", "neutral.ply"};
    // The texture beside the .ply files, named in each, so that a mesh importer textures them too.
    std::string texture_file;
    if (textured(face)) {
        texture_file = "texture.png";
        write_png(dir / texture_file, *face.texture);
    }
    write_ply(dir / "neutral.ply", with_positions(face, a.basis.neutral), PlyEncoding::kBinary, texture_file);
    for (std::size_t k = 0; k < a.basis.names.size(); ++k) {
        write_ply(dir / (a.basis.names[k] + ".ply"), with_positions(face, a.basis.neutral + a.basis.displacements[k]), PlyEncoding::kBinary,
                  texture_file);
        files.push_back(a.basis.names[k] + ".ply");
    }
    if (!texture_file.empty()) files.push_back(texture_file);
    return files;
}

Eigen::AlignedBox3d framing_box(const PoseBasis& basis) {
    Eigen::AlignedBox3d box;
    for (Eigen::Index i = 0; i < basis.neutral.rows(); ++i) box.extend(basis.neutral.row(i).transpose());
    for (const auto& M : basis.displacements)
        for (Eigen::Index i = 0; i < M.rows(); ++i) box.extend((basis.neutral.row(i) + M.row(i)).transpose());
    return box;
}

Colours texture_colours(const Face& face) {
    if (!textured(face) || face.texture->width < 1 || face.texture->height < 1) return {};
    const auto& img = *face.texture;
    const auto& mesh = face.mesh;
    Colours out(mesh.V.rows(), 3);
    auto texel = [&](int r, int c, int k) {
        r = std::clamp(r, 0, img.height - 1);
        c = std::clamp(c, 0, img.width - 1);
        return static_cast<double>(img.rgb[(static_cast<std::size_t>(r) * static_cast<std::size_t>(img.width) + static_cast<std::size_t>(c)) * 3 +
                                           static_cast<std::size_t>(k)]);
    };
    for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) {
        // uv has v up (row 0 of the image at v = 1); bilinear between the four nearest texels.
        const double x = mesh.uv(i, 0) * img.width - 0.5, y = (1.0 - mesh.uv(i, 1)) * img.height - 0.5;
        const int c0 = static_cast<int>(std::floor(x)), r0 = static_cast<int>(std::floor(y));
        const double fx = x - c0, fy = y - r0;
        for (int k = 0; k < 3; ++k) {
            const double v = (1 - fy) * ((1 - fx) * texel(r0, c0, k) + fx * texel(r0, c0 + 1, k)) +
                             fy * ((1 - fx) * texel(r0 + 1, c0, k) + fx * texel(r0 + 1, c0 + 1, k));
            out(i, k) = static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
        }
    }
    return out;
}

ColourImage render_face(const Face& face, const Positions& V, const Colours& colours, const Eigen::AlignedBox3d& framing, RenderSize size,
                        const processing::LineSegments& lines) {
    processing::RenderOptions o;
    Mesh m;
    if (const auto parts = face_parts(face); parts && V.rows() == face.mesh.V.rows()) {
        m = mesh_with_parts(*parts, V, colours, o.base_colour);
    } else {
        m.V = V;
        m.F = face.mesh.F;
        if (colours.rows() == V.rows()) m.colours = colours;
    }
    o.width = size.width;
    o.height = size.height;
    o.framing = framing;
    return processing::render_mesh(m, o, lines);
}

ColourImage tile_grid(const std::vector<ColourImage>& tiles, int columns, int gap_px) {
    if (tiles.empty() || columns < 1) throw_error(ErrorCode::kInvalidArgument, "a grid needs tiles and columns");
    const int tw = tiles.front().width, th = tiles.front().height;
    const int rows = (static_cast<int>(tiles.size()) + columns - 1) / columns;
    const int cols = std::min<int>(columns, static_cast<int>(tiles.size()));
    ColourImage out;
    out.width = cols * tw + (cols + 1) * gap_px;
    out.height = rows * th + (rows + 1) * gap_px;
    out.rgb.assign(static_cast<std::size_t>(out.width) * static_cast<std::size_t>(out.height) * 3, 255);
    for (std::size_t i = 0; i < tiles.size(); ++i) {
        const auto& t = tiles[i];
        if (t.width != tw || t.height != th) throw_error(ErrorCode::kInvalidArgument, "grid tiles differ in size");
        const int x0 = gap_px + static_cast<int>(i % static_cast<std::size_t>(columns)) * (tw + gap_px);
        const int y0 = gap_px + static_cast<int>(i / static_cast<std::size_t>(columns)) * (th + gap_px);
        for (int r = 0; r < th; ++r)
            std::copy_n(t.rgb.begin() + static_cast<std::ptrdiff_t>(r) * tw * 3, tw * 3,
                        out.rgb.begin() + (static_cast<std::ptrdiff_t>(y0 + r) * out.width + x0) * 3);
    }
    return out;
}

}  // namespace facestation::faces
