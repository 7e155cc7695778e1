// Loading the ICT face model through OpenMesh, with a binary cache; evaluating faces from weights.
#include "facestation/processing/face_model.h"

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>

#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"

namespace facestation::processing {

namespace fs = std::filesystem;

namespace {

constexpr double kCentimetresToMillimetres = 10.0;
constexpr char kCacheMagic[8] = {'F', 'S', 'I', 'C', 'T', 'M', 'D', 'L'};
constexpr std::uint32_t kCacheVersion = 1;

struct PolyTraits : public OpenMesh::DefaultTraits {
    using Point = OpenMesh::Vec3d;
    using TexCoord2D = OpenMesh::Vec2d;
};
using PolyMesh = OpenMesh::PolyMesh_ArrayKernelT<PolyTraits>;

fs::path shape_path(const fs::path& dir, const std::string& name) { return dir / "FaceXModel" / (name + ".obj"); }

// Reads only vertex positions (the shared copy's shape files hold nothing else), mm.
Positions read_obj_positions(const fs::path& path, int expected) {
    if (!fs::exists(path)) throw_error(ErrorCode::kNotFound, path.string() + ": no such file");
    PolyMesh mesh;
    OpenMesh::IO::Options opt;
    if (!OpenMesh::IO::read_mesh(mesh, path.string(), opt))
        throw_error(ErrorCode::kCorrupt, path.string() + ": OpenMesh could not read the OBJ file");
    if (static_cast<int>(mesh.n_vertices()) != expected)
        throw_error(ErrorCode::kCorrupt, path.string() + ": has " + std::to_string(mesh.n_vertices()) +
                                             " vertices, expected " + std::to_string(expected));
    Positions V(expected, 3);
    for (const auto vh : mesh.vertices()) {
        const auto& p = mesh.point(vh);
        V.row(vh.idx()) << p[0] * kCentimetresToMillimetres, p[1] * kCentimetresToMillimetres,
            p[2] * kCentimetresToMillimetres;
    }
    return V;
}

// The neutral mesh's polygons and texture corners. OpenMesh's half-edge kernel refuses the model's
// non-manifold helper shells (eyelashes, lacrimal fluid) and would renumber the polygons after them,
// so the polygon list, which the model's index ranges refer to, is read straight from the 'f' lines.
void read_neutral_topology(const fs::path& path, FaceModel& model) {
    std::ifstream in(path);
    if (!in) throw_error(ErrorCode::kNotFound, path.string() + ": cannot open");
    std::vector<double> uv;
    std::vector<int> tri, tri_uv, tri_poly;
    std::string line;
    int polygon = 0;
    std::vector<int> pv, pt;
    while (std::getline(in, line)) {
        if (line.rfind("vt ", 0) == 0) {
            std::istringstream w(line.substr(3));
            double u = 0, v = 0;
            w >> u >> v;
            uv.push_back(u);
            uv.push_back(v);
        } else if (line.rfind("f ", 0) == 0) {
            std::istringstream w(line.substr(2));
            std::string corner;
            pv.clear();
            pt.clear();
            while (w >> corner) {
                const auto slash = corner.find('/');
                pv.push_back(std::stoi(corner.substr(0, slash)) - 1);
                pt.push_back(slash == std::string::npos ? -1 : std::stoi(corner.substr(slash + 1)) - 1);
            }
            if (pv.size() < 3) throw_error(ErrorCode::kCorrupt, path.string() + ": polygon with fewer than 3 corners");
            for (std::size_t k = 1; k + 1 < pv.size(); ++k) {
                tri.insert(tri.end(), {pv[0], pv[k], pv[k + 1]});
                tri_uv.insert(tri_uv.end(), {pt[0], pt[k], pt[k + 1]});
                tri_poly.push_back(polygon);
            }
            ++polygon;
        }
    }
    model.uv = Eigen::Map<TexCoords>(uv.data(), static_cast<Eigen::Index>(uv.size() / 2), 2);
    model.triangles = Eigen::Map<Triangles>(tri.data(), static_cast<Eigen::Index>(tri.size() / 3), 3);
    model.triangle_uv = Eigen::Map<Triangles>(tri_uv.data(), static_cast<Eigen::Index>(tri_uv.size() / 3), 3);
    model.triangle_polygon = std::move(tri_poly);
}

// Cache key: names, sizes and modification times of the source files (FNV-1a). Hashing the ~160 MB of
// content instead would alone take most of the half-second budget for a cached load.
std::uint64_t source_key(const fs::path& dir, const std::vector<std::string>& names) {
    std::uint64_t h = 1469598103934665603ull;
    auto mix = [&h](const void* data, std::size_t n) {
        const auto* p = static_cast<const unsigned char*>(data);
        for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
    };
    for (const auto& name : names) {
        const fs::path p = name == "vertex_indices" ? dir / "FaceXModel" / "vertex_indices.json" : shape_path(dir, name);
        std::error_code ec;
        const auto size = fs::file_size(p, ec);
        const auto time = fs::last_write_time(p, ec).time_since_epoch().count();
        mix(name.data(), name.size());
        mix(&size, sizeof size);
        mix(&time, sizeof time);
    }
    return h;
}

fs::path default_cache_dir() {
    if (const char* c = std::getenv("FACESTATION_CACHE"); c && *c) return c;
    if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return fs::path(x) / "facestation";
    if (const char* home = std::getenv("HOME"); home && *home) return fs::path(home) / ".cache" / "facestation";
    return fs::temp_directory_path() / "facestation-cache";
}

// --- binary cache: header, then each array as (rows, cols, raw bytes) ---------------------------------
template <typename M>
void put_matrix(std::string& out, const M& m) {
    const std::int64_t rows = m.rows(), cols = m.cols();
    out.append(reinterpret_cast<const char*>(&rows), sizeof rows);
    out.append(reinterpret_cast<const char*>(&cols), sizeof cols);
    out.append(reinterpret_cast<const char*>(m.data()), sizeof(typename M::Scalar) * static_cast<std::size_t>(m.size()));
}

class Reader {
public:
    explicit Reader(const std::string& bytes) : bytes_(bytes) {}
    bool take(void* dst, std::size_t n) {
        if (pos_ + n > bytes_.size()) return false;
        std::memcpy(dst, bytes_.data() + pos_, n);
        pos_ += n;
        return true;
    }
    template <typename M>
    bool matrix(M& m) {
        std::int64_t rows = 0, cols = 0;
        if (!take(&rows, sizeof rows) || !take(&cols, sizeof cols) || rows < 0 || cols < 0) return false;
        if (M::ColsAtCompileTime != Eigen::Dynamic && cols != M::ColsAtCompileTime) return false;
        m.resize(rows, cols);
        return take(m.data(), sizeof(typename M::Scalar) * static_cast<std::size_t>(rows * cols));
    }
    bool string(std::string& s) {
        std::uint32_t n = 0;
        if (!take(&n, sizeof n) || n > 4096) return false;
        s.resize(n);
        return take(s.data(), n);
    }
    bool done() const { return pos_ == bytes_.size(); }

private:
    const std::string& bytes_;
    std::size_t pos_ = 0;
};

std::string serialise(const FaceModel& m, std::uint64_t key) {
    std::string out(kCacheMagic, sizeof kCacheMagic);
    out.append(reinterpret_cast<const char*>(&kCacheVersion), sizeof kCacheVersion);
    out.append(reinterpret_cast<const char*>(&key), sizeof key);
    put_matrix(out, m.neutral);
    put_matrix(out, m.triangles);
    const Eigen::VectorXi poly = Eigen::Map<const Eigen::VectorXi>(m.triangle_polygon.data(), static_cast<Eigen::Index>(m.triangle_polygon.size()));
    put_matrix(out, poly);
    put_matrix(out, m.uv);
    put_matrix(out, m.triangle_uv);
    put_matrix(out, m.identity_deltas);
    put_matrix(out, m.expression_deltas);
    const std::uint32_t names = static_cast<std::uint32_t>(m.expression_names.size());
    out.append(reinterpret_cast<const char*>(&names), sizeof names);
    for (const auto& n : m.expression_names) {
        const std::uint32_t len = static_cast<std::uint32_t>(n.size());
        out.append(reinterpret_cast<const char*>(&len), sizeof len);
        out.append(n);
    }
    const Eigen::VectorXi lm = Eigen::Map<const Eigen::VectorXi>(m.multipie68.data(), static_cast<Eigen::Index>(m.multipie68.size()));
    put_matrix(out, lm);
    return out;
}

std::optional<FaceModel> deserialise(const std::string& bytes, std::uint64_t key) {
    Reader r(bytes);
    char magic[8];
    std::uint32_t version = 0;
    std::uint64_t stored_key = 0;
    if (!r.take(magic, sizeof magic) || std::memcmp(magic, kCacheMagic, sizeof magic) != 0) return std::nullopt;
    if (!r.take(&version, sizeof version) || version != kCacheVersion) return std::nullopt;
    if (!r.take(&stored_key, sizeof stored_key) || stored_key != key) return std::nullopt;
    FaceModel m;
    Eigen::VectorXi poly, lm;
    std::uint32_t names = 0;
    if (!r.matrix(m.neutral) || !r.matrix(m.triangles) || !r.matrix(poly) || !r.matrix(m.uv) ||
        !r.matrix(m.triangle_uv) || !r.matrix(m.identity_deltas) || !r.matrix(m.expression_deltas) ||
        !r.take(&names, sizeof names) || names > 1000)
        return std::nullopt;
    m.expression_names.resize(names);
    for (auto& n : m.expression_names)
        if (!r.string(n)) return std::nullopt;
    if (!r.matrix(lm) || !r.done()) return std::nullopt;
    m.triangle_polygon.assign(poly.data(), poly.data() + poly.size());
    m.multipie68.assign(lm.data(), lm.data() + lm.size());
    return m;
}

FaceModel parse_model(const fs::path& dir, const std::vector<std::string>& expression_names,
                      const std::vector<int>& landmarks, int identity_count) {
    FaceModel m;
    const fs::path neutral_path = shape_path(dir, "generic_neutral_mesh");
    m.neutral = read_obj_positions(neutral_path, FaceModel::kVertexCount);
    read_neutral_topology(neutral_path, m);
    const Eigen::Index rows = 3 * FaceModel::kVertexCount;
    const Eigen::VectorXd neutral_flat = Eigen::Map<const Eigen::VectorXd>(m.neutral.data(), rows);
    auto delta = [&](const std::string& name) {
        const Positions shape = read_obj_positions(shape_path(dir, name), FaceModel::kVertexCount);
        return (Eigen::Map<const Eigen::VectorXd>(shape.data(), rows) - neutral_flat).cast<float>().eval();
    };
    m.identity_deltas.resize(rows, identity_count);
    for (int i = 0; i < identity_count; ++i) {
        char name[16];
        std::snprintf(name, sizeof name, "identity%03d", i);
        m.identity_deltas.col(i) = delta(name);
    }
    m.expression_deltas.resize(rows, static_cast<Eigen::Index>(expression_names.size()));
    for (std::size_t j = 0; j < expression_names.size(); ++j)
        m.expression_deltas.col(static_cast<Eigen::Index>(j)) = delta(expression_names[j]);
    m.expression_names = expression_names;
    m.multipie68 = landmarks;
    return m;
}

}  // namespace

std::optional<int> FaceModel::expression_index(const std::string& name) const {
    for (std::size_t j = 0; j < expression_names.size(); ++j)
        if (expression_names[j] == name) return static_cast<int>(j);
    return std::nullopt;
}

Positions FaceModel::evaluate(const Eigen::VectorXd& identity_weights, const Eigen::VectorXd& expression_weights,
                              IndexRange range) const {
    if (identity_weights.size() > identity_deltas.cols())
        throw_error(ErrorCode::kInvalidArgument, "face model: " + std::to_string(identity_weights.size()) +
                                                     " identity weights for " + std::to_string(identity_deltas.cols()) + " modes");
    if (expression_weights.size() > expression_deltas.cols())
        throw_error(ErrorCode::kInvalidArgument, "face model: " + std::to_string(expression_weights.size()) +
                                                     " expression weights for " + std::to_string(expression_deltas.cols()) + " shapes");
    const Eigen::Index first = 3 * range.begin, n = 3 * range.size();
    // Column-major deltas make each vertex range one contiguous block per mode: a single GEMV each.
    Eigen::VectorXf flat = Eigen::Map<const Eigen::VectorXd>(neutral.data() + first, n).cast<float>();
    if (identity_weights.size() > 0)
        flat.noalias() += identity_deltas.block(first, 0, n, identity_weights.size()) * identity_weights.cast<float>();
    if (expression_weights.size() > 0)
        flat.noalias() += expression_deltas.block(first, 0, n, expression_weights.size()) * expression_weights.cast<float>();
    Positions out(range.size(), 3);
    Eigen::Map<Eigen::VectorXd>(out.data(), n) = flat.cast<double>();
    return out;
}

Triangles FaceModel::triangles_of(IndexRange polygons, IndexRange vertices) const {
    std::vector<int> rows;
    for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
        const int p = triangle_polygon[static_cast<std::size_t>(f)];
        if (p >= polygons.begin && p < polygons.end) rows.push_back(static_cast<int>(f));
    }
    Triangles F(static_cast<Eigen::Index>(rows.size()), 3);
    for (std::size_t i = 0; i < rows.size(); ++i) {
        for (int k = 0; k < 3; ++k) {
            const int v = triangles(rows[i], k);
            if (v < vertices.begin || v >= vertices.end)
                throw_error(ErrorCode::kInvalidArgument, "face model: polygon range uses vertex " + std::to_string(v) +
                                                             " outside the requested vertex range");
            F(static_cast<Eigen::Index>(i), k) = v - vertices.begin;
        }
    }
    return F;
}

