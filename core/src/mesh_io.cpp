// Strict PLY and OBJ reading, PLY writing (see mesh_io.h for why this is not delegated to a library).
#include "facestation/core/mesh_io.h"

#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"

namespace facestation {

namespace {

static_assert(std::endian::native == std::endian::little, "binary PLY code assumes a little-endian host");

[[noreturn]] void corrupt(const std::filesystem::path& path, const std::string& why) {
    throw_error(ErrorCode::kCorrupt, path.string() + ": " + why);
}

enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

bool parse_ply_type(const std::string& name, PlyType& type) {
    static const std::pair<const char*, PlyType> kNames[] = {
        {"char", PlyType::kInt8},     {"int8", PlyType::kInt8},       {"uchar", PlyType::kUint8},
        {"uint8", PlyType::kUint8},   {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
        {"ushort", PlyType::kUint16}, {"uint16", PlyType::kUint16},   {"int", PlyType::kInt32},
        {"int32", PlyType::kInt32},   {"uint", PlyType::kUint32},     {"uint32", PlyType::kUint32},
        {"float", PlyType::kFloat32}, {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
        {"float64", PlyType::kFloat64}};
    for (const auto& [n, t] : kNames)
        if (name == n) {
            type = t;
            return true;
        }
    return false;
}

std::size_t ply_type_size(PlyType t) {
    switch (t) {
        case PlyType::kInt8:
        case PlyType::kUint8: return 1;
        case PlyType::kInt16:
        case PlyType::kUint16: return 2;
        case PlyType::kInt32:
        case PlyType::kUint32:
        case PlyType::kFloat32: return 4;
        case PlyType::kFloat64: return 8;
    }
    return 0;
}

struct PlyProperty {
    std::string name;
    PlyType type = PlyType::kFloat32;
    bool is_list = false;
    PlyType count_type = PlyType::kUint8;
};

struct PlyElement {
    std::string name;
    std::size_t count = 0;
    std::vector<PlyProperty> properties;
};

// A cursor over the body of a PLY file, ASCII or binary, that fails loudly at the end of data.
class PlyBody {
public:
    PlyBody(const std::filesystem::path& path, const std::string& data, std::size_t offset, bool binary)
        : path_(path), data_(data), pos_(offset), binary_(binary) {}

    double read(PlyType type) {
        if (binary_) {
            const std::size_t n = ply_type_size(type);
            if (pos_ + n > data_.size()) corrupt(path_, "file is truncated (body ends early)");
            const char* p = data_.data() + pos_;
            pos_ += n;
            switch (type) {
                case PlyType::kInt8: return static_cast<double>(static_cast<std::int8_t>(*p));
                case PlyType::kUint8: return static_cast<double>(static_cast<std::uint8_t>(*p));
                case PlyType::kInt16: return load<std::int16_t>(p);
                case PlyType::kUint16: return load<std::uint16_t>(p);
                case PlyType::kInt32: return load<std::int32_t>(p);
                case PlyType::kUint32: return load<std::uint32_t>(p);
                case PlyType::kFloat32: return load<float>(p);
                case PlyType::kFloat64: return load<double>(p);
            }
            return 0.0;
        }
        while (pos_ < data_.size() && std::isspace(static_cast<unsigned char>(data_[pos_]))) ++pos_;
        if (pos_ >= data_.size()) corrupt(path_, "file is truncated (body ends early)");
        const char* begin = data_.c_str() + pos_;
        char* end = nullptr;
        const double value = std::strtod(begin, &end);
        if (end == begin) corrupt(path_, "malformed number in body near byte " + std::to_string(pos_));
        pos_ += static_cast<std::size_t>(end - begin);
        return value;
    }

private:
    template <typename T>
    static double load(const char* p) {
        T v;
        std::memcpy(&v, p, sizeof v);
        return static_cast<double>(v);
    }

    const std::filesystem::path& path_;
    const std::string& data_;
    std::size_t pos_;
    bool binary_;
};

std::string read_all(const std::filesystem::path& path) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw_error(ErrorCode::kNotFound, path.string() + ": no such file");
    if (std::filesystem::is_directory(path, ec)) throw_error(ErrorCode::kInvalidArgument, path.string() + ": is a directory");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw_error(ErrorCode::kIo, path.string() + ": cannot open");
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

void append_polygon(std::vector<int>& tris, const std::vector<int>& poly) {
    for (std::size_t k = 1; k + 1 < poly.size(); ++k) {
        tris.push_back(poly[0]);
        tris.push_back(poly[k]);
        tris.push_back(poly[k + 1]);
    }
}

Mesh read_ply(const std::filesystem::path& path) {
    const std::string data = read_all(path);
    if (data.rfind("ply", 0) != 0) corrupt(path, "not a PLY file (no 'ply' magic)");
    const std::size_t header_end = data.find("end_header");
    if (header_end == std::string::npos) corrupt(path, "PLY header has no end_header");
    std::size_t body = data.find('\n', header_end);
    if (body == std::string::npos) corrupt(path, "file is truncated after end_header");
    ++body;

    std::istringstream header(data.substr(0, header_end));
    std::string line;
    bool binary = false, have_format = false;
    std::vector<PlyElement> elements;
    while (std::getline(header, line)) {
        if (!line.empty() && line.back() == '\r') line.pop_back();
        std::istringstream words(line);
        std::string word;
        words >> word;
        if (word == "format") {
            std::string fmt;
            words >> fmt;
            if (fmt == "ascii") binary = false;
            else if (fmt == "binary_little_endian") binary = true;
            else throw_error(ErrorCode::kUnsupported, path.string() + ": PLY format '" + fmt + "' is not supported");
            have_format = true;
        } else if (word == "element") {
            PlyElement e;
            long long count = -1;
            words >> e.name >> count;
            if (count < 0) corrupt(path, "bad element line '" + line + "'");
            e.count = static_cast<std::size_t>(count);
            elements.push_back(e);
        } else if (word == "property") {
            if (elements.empty()) corrupt(path, "property before any element");
            PlyProperty p;
            std::string type;
            words >> type;
            if (type == "list") {
                std::string count_type, item_type;
                words >> count_type >> item_type >> p.name;
                p.is_list = true;
                if (!parse_ply_type(count_type, p.count_type) || !parse_ply_type(item_type, p.type))
                    corrupt(path, "bad property line '" + line + "'");
            } else {
                words >> p.name;
                if (!parse_ply_type(type, p.type)) corrupt(path, "bad property type in '" + line + "'");
            }
            elements.back().properties.push_back(p);
        }
    }
    if (!have_format) corrupt(path, "PLY header has no format line");

    PlyBody cursor(path, data, body, binary);
    std::vector<double> xyz;
    std::vector<std::uint8_t> rgb;
    std::vector<double> uv;
    std::vector<int> tris;
    std::size_t vertex_count = 0;
    bool has_rgb = false, has_uv = false;
    for (const auto& e : elements) {
        if (e.name == "vertex") {
            vertex_count = e.count;
            int ix = -1, iy = -1, iz = -1, ir = -1, ig = -1, ib = -1, iu = -1, iv = -1;
            for (std::size_t k = 0; k < e.properties.size(); ++k) {
                const auto& n = e.properties[k].name;
                const int i = static_cast<int>(k);
                if (n == "x") ix = i;
                else if (n == "y") iy = i;
                else if (n == "z") iz = i;
                else if (n == "red") ir = i;
                else if (n == "green") ig = i;
                else if (n == "blue") ib = i;
                else if (n == "u" || n == "s" || n == "texture_u") iu = i;
                else if (n == "v" || n == "t" || n == "texture_v") iv = i;
            }
            if (ix < 0 || iy < 0 || iz < 0) corrupt(path, "vertex element lacks x, y or z");
            has_rgb = ir >= 0 && ig >= 0 && ib >= 0;
            has_uv = iu >= 0 && iv >= 0;
            xyz.resize(e.count * 3);
            if (has_rgb) rgb.resize(e.count * 3);
            if (has_uv) uv.resize(e.count * 2);
            std::vector<double> values(e.properties.size());
            for (std::size_t v = 0; v < e.count; ++v) {
                for (std::size_t k = 0; k < e.properties.size(); ++k) {
                    const auto& p = e.properties[k];
                    if (p.is_list) {
                        const auto n = static_cast<std::size_t>(cursor.read(p.count_type));
                        for (std::size_t j = 0; j < n; ++j) cursor.read(p.type);
                        values[k] = 0.0;
                    } else {
                        values[k] = cursor.read(p.type);
                    }
                }
                xyz[3 * v] = values[static_cast<std::size_t>(ix)];
                xyz[3 * v + 1] = values[static_cast<std::size_t>(iy)];
                xyz[3 * v + 2] = values[static_cast<std::size_t>(iz)];
                if (has_rgb) {
                    rgb[3 * v] = static_cast<std::uint8_t>(values[static_cast<std::size_t>(ir)]);
                    rgb[3 * v + 1] = static_cast<std::uint8_t>(values[static_cast<std::size_t>(ig)]);
                    rgb[3 * v + 2] = static_cast<std::uint8_t>(values[static_cast<std::size_t>(ib)]);
                }
                if (has_uv) {
                    uv[2 * v] = values[static_cast<std::size_t>(iu)];
                    uv[2 * v + 1] = values[static_cast<std::size_t>(iv)];
                }
            }
        } else if (e.name == "face") {
            std::vector<int> poly;
            for (std::size_t f = 0; f < e.count; ++f) {
                bool got_indices = false;
                for (const auto& p : e.properties) {
                    if (!p.is_list) {
                        cursor.read(p.type);
                        continue;
                    }
                    const double n = cursor.read(p.count_type);
                    if (n < 0 || n > 1000) corrupt(path, "face " + std::to_string(f) + " has a bad corner count");
                    poly.assign(static_cast<std::size_t>(n), 0);
                    for (auto& idx : poly) idx = static_cast<int>(cursor.read(p.type));
                    if (p.name == "vertex_indices" || p.name == "vertex_index") {
                        if (poly.size() < 3) corrupt(path, "face " + std::to_string(f) + " has fewer than 3 corners");
                        append_polygon(tris, poly);
                        got_indices = true;
                    }
                }
                if (!got_indices) corrupt(path, "face element lacks vertex_indices");
            }
        } else {
            // Unknown elements (edges, materials): skip their data to stay in step.
            for (std::size_t i = 0; i < e.count; ++i)
                for (const auto& p : e.properties) {
                    if (p.is_list) {
                        const auto n = static_cast<std::size_t>(cursor.read(p.count_type));
                        for (std::size_t j = 0; j < n; ++j) cursor.read(p.type);
                    } else {
                        cursor.read(p.type);
                    }
                }
        }
    }

    Mesh mesh;
    mesh.V = Eigen::Map<Positions>(xyz.data(), static_cast<Eigen::Index>(vertex_count), 3);
    mesh.F = Eigen::Map<Triangles>(tris.data(), static_cast<Eigen::Index>(tris.size() / 3), 3);
    if (has_rgb) mesh.colours = Eigen::Map<Colours>(rgb.data(), static_cast<Eigen::Index>(vertex_count), 3);
    if (has_uv) mesh.uv = Eigen::Map<TexCoords>(uv.data(), static_cast<Eigen::Index>(vertex_count), 2);
    return mesh;
}

Mesh read_obj(const std::filesystem::path& path) {
    const std::string data = read_all(path);
    std::istringstream in(data);
    std::string line;
    std::vector<double> xyz;
    std::vector<int> tris;
    std::vector<int> poly;
    std::size_t line_no = 0;
    while (std::getline(in, line)) {
        ++line_no;
        if (line.size() < 2) continue;
        if (line[0] == 'v' && line[1] == ' ') {
            std::istringstream w(line.substr(2));
            double x, y, z;
            if (!(w >> x >> y >> z)) corrupt(path, "line " + std::to_string(line_no) + ": malformed vertex");
            xyz.insert(xyz.end(), {x, y, z});
        } else if (line[0] == 'f' && line[1] == ' ') {
            std::istringstream w(line.substr(2));
            std::string corner;
            poly.clear();
            while (w >> corner) {
                const long idx = std::strtol(corner.c_str(), nullptr, 10);
                if (idx == 0) corrupt(path, "line " + std::to_string(line_no) + ": bad face index '" + corner + "'");
                // OBJ indices are 1-based; negative ones count back from the last vertex.
                poly.push_back(idx > 0 ? static_cast<int>(idx - 1) : static_cast<int>(xyz.size() / 3) + static_cast<int>(idx));
            }
            if (poly.size() < 3) corrupt(path, "line " + std::to_string(line_no) + ": face with fewer than 3 corners");
            append_polygon(tris, poly);
        }
    }
    Mesh mesh;
    mesh.V = Eigen::Map<Positions>(xyz.data(), static_cast<Eigen::Index>(xyz.size() / 3), 3);
    mesh.F = Eigen::Map<Triangles>(tris.data(), static_cast<Eigen::Index>(tris.size() / 3), 3);
    return mesh;
}

}  // namespace

void validate_mesh(const Mesh& mesh, const std::string& what, const MeshReadOptions& options) {
    if (!options.allow_empty && (mesh.V.rows() == 0 || mesh.F.rows() == 0))
        throw_error(ErrorCode::kInvalidArgument, what + ": mesh is empty (" + std::to_string(mesh.V.rows()) +
                                                     " vertices, " + std::to_string(mesh.F.rows()) + " triangles)");
    for (Eigen::Index v = 0; v < mesh.V.rows(); ++v)
        if (!mesh.V.row(v).allFinite())
            throw_error(ErrorCode::kCorrupt, what + ": vertex " + std::to_string(v) + " has a NaN or infinite coordinate");
    for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
        for (int k = 0; k < 3; ++k)
            if (mesh.F(f, k) < 0 || mesh.F(f, k) >= mesh.V.rows())
                throw_error(ErrorCode::kCorrupt, what + ": triangle " + std::to_string(f) + " refers to vertex " +
                                                     std::to_string(mesh.F(f, k)) + " of " + std::to_string(mesh.V.rows()));
    if (!options.allow_non_manifold) {
        const std::size_t bad = non_manifold_edge_count(mesh.F);
        if (bad > 0)
            throw_error(ErrorCode::kCorrupt, what + ": mesh is non-manifold (" + std::to_string(bad) +
                                                 " edges shared by more than two triangles)");
    }
}

Mesh read_mesh(const std::filesystem::path& path, const MeshReadOptions& options) {
    const std::string ext = path.extension().string();
    Mesh mesh;
    if (ext == ".ply" || ext == ".PLY") mesh = read_ply(path);
    else if (ext == ".obj" || ext == ".OBJ") mesh = read_obj(path);
    else throw_error(ErrorCode::kUnsupported, path.string() + ": unknown mesh format (expected .ply or .obj)");
    validate_mesh(mesh, path.string(), options);
    return mesh;
}

void write_ply(const std::filesystem::path& path, const Mesh& mesh, PlyEncoding encoding, const std::string& texture_file) {
    const bool rgb = mesh.colours.rows() == mesh.V.rows() && mesh.colours.rows() > 0;
    const bool uv = mesh.uv.rows() == mesh.V.rows() && mesh.uv.rows() > 0;
    std::ostringstream out;
    out << "ply\nformat " << (encoding == PlyEncoding::kBinary ? "binary_little_endian" : "ascii") << " 1.0\n"
        << "comment written by facestation\n";
    // MeshLab's convention for the image the uv point into; importers that know it load the texture.
    if (!texture_file.empty()) out << "comment TextureFile " << texture_file << "\n";
    out << "element vertex " << mesh.V.rows() << "\nproperty float x\nproperty float y\nproperty float z\n";
    if (rgb) out << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
    // s, t: the names Blender's importer reads as texture coordinates (MeshLab's too; our reader takes both).
    if (uv) out << "property float s\nproperty float t\n";
    out << "element face " << mesh.F.rows() << "\nproperty list uchar int vertex_indices\nend_header\n";
    if (encoding == PlyEncoding::kBinary) {
        auto put = [&out](const auto& value) { out.write(reinterpret_cast<const char*>(&value), sizeof value); };
        for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
            for (int k = 0; k < 3; ++k) put(static_cast<float>(mesh.V(v, k)));
            if (rgb) for (int k = 0; k < 3; ++k) put(mesh.colours(v, k));
            if (uv) for (int k = 0; k < 2; ++k) put(static_cast<float>(mesh.uv(v, k)));
        }
        for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
            put(static_cast<std::uint8_t>(3));
            for (int k = 0; k < 3; ++k) put(static_cast<std::int32_t>(mesh.F(f, k)));
        }
    } else {
        out.precision(9);
        for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
            out << static_cast<float>(mesh.V(v, 0)) << ' ' << static_cast<float>(mesh.V(v, 1)) << ' '
                << static_cast<float>(mesh.V(v, 2));
            if (rgb) out << ' ' << int(mesh.colours(v, 0)) << ' ' << int(mesh.colours(v, 1)) << ' ' << int(mesh.colours(v, 2));
            if (uv) out << ' ' << static_cast<float>(mesh.uv(v, 0)) << ' ' << static_cast<float>(mesh.uv(v, 1));
            out << '\n';
        }
        for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) out << "3 " << mesh.F(f, 0) << ' ' << mesh.F(f, 1) << ' ' << mesh.F(f, 2) << '\n';
    }
    write_file_atomically(path, out.str());
}

}  // namespace facestation
