// Strict PLY and OBJ reading, PLY writing (see mesh_io.h for why this is not delegated to a library).
#include "facestation/core/mesh_io.h"

#include <bit>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"
#include "facestation/core/file_read.h"

namespace facestation {

namespace {

static_assert(std::endian::native == std::endian::little, "binary PLY code assumes a little-endian host");

[[noreturn]] void corrupt(const std::string& source, const std::string& why) {
    throw_error(ErrorCode::kCorrupt, source + ": " + why);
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
    PlyBody(const std::string& source, std::string_view data, std::size_t offset, bool binary)
        : path_(source), data_(data), pos_(offset), binary_(binary) {}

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
        // strtod needs a terminated string, and the view need not be one: copy the token (at most 64 bytes).
        std::size_t len = 0;
        while (pos_ + len < data_.size() && !std::isspace(static_cast<unsigned char>(data_[pos_ + len]))) {
            if (++len > 64) corrupt(path_, "number longer than 64 characters in body near byte " + std::to_string(pos_));
        }
        const std::string token(data_.substr(pos_, len));
        char* end = nullptr;
        const double value = std::strtod(token.c_str(), &end);
        if (end != token.c_str() + token.size() || token.empty())
            corrupt(path_, "malformed number in body near byte " + std::to_string(pos_));
        pos_ += len;
        return value;
    }

private:
    template <typename T>
    static double load(const char* p) {
        T v;
        std::memcpy(&v, p, sizeof v);
        return static_cast<double>(v);
    }

    const std::string& path_;
    std::string_view data_;
    std::size_t pos_;
    bool binary_;
};

// A size in a file is trusted only after it is checked: these fail instead of wrapping around.
std::size_t checked_mul(std::size_t a, std::size_t b, const std::string& source, const std::string& what) {
    std::size_t r = 0;
    if (__builtin_mul_overflow(a, b, &r)) corrupt(source, what + " overflows");
    return r;
}
std::size_t checked_add(std::size_t a, std::size_t b, const std::string& source, const std::string& what) {
    std::size_t r = 0;
    if (__builtin_add_overflow(a, b, &r)) corrupt(source, what + " overflows");
    return r;
}

std::string read_all(const std::filesystem::path& path) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw_error(ErrorCode::kNotFound, path.string() + ": no such file");
    if (std::filesystem::is_directory(path, ec)) throw_error(ErrorCode::kInvalidArgument, path.string() + ": is a directory");
    const auto size = std::filesystem::file_size(path, ec);
    if (!ec && size > kMaxMeshFileBytes)
        throw_error(ErrorCode::kInvalidArgument, path.string() + ": " + std::to_string(size) + " bytes, more than the mesh file limit of " +
                                                     std::to_string(kMaxMeshFileBytes) + " bytes");
    return read_whole_file(path, path.string() + ": cannot open");
}

void append_polygon(std::vector<int>& tris, const std::vector<int>& poly) {
    for (std::size_t k = 1; k + 1 < poly.size(); ++k) {
        tris.push_back(poly[0]);
        tris.push_back(poly[k]);
        tris.push_back(poly[k + 1]);
    }
}

bool is_integer_type(PlyType t) { return t != PlyType::kFloat32 && t != PlyType::kFloat64; }

// A list length or vertex index read as a double: an integer in [0, limit], or the file is corrupt.
std::size_t as_count(double value, std::size_t limit, const std::string& source, const std::string& what) {
    if (!(value >= 0.0) || value > static_cast<double>(limit) || value != std::floor(value))
        corrupt(source, what + " " + std::to_string(value) + " is out of range");
    return static_cast<std::size_t>(value);
}

// The fewest body bytes one item of `e` can take: binary, its fixed-size fields with empty lists;
// ASCII, one digit and one separator per field. Declared counts are checked against this before anything
// is allocated, so a short file cannot claim a large mesh.
std::size_t min_item_bytes(const PlyElement& e, bool binary) {
    std::size_t n = 0;
    for (const auto& p : e.properties) n += binary ? ply_type_size(p.is_list ? p.count_type : p.type) : 2;
    return n;
}