fs::path locate_face_model_dir() {
    std::vector<fs::path> tried;
    auto ok = [](const fs::path& p) { return fs::exists(p / "FaceXModel" / "generic_neutral_mesh.obj"); };
    if (const char* env = std::getenv("FACESTATION_FACEKIT"); env && *env) {
        if (ok(env)) return env;
        tried.emplace_back(env);
    }
    // ../shared/ict-facekit beside the checkout: look upwards from the working directory and from the
    // executable's folder, so that the build tree, the source tree, CI's clone and an installed
    // `facestation` run from anywhere all find it.
    std::error_code ec;
    for (const fs::path& start : {fs::current_path(ec), fs::read_symlink("/proc/self/exe", ec).parent_path()}) {
        for (fs::path p = start; !p.empty(); p = p.parent_path()) {
            const fs::path candidate = p / ".." / "shared" / "ict-facekit";
            if (ok(candidate)) return fs::weakly_canonical(candidate, ec);
            if (ok(p / "shared" / "ict-facekit")) return p / "shared" / "ict-facekit";
            if (p == p.parent_path()) break;
        }
    }
    const fs::path cached = default_cache_dir() / "ict-facekit";
    if (ok(cached)) return cached;
    throw_error(ErrorCode::kNotFound,
                "ICT face model not found: set FACESTATION_FACEKIT to a copy of ICT-VGL/ICT-FaceKit "
                "(the folder holding FaceXModel/), place it at ../shared/ict-facekit, or run scripts/setup "
                "on a machine with internet to fill " + cached.string());
}

