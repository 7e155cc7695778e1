// encode_glb() / write_glb(): the glTF model is assembled with tinygltf (Debian's shared libtinygltf) and
// serialised as GLB; the texture is PNG-encoded by encode_png() (OpenCV's imencode, core/image_io.h), the
// codec the station already uses for its images (sim/image_io.cpp, the renders), rather than the stb
// writer tinygltf links, whose headers Debian ships separately: one PNG path for the whole project. The
// PNG goes into the binary chunk through a buffer view, so tinygltf never re-encodes it.
#include "facestation/processing/gltf_export.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"
#include "facestation/core/image_io.h"  // encode_png

namespace facestation::processing {

namespace {

[[noreturn]] void bad(const std::string& what) { throw_error(ErrorCode::kInvalidArgument, "glTF export: " + what); }

// Appends bytes to the single binary buffer (4-byte aligned, as accessors of floats need) and returns
// the index of a new buffer view over them.
int add_view(tinygltf::Model& model, const void* data, std::size_t bytes, int target) {
    auto& buf = model.buffers[0].data;
    buf.resize((buf.size() + 3) & ~std::size_t{3}, 0);
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = buf.size();
    view.byteLength = bytes;
    view.target = target;
    const auto* p = static_cast<const unsigned char*>(data);
    buf.insert(buf.end(), p, p + bytes);
    model.bufferViews.push_back(std::move(view));
    return static_cast<int>(model.bufferViews.size()) - 1;
}

// A float accessor of `rows` elements of `cols` components (1: SCALAR, 2: VEC2, 3: VEC3). min/max come
// from the float values actually stored, as the validator compares them exactly.
int add_float_accessor(tinygltf::Model& model, const std::vector<float>& values, int cols, int target,
                       bool with_bounds) {
    const std::size_t rows = values.size() / static_cast<std::size_t>(cols);
    tinygltf::Accessor acc;
    acc.bufferView = add_view(model, values.data(), values.size() * sizeof(float), target);
    acc.byteOffset = 0;
    acc.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    acc.count = rows;
    acc.type = cols == 1 ? TINYGLTF_TYPE_SCALAR : cols == 2 ? TINYGLTF_TYPE_VEC2 : TINYGLTF_TYPE_VEC3;
    if (with_bounds && rows > 0) {
        std::vector<float> lo(static_cast<std::size_t>(cols), std::numeric_limits<float>::infinity());
        std::vector<float> hi(static_cast<std::size_t>(cols), -std::numeric_limits<float>::infinity());
        for (std::size_t r = 0; r < rows; ++r)
            for (std::size_t c = 0; c < static_cast<std::size_t>(cols); ++c) {
                const float v = values[r * static_cast<std::size_t>(cols) + c];
                lo[c] = std::min(lo[c], v);
                hi[c] = std::max(hi[c], v);
            }
        acc.minValues.assign(lo.begin(), lo.end());
        acc.maxValues.assign(hi.begin(), hi.end());
    }
    model.accessors.push_back(std::move(acc));
    return static_cast<int>(model.accessors.size()) - 1;
}

std::vector<float> to_floats(const Positions& P, double scale) {
    std::vector<float> out(static_cast<std::size_t>(P.size()));
    for (Eigen::Index i = 0; i < P.rows(); ++i)
        for (int k = 0; k < 3; ++k) out[static_cast<std::size_t>(i * 3 + k)] = static_cast<float>(P(i, k) * scale);
    return out;
}

// Unit normals; a vertex no triangle uses has none, and glTF requires unit NORMALs, so it gets +z.
Positions unit_normals(const Positions& V, const Triangles& F) {
    Positions N = vertex_normals(V, F);
    for (Eigen::Index i = 0; i < N.rows(); ++i) {
        const double n = N.row(i).norm();
        if (!(n > 0.5)) N.row(i) = Eigen::RowVector3d(0, 0, 1);
        else N.row(i) /= n;
    }
    return N;
}

void validate(const GltfFace& face, const GltfExportOptions& options) {
    const auto& m = face.neutral;
    const Eigen::Index nv = m.V.rows();
    if (nv == 0 || m.F.rows() == 0) bad("the neutral mesh has no vertices or no triangles");
    if (!m.V.allFinite()) bad("the neutral mesh has non-finite positions");
    if (m.F.minCoeff() < 0 || m.F.maxCoeff() >= nv) bad("a triangle index is out of range (mesh has " + std::to_string(nv) + " vertices)");
    if (!(options.metres_per_unit > 0) || !std::isfinite(options.metres_per_unit)) bad("metres_per_unit must be positive");
    if (m.uv.rows() != 0 && m.uv.rows() != nv) bad("uv has " + std::to_string(m.uv.rows()) + " rows for " + std::to_string(nv) + " vertices");
    if (m.uv.rows() != 0 && !m.uv.allFinite()) bad("uv has non-finite values");
    if (face.texture && m.uv.rows() == 0) bad("a texture needs per-vertex uv on the neutral mesh");
    if (face.texture && (face.texture->width <= 0 || face.texture->height <= 0 ||
                         face.texture->rgb.size() != static_cast<std::size_t>(face.texture->width) *
                                                         static_cast<std::size_t>(face.texture->height) * 3))
        bad("the texture image is empty or its pixel buffer does not match its size");
    std::set<std::string> names;
    for (const auto& [name, D] : face.poses) {
        if (name.empty()) bad("a pose has an empty name");
        if (!names.insert(name).second) bad("pose '" + name + "' appears twice");
        if (D.rows() != nv) bad("pose '" + name + "' has " + std::to_string(D.rows()) + " rows for " + std::to_string(nv) + " vertices");
        if (!D.allFinite()) bad("pose '" + name + "' has non-finite displacements");
    }
    std::set<std::string> part_names{options.mesh_name};
    for (const auto& part : face.parts) {
        const std::string which = "part '" + part.name + "'";
        if (part.name.empty() || !part_names.insert(part.name).second) bad(which + ": the name is empty or used twice");
        const Eigen::Index pv = part.V.rows();
        if (pv == 0 || part.pieces.empty()) bad(which + " has no vertices or no pieces");
        if (!part.V.allFinite()) bad(which + " has non-finite positions");
        for (const auto& piece : part.pieces)
            if (piece.F.rows() == 0 || piece.F.minCoeff() < 0 || piece.F.maxCoeff() >= pv)
                bad(which + ": piece '" + piece.material + "' has no triangles or an index out of range");
        if (part.poses.size() != face.poses.size())
            bad(which + " has " + std::to_string(part.poses.size()) + " poses for the face's " + std::to_string(face.poses.size()));
        for (const auto& D : part.poses)
            if (D.rows() != pv || !D.allFinite()) bad(which + ": a pose is not " + std::to_string(pv) + " finite rows");
    }
    for (const auto& t : face.animations) {
        const std::string which = "animation '" + t.name + "'";
        if (face.poses.empty()) bad(which + " has no poses (morph targets) to drive");
        if (t.times_s.size() == 0) bad(which + " has no keyframes");
        if (t.weights.rows() != t.times_s.size() || t.weights.cols() != static_cast<Eigen::Index>(face.poses.size()))
            bad(which + ": weights are " + std::to_string(t.weights.rows()) + " x " + std::to_string(t.weights.cols()) +
                ", expected " + std::to_string(t.times_s.size()) + " keys x " + std::to_string(face.poses.size()) + " poses");
        if (!t.weights.allFinite() || !t.times_s.allFinite()) bad(which + " has non-finite values");
        if (t.times_s(0) < 0) bad(which + ": key times must be >= 0");
        // Strictly increasing as stored (float), which is what the player and the validator see.
        for (Eigen::Index k = 1; k < t.times_s.size(); ++k)
            if (!(static_cast<float>(t.times_s(k)) > static_cast<float>(t.times_s(k - 1))))
                bad(which + ": key times must be strictly increasing (key " + std::to_string(k) + ")");
    }
}

int add_indices(tinygltf::Model& model, const Triangles& F) {
    std::vector<std::uint32_t> idx(static_cast<std::size_t>(F.size()));
    for (Eigen::Index f = 0; f < F.rows(); ++f)
        for (int k = 0; k < 3; ++k) idx[static_cast<std::size_t>(f * 3 + k)] = static_cast<std::uint32_t>(F(f, k));
    tinygltf::Accessor acc;
    acc.bufferView = add_view(model, idx.data(), idx.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    acc.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    acc.count = idx.size();
    acc.type = TINYGLTF_TYPE_SCALAR;
    model.accessors.push_back(std::move(acc));
    return static_cast<int>(model.accessors.size()) - 1;
}

// glTF's baseColorFactor is linear; the pieces' colours are sRGB like every image the station writes.
double srgb_to_linear(double c) { return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4); }

// One extra mesh: every piece a primitive sharing the part's POSITION, NORMAL and morph targets.
tinygltf::Mesh part_mesh(tinygltf::Model& model, const GltfPart& part, const std::vector<tinygltf::Value>& target_names, double s) {
    Eigen::Index count = 0;
    for (const auto& piece : part.pieces) count += piece.F.rows();
    Triangles all(count, 3);
    count = 0;
    for (const auto& piece : part.pieces) {
        all.middleRows(count, piece.F.rows()) = piece.F;
        count += piece.F.rows();
    }
    const int position = add_float_accessor(model, to_floats(part.V, s), 3, TINYGLTF_TARGET_ARRAY_BUFFER, true);
    const int normal = add_float_accessor(model, to_floats(unit_normals(part.V, all), 1.0), 3, TINYGLTF_TARGET_ARRAY_BUFFER, false);
    std::vector<int> targets;
    for (const auto& D : part.poses) targets.push_back(add_float_accessor(model, to_floats(D, s), 3, TINYGLTF_TARGET_ARRAY_BUFFER, true));
    tinygltf::Mesh mesh;
    mesh.name = part.name;
    for (const auto& piece : part.pieces) {
        tinygltf::Material mat;
        mat.name = piece.material;
        mat.pbrMetallicRoughness.metallicFactor = 0.0;
        mat.pbrMetallicRoughness.roughnessFactor = piece.roughness;
        mat.pbrMetallicRoughness.baseColorFactor = {srgb_to_linear(piece.colour[0]), srgb_to_linear(piece.colour[1]),
                                                    srgb_to_linear(piece.colour[2]), 1.0};
        mat.doubleSided = true;  // the mouth's cavity is seen from inside
        model.materials.push_back(std::move(mat));
        tinygltf::Primitive prim;
        prim.mode = TINYGLTF_MODE_TRIANGLES;
        prim.attributes["POSITION"] = position;
        prim.attributes["NORMAL"] = normal;
        prim.indices = add_indices(model, piece.F);
        prim.material = static_cast<int>(model.materials.size()) - 1;
        for (const int t : targets) prim.targets.push_back(std::map<std::string, int>{{"POSITION", t}});
        mesh.primitives.push_back(std::move(prim));
    }
    if (!part.poses.empty()) {
        mesh.weights.assign(part.poses.size(), 0.0);
        tinygltf::Value::Object extras;
        extras["targetNames"] = tinygltf::Value(std::vector<tinygltf::Value>(target_names));
        mesh.extras = tinygltf::Value(std::move(extras));
    }
    return mesh;
}

}  // namespace

std::string encode_glb(const GltfFace& face, const GltfExportOptions& options) {
    validate(face, options);
    const auto& m = face.neutral;
    const double s = options.metres_per_unit;

    tinygltf::Model model;
    model.asset.version = "2.0";
    model.asset.generator = "FaceStation";
    model.buffers.emplace_back();
    // Room for positions, normals, uv, indices and the dense targets, so the buffer grows once.
    model.buffers[0].data.reserve(static_cast<std::size_t>(m.V.rows()) * (4 * 3 * (2 + face.poses.size()) + 8) +
                                  static_cast<std::size_t>(m.F.size()) * 4);

    tinygltf::Primitive prim;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    prim.attributes["POSITION"] = add_float_accessor(model, to_floats(m.V, s), 3, TINYGLTF_TARGET_ARRAY_BUFFER, true);
    const Positions N = unit_normals(m.V, m.F);
    prim.attributes["NORMAL"] = add_float_accessor(model, to_floats(N, 1.0), 3, TINYGLTF_TARGET_ARRAY_BUFFER, false);
    if (m.uv.rows() != 0) {
        std::vector<float> uv(static_cast<std::size_t>(m.uv.size()));
        for (Eigen::Index i = 0; i < m.uv.rows(); ++i) {
            uv[static_cast<std::size_t>(2 * i)] = static_cast<float>(m.uv(i, 0));
            uv[static_cast<std::size_t>(2 * i + 1)] = static_cast<float>(1.0 - m.uv(i, 1));  // glTF: v down
        }
        prim.attributes["TEXCOORD_0"] = add_float_accessor(model, uv, 2, TINYGLTF_TARGET_ARRAY_BUFFER, false);
    }
    prim.indices = add_indices(model, m.F);

    std::vector<tinygltf::Value> target_names;
    for (const auto& [name, D] : face.poses) {
        std::map<std::string, int> target;
        target["POSITION"] = add_float_accessor(model, to_floats(D, s), 3, TINYGLTF_TARGET_ARRAY_BUFFER, true);
        if (options.morph_normals) {
            const Positions Np = unit_normals(m.V + D, m.F);
            target["NORMAL"] = add_float_accessor(model, to_floats(Np - N, 1.0), 3, TINYGLTF_TARGET_ARRAY_BUFFER, false);
        }
        prim.targets.push_back(std::move(target));
        target_names.emplace_back(name);
    }

    // Material: the texture when there is one, else a plain skin tone; matte either way.
    tinygltf::Material mat;
    mat.name = "skin";
    mat.pbrMetallicRoughness.metallicFactor = 0.0;
    mat.pbrMetallicRoughness.roughnessFactor = 0.8;
    if (face.texture) {
        const std::string png = encode_png(*face.texture);
        tinygltf::Image img;
        img.name = "texture";
        img.mimeType = "image/png";
        img.bufferView = add_view(model, png.data(), png.size(), 0);
        model.images.push_back(std::move(img));
        tinygltf::Sampler sampler;
        sampler.magFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
        sampler.minFilter = TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_LINEAR;
        sampler.wrapS = TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE;
        sampler.wrapT = TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE;
        model.samplers.push_back(sampler);
        tinygltf::Texture tex;
        tex.source = 0;
        tex.sampler = 0;
        model.textures.push_back(tex);
        mat.pbrMetallicRoughness.baseColorTexture.index = 0;
        mat.pbrMetallicRoughness.baseColorTexture.texCoord = 0;
    } else {
        mat.pbrMetallicRoughness.baseColorFactor = {0.80, 0.62, 0.52, 1.0};
    }
    model.materials.push_back(mat);
    prim.material = 0;

    tinygltf::Mesh mesh;
    mesh.name = options.mesh_name;
    mesh.primitives.push_back(std::move(prim));
    if (!face.poses.empty()) {
        mesh.weights.assign(face.poses.size(), 0.0);
        tinygltf::Value::Object extras;
        extras["targetNames"] = tinygltf::Value(target_names);
        mesh.extras = tinygltf::Value(std::move(extras));
    }
    model.meshes.push_back(std::move(mesh));

    tinygltf::Node node;
    node.name = options.mesh_name;
    node.mesh = 0;
    model.nodes.push_back(node);
    tinygltf::Scene scene;
    scene.name = "scene";
    scene.nodes.push_back(0);
    for (const auto& part : face.parts) {
        model.meshes.push_back(part_mesh(model, part, target_names, s));
        tinygltf::Node part_node;
        part_node.name = part.name;
        part_node.mesh = static_cast<int>(model.meshes.size()) - 1;
        model.nodes.push_back(std::move(part_node));
        scene.nodes.push_back(static_cast<int>(model.nodes.size()) - 1);
    }
    model.scenes.push_back(scene);
    model.defaultScene = 0;

    for (const auto& t : face.animations) {
        std::vector<float> times(static_cast<std::size_t>(t.times_s.size()));
        for (Eigen::Index k = 0; k < t.times_s.size(); ++k) times[static_cast<std::size_t>(k)] = static_cast<float>(t.times_s(k));
        // Output: for each key, one weight per target (the spec's layout for the "weights" path).
        std::vector<float> w(static_cast<std::size_t>(t.weights.size()));
        for (Eigen::Index k = 0; k < t.weights.rows(); ++k)
            for (Eigen::Index j = 0; j < t.weights.cols(); ++j)
                w[static_cast<std::size_t>(k * t.weights.cols() + j)] = static_cast<float>(t.weights(k, j));
        tinygltf::AnimationSampler sampler;
        sampler.input = add_float_accessor(model, times, 1, 0, true);  // input needs min/max (spec)
        sampler.output = add_float_accessor(model, w, 1, 0, false);
        sampler.interpolation = "LINEAR";
        tinygltf::Animation anim;
        anim.name = t.name;
        anim.samplers.push_back(std::move(sampler));
        // The face and every part with morph targets follow the same weights: one channel each, one sampler.
        for (std::size_t node = 0; node < model.nodes.size(); ++node) {
            if (node > 0 && face.parts[node - 1].poses.empty()) continue;
            tinygltf::AnimationChannel channel;
            channel.sampler = 0;
            channel.target_node = static_cast<int>(node);
            channel.target_path = "weights";
            anim.channels.push_back(std::move(channel));
        }
        model.animations.push_back(std::move(anim));
    }

    std::ostringstream out;
    tinygltf::TinyGLTF writer;
    if (!writer.WriteGltfSceneToStream(&model, out, false, true))
        throw_error(ErrorCode::kInternal, "glTF export: tinygltf could not serialise the model");
    return std::move(out).str();
}

void write_glb(const std::filesystem::path& path, const GltfFace& face, const GltfExportOptions& options) {
    write_file_atomically(path, encode_glb(face, options));
}

}  // namespace facestation::processing