Mesh parse_ply(std::string_view data, const std::string& source) {
    if (data.substr(0, 3) != "ply") corrupt(source, "not a PLY file (no 'ply' magic)");
    const std::size_t header_end = data.find("end_header");
    if (header_end == std::string::npos) corrupt(source, "PLY header has no end_header");
    std::size_t body = data.find('\n', header_end);
    if (body == std::string::npos) corrupt(source, "file is truncated after end_header");
    ++body;

    std::istringstream header{std::string(data.substr(0, header_end))};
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
            else throw_error(ErrorCode::kUnsupported, source + ": PLY format '" + fmt + "' is not supported");
            have_format = true;
        } else if (word == "element") {
            PlyElement e;
            std::string count;
            words >> e.name >> count;
            if (count.empty() || count.size() > 19 || count.find_first_not_of("0123456789") != std::string::npos)
                corrupt(source, "bad element line '" + line.substr(0, 80) + "'");
            e.count = std::stoull(count);
            for (const auto& other : elements)
                if (other.name == e.name) corrupt(source, "element '" + e.name.substr(0, 40) + "' is declared twice");
            elements.push_back(e);
        } else if (word == "property") {
            if (elements.empty()) corrupt(source, "property before any element");
            PlyProperty p;
            std::string type;
            words >> type;
            if (type == "list") {
                std::string count_type, item_type;
                words >> count_type >> item_type >> p.name;
                p.is_list = true;
                if (!parse_ply_type(count_type, p.count_type) || !parse_ply_type(item_type, p.type) || !is_integer_type(p.count_type))
                    corrupt(source, "bad property line '" + line.substr(0, 80) + "'");
            } else {
                words >> p.name;
                if (!parse_ply_type(type, p.type)) corrupt(source, "bad property type in '" + line.substr(0, 80) + "'");
            }
            elements.back().properties.push_back(p);
        }
    }
    if (!have_format) corrupt(source, "PLY header has no format line");

    // Every declared count against the stated limits and the bytes present, before any allocation.
    std::size_t needed = 0;
    const std::size_t present = data.size() - body;
    for (const auto& e : elements) {
        if (e.name == "vertex" && e.count > kMaxMeshVertices)
            throw_error(ErrorCode::kInvalidArgument, source + ": declares " + std::to_string(e.count) + " vertices, more than the limit of " +
                                                         std::to_string(kMaxMeshVertices));
        if (e.name == "face" && e.count > kMaxMeshTriangles)
            throw_error(ErrorCode::kInvalidArgument, source + ": declares " + std::to_string(e.count) + " faces, more than the limit of " +
                                                         std::to_string(kMaxMeshTriangles));
        if (e.count > 0 && e.properties.empty()) corrupt(source, "element '" + e.name.substr(0, 40) + "' has no properties");
        // ASCII's last field needs no separator, hence the one byte of slack.
        needed = checked_add(needed, checked_mul(e.count, min_item_bytes(e, binary), source, "element '" + e.name.substr(0, 40) + "' size"),
                             source, "body size");
    }
    if (needed > present + (binary ? 0 : 1))
        corrupt(source, "file is truncated: the header declares at least " + std::to_string(needed) + " body bytes, " +
                            std::to_string(present) + " are present");

    PlyBody cursor(source, data, body, binary);
    std::vector<double> xyz;
    std::vector<std::uint8_t> rgb;
    std::vector<double> uv;
    std::vector<int> tris;
    std::size_t vertex_count = 0;
    bool has_rgb = false, has_uv = false;
    const std::size_t max_list = present;  // a list cannot hold more items than there are bytes
    auto skip_list = [&](const PlyProperty& p, const std::string& where) {
        const std::size_t n = as_count(cursor.read(p.count_type), max_list, source, where + " list length");
        for (std::size_t j = 0; j < n; ++j) cursor.read(p.type);
    };
    for (const auto& e : elements) {
        if (e.name == "vertex") {
            vertex_count = e.count;
            int ix = -1, iy = -1, iz = -1, ir = -1, ig = -1, ib = -1, iu = -1, iv = -1;
            for (std::size_t k = 0; k < e.properties.size(); ++k) {
                const auto& n = e.properties[k].name;
                const int i = static_cast<int>(k);
                if (e.properties[k].is_list) continue;
                if (n == "x") ix = i;
                else if (n == "y") iy = i;
                else if (n == "z") iz = i;
                else if (n == "red") ir = i;
                else if (n == "green") ig = i;
                else if (n == "blue") ib = i;
                else if (n == "u" || n == "s" || n == "texture_u") iu = i;
                else if (n == "v" || n == "t" || n == "texture_v") iv = i;
            }
            if (ix < 0 || iy < 0 || iz < 0) corrupt(source, "vertex element lacks x, y or z");
            // Colours are kept when stored as integers (uchar in every file the station writes).
            has_rgb = ir >= 0 && ig >= 0 && ib >= 0 && is_integer_type(e.properties[static_cast<std::size_t>(ir)].type) &&
                      is_integer_type(e.properties[static_cast<std::size_t>(ig)].type) &&
                      is_integer_type(e.properties[static_cast<std::size_t>(ib)].type);
            has_uv = iu >= 0 && iv >= 0;
            xyz.resize(e.count * 3);  // e.count <= kMaxMeshVertices, so no overflow
            if (has_rgb) rgb.resize(e.count * 3);
            if (has_uv) uv.resize(e.count * 2);
            std::vector<double> values(e.properties.size());
            for (std::size_t v = 0; v < e.count; ++v) {
                for (std::size_t k = 0; k < e.properties.size(); ++k) {
                    const auto& p = e.properties[k];
                    if (p.is_list) {
                        skip_list(p, "vertex " + std::to_string(v));
                        values[k] = 0.0;
                    } else {
                        values[k] = cursor.read(p.type);
                    }
                }
                xyz[3 * v] = values[static_cast<std::size_t>(ix)];
                xyz[3 * v + 1] = values[static_cast<std::size_t>(iy)];
                xyz[3 * v + 2] = values[static_cast<std::size_t>(iz)];
                if (has_rgb)
                    for (int c = 0; c < 3; ++c)
                        rgb[3 * v + static_cast<std::size_t>(c)] = static_cast<std::uint8_t>(
                            as_count(values[static_cast<std::size_t>(c == 0 ? ir : c == 1 ? ig : ib)], 255, source, "vertex " + std::to_string(v) + " colour"));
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
                    const std::string where = "face " + std::to_string(f);
                    const double n = cursor.read(p.count_type);
                    if (n < 0 || n > 1000 || n != std::floor(n)) corrupt(source, where + " has a bad corner count");
                    poly.assign(static_cast<std::size_t>(n), 0);
                    for (auto& idx : poly)
                        idx = static_cast<int>(as_count(cursor.read(p.type), static_cast<std::size_t>(std::numeric_limits<int>::max()), source,
                                                        where + " vertex index"));
                    if (p.name == "vertex_indices" || p.name == "vertex_index") {
                        if (poly.size() < 3) corrupt(source, where + " has fewer than 3 corners");
                        if (tris.size() / 3 + poly.size() - 2 > kMaxMeshTriangles)
                            throw_error(ErrorCode::kInvalidArgument, source + ": more than the limit of " + std::to_string(kMaxMeshTriangles) + " triangles");
                        append_polygon(tris, poly);
                        got_indices = true;
                    }
                }
                if (!got_indices) corrupt(source, "face element lacks vertex_indices");
            }
        } else {
            // Unknown elements (edges, materials): skip their data to stay in step.
            for (std::size_t i = 0; i < e.count; ++i)
                for (const auto& p : e.properties) {
                    if (p.is_list) skip_list(p, e.name.substr(0, 40) + " " + std::to_string(i));
                    else cursor.read(p.type);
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

Mesh parse_obj(std::string_view data, const std::string& source) {
    std::vector<double> xyz;
    std::vector<int> tris;
    std::vector<int> poly;
    std::size_t line_no = 0;
    std::size_t pos = 0;
    while (pos < data.size()) {
        std::size_t eol = data.find('\n', pos);
        if (eol == std::string_view::npos) eol = data.size();
        const std::string line(data.substr(pos, eol - pos));
        pos = eol + 1;
        ++line_no;
        if (line.size() < 2) continue;
        if (line[0] == 'v' && line[1] == ' ') {
            std::istringstream w(line.substr(2));
            double x, y, z;
            if (!(w >> x >> y >> z)) corrupt(source, "line " + std::to_string(line_no) + ": malformed vertex");
            if (xyz.size() / 3 >= kMaxMeshVertices)
                throw_error(ErrorCode::kInvalidArgument, source + ": more than the limit of " + std::to_string(kMaxMeshVertices) + " vertices");
            xyz.insert(xyz.end(), {x, y, z});
        } else if (line[0] == 'f' && line[1] == ' ') {
            std::istringstream w(line.substr(2));
            std::string corner;
            poly.clear();
            const long vertices = static_cast<long>(xyz.size() / 3);
            while (w >> corner) {
                errno = 0;
                const long idx = std::strtol(corner.c_str(), nullptr, 10);
                // OBJ indices are 1-based; negative ones count back from the last vertex. Out-of-range
                // positive ones are left to validate_mesh, which names the triangle.
                if (idx == 0 || errno == ERANGE || idx > std::numeric_limits<int>::max() || idx < -vertices)
                    corrupt(source, "line " + std::to_string(line_no) + ": bad face index '" + corner.substr(0, 40) + "'");
                poly.push_back(idx > 0 ? static_cast<int>(idx - 1) : static_cast<int>(vertices + idx));
            }
            if (poly.size() < 3) corrupt(source, "line " + std::to_string(line_no) + ": face with fewer than 3 corners");
            if (tris.size() / 3 + poly.size() - 2 > kMaxMeshTriangles)
                throw_error(ErrorCode::kInvalidArgument, source + ": more than the limit of " + std::to_string(kMaxMeshTriangles) + " triangles");
            append_polygon(tris, poly);
        }
    }
    Mesh mesh;
    mesh.V = Eigen::Map<Positions>(xyz.data(), static_cast<Eigen::Index>(xyz.size() / 3), 3);
    mesh.F = Eigen::Map<Triangles>(tris.data(), static_cast<Eigen::Index>(tris.size() / 3), 3);
    return mesh;
}

std::optional<MeshFormat> format_of(const std::filesystem::path& path) {
    const std::string ext = path.extension().string();
    if (ext == ".ply" || ext == ".PLY") return MeshFormat::kPly;
    if (ext == ".obj" || ext == ".OBJ") return MeshFormat::kObj;
    return std::nullopt;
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

Mesh decode_mesh(std::string_view bytes, MeshFormat format, const std::string& source_name, const MeshReadOptions& options) {
    if (bytes.size() > kMaxMeshFileBytes)
        throw_error(ErrorCode::kInvalidArgument, source_name + ": " + std::to_string(bytes.size()) + " bytes, more than the mesh file limit of " +
                                                     std::to_string(kMaxMeshFileBytes) + " bytes");
    Mesh mesh = format == MeshFormat::kPly ? parse_ply(bytes, source_name) : parse_obj(bytes, source_name);
    validate_mesh(mesh, source_name, options);
    return mesh;
}

Mesh read_mesh(const std::filesystem::path& path, const MeshReadOptions& options) {
    const auto format = format_of(path);
    if (!format) throw_error(ErrorCode::kUnsupported, path.string() + ": unknown mesh format (expected .ply or .obj)");
    return decode_mesh(read_all(path), *format, path.string(), options);
}

void check_mesh_extension(const std::filesystem::path& path, const std::string& what) {
    if (path.extension() != ".ply" && path.extension() != ".PLY")
        throw_error(ErrorCode::kInvalidArgument, what + " " + path.string() + ": the station writes meshes as PLY; give a name ending in .ply");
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