FaceModel load_face_model(const fs::path& dir, const std::optional<fs::path>& cache_dir) {
    const fs::path index_path = dir / "FaceXModel" / "vertex_indices.json";
    std::ifstream index_in(index_path);
    if (!index_in) throw_error(ErrorCode::kNotFound, index_path.string() + ": no such file (is this an ICT-FaceKit folder?)");
    nlohmann::json index;
    try {
        index = nlohmann::json::parse(index_in);
    } catch (const std::exception& e) {
        throw_error(ErrorCode::kCorrupt, index_path.string() + ": " + e.what());
    }
    std::vector<std::string> expressions;
    std::vector<int> landmarks;
    try {
        expressions = index.at("expressions").get<std::vector<std::string>>();
        landmarks = index.at("idx_to_landmark_verts").get<std::vector<int>>();
    } catch (const std::exception& e) {
        throw_error(ErrorCode::kCorrupt, index_path.string() + ": " + e.what());
    }
    int identity_count = 0;
    while (identity_count < 1000) {
        char name[16];
        std::snprintf(name, sizeof name, "identity%03d", identity_count);
        if (!fs::exists(shape_path(dir, name))) break;
        ++identity_count;
    }
    std::vector<std::string> names{"vertex_indices", "generic_neutral_mesh"};
    for (int i = 0; i < identity_count; ++i) {
        char name[16];
        std::snprintf(name, sizeof name, "identity%03d", i);
        names.emplace_back(name);
    }
    names.insert(names.end(), expressions.begin(), expressions.end());
    const std::uint64_t key = source_key(dir, names);

    const fs::path cache = cache_dir.value_or(default_cache_dir()) / "ict-face-model.bin";
    {
        std::ifstream in(cache, std::ios::binary);
        if (in) {
            std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
            if (auto model = deserialise(bytes, key)) return std::move(*model);
        }
    }
    FaceModel model = parse_model(dir, expressions, landmarks, identity_count);
    try {
        fs::create_directories(cache.parent_path());
        write_file_atomically(cache, serialise(model, key));
    } catch (const std::exception&) {
        // A cache that cannot be written only costs time on the next load.
    }
    return model;
}

const FaceModel& default_face_model() {
    static std::once_flag once;
    static std::unique_ptr<FaceModel> model;
    std::call_once(once, [] { model = std::make_unique<FaceModel>(load_face_model(locate_face_model_dir())); });
    return *model;
}

}  // namespace facestation::processing
