// simulate_scan(): Embree ray casting of the range grid (row-timed, through the moving head) and of the
// colour image, then the raw mesh from the organized grid. Each row draws its random numbers from its
// own stream (derive_seed(seed, row)), so the bytes do not depend on the number of threads.
#include "facestation/sim/scanner.h"

#include "facestation/processing/embree_device.h"
#include "facestation/processing/scan_mesh.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <thread>

#include "facestation/core/error.h"
#include "facestation/sim/random.h"

namespace facestation::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;

// The target's BVH (model frame, float). Built once per scan, queried concurrently.
class RayScene {
public:
    RayScene(const Positions& V, const Triangles& F) {
        RTCDevice device = processing::embree_device();
        scene_ = rtcNewScene(device);
        rtcSetSceneFlags(scene_, RTC_SCENE_FLAG_ROBUST);
        rtcSetSceneBuildQuality(scene_, RTC_BUILD_QUALITY_HIGH);
        RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
        auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                               static_cast<std::size_t>(V.rows())));
        auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned),
                                                                  static_cast<std::size_t>(F.rows())));
        if (!vb || !ib) {
            rtcReleaseGeometry(geom);
            throw_error(ErrorCode::kInternal, "Embree: cannot allocate the scan target's buffers");
        }
        for (Eigen::Index i = 0; i < V.rows(); ++i)
            for (int k = 0; k < 3; ++k) vb[3 * i + k] = static_cast<float>(V(i, k));
        for (Eigen::Index i = 0; i < F.rows(); ++i)
            for (int k = 0; k < 3; ++k) ib[3 * i + k] = static_cast<unsigned>(F(i, k));
        rtcCommitGeometry(geom);
        rtcAttachGeometry(scene_, geom);
        rtcReleaseGeometry(geom);
        rtcCommitScene(scene_);
        if (rtcGetDeviceError(device) != RTC_ERROR_NONE) throw_error(ErrorCode::kInternal, "Embree: building the scan target's BVH failed");
    }
    ~RayScene() { rtcReleaseScene(scene_); }
    RayScene(const RayScene&) = delete;
    RayScene& operator=(const RayScene&) = delete;

    struct Hit {
        int triangle;
        double u, v;
    };
    std::optional<Hit> intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_max) const {
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        RTCRayHit rh{};
        set_ray(rh.ray, o, d, 0.0, t_max);
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
        rtcIntersect1(scene_, &ctx, &rh);
        if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
        return Hit{static_cast<int>(rh.hit.primID), rh.hit.u, rh.hit.v};
    }
    bool occluded(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max) const {
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        RTCRay ray{};
        set_ray(ray, o, d, t_min, t_max);
        rtcOccluded1(scene_, &ctx, &ray);
        return ray.tfar == -std::numeric_limits<float>::infinity();
    }

private:
    static void set_ray(RTCRay& r, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max) {
        r.org_x = static_cast<float>(o.x()); r.org_y = static_cast<float>(o.y()); r.org_z = static_cast<float>(o.z());
        r.dir_x = static_cast<float>(d.x()); r.dir_y = static_cast<float>(d.y()); r.dir_z = static_cast<float>(d.z());
        r.tnear = static_cast<float>(t_min);
        r.tfar = static_cast<float>(t_max);
        r.mask = 0xFFFFFFFFu;
        r.flags = 0;
        r.time = 0.0f;
    }
    RTCScene scene_ = nullptr;
};

template <typename Body>
void parallel_rows(int rows, int threads, const Body& body) {
    threads = std::max(1, std::min(threads, rows));
    if (threads == 1) {
        for (int r = 0; r < rows; ++r) body(r);
        return;
    }
    std::vector<std::thread> pool;
    for (int k = 0; k < threads; ++k)
        pool.emplace_back([&, k] {
            for (int r = k; r < rows; r += threads) body(r);
        });
    for (auto& t : pool) t.join();
}

double srgb_encode(double x) {
    x = std::clamp(x, 0.0, 1.0);
    return x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1.0 / 2.4) - 0.055;
}

Eigen::Vector3d random_unit(Random& r) {
    Eigen::Vector3d v;
    do { v = Eigen::Vector3d(r.uniform(-1, 1), r.uniform(-1, 1), r.uniform(-1, 1)); } while (v.squaredNorm() > 1.0 || v.squaredNorm() < 1e-6);
    return v.normalized();
}

struct Camera {
    int width, height;
    double pitch, image_distance;
    Eigen::Vector3d direction(int row, int col) const {
        return Eigen::Vector3d((col + 0.5 - 0.5 * width) * pitch, -(row + 0.5 - 0.5 * height) * pitch, -image_distance).normalized();
    }
};

}  // namespace

std::string_view lens_name(Lens lens) {
    switch (lens) {
        case Lens::kTele: return "tele";
        case Lens::kMiddle: return "middle";
        case Lens::kWide: return "wide";
    }
    return "middle";
}
std::string_view mode_name(ScanMode mode) { return mode == ScanMode::kFine ? "fine" : "fast"; }
std::optional<Lens> parse_lens(std::string_view name) {
    for (Lens l : {Lens::kTele, Lens::kMiddle, Lens::kWide})
        if (lens_name(l) == name) return l;
    return std::nullopt;
}
std::optional<ScanMode> parse_mode(std::string_view name) {
    for (ScanMode m : {ScanMode::kFine, ScanMode::kFast})
        if (mode_name(m) == name) return m;
    return std::nullopt;
}
double focal_length_mm(Lens lens) { return lens == Lens::kTele ? 25.0 : lens == Lens::kMiddle ? 14.0 : 8.0; }
int range_width(ScanMode mode) { return mode == ScanMode::kFine ? 640 : 320; }
int range_height(ScanMode mode) { return mode == ScanMode::kFine ? 480 : 240; }


Eigen::Isometry3d HeadMotion::pose_at(double t) const {
    const double angle = omega.norm() * t;
    Eigen::Isometry3d drift = Eigen::Isometry3d::Identity();
    if (angle > 0) drift = Eigen::Translation3d(pivot) * Eigen::AngleAxisd(angle, omega.normalized()) * Eigen::Translation3d(-pivot);
    drift.pretranslate(velocity * t);
    return drift * pose0;
}

double ScanTruth::row_of(const Eigen::Vector3d& p) const {
    return -(p.y() * image_distance_mm / -p.z()) / pixel_pitch_mm + 0.5 * height - 0.5;
}

Eigen::Vector3d ScanTruth::to_model(const Eigen::Vector3d& p) const { return pose_at_row(row_of(p)).inverse() * p; }

Eigen::Vector3d ScanTruth::to_scanner(const Eigen::Vector3d& p_model) const {
    Eigen::Vector3d p = motion.pose0 * p_model;
    for (int i = 0; i < 3; ++i) p = pose_at_row(row_of(p)) * p_model;
    return p;
}

void validate_scanner_options(const ScannerOptions& o) {
    auto bad = [](const std::string& what) { throw_error(ErrorCode::kInvalidArgument, "scanner: " + what); };
    if (!(o.distance_mm >= 600.0 && o.distance_mm <= 2500.0))
        bad("distance " + std::to_string(o.distance_mm) + " mm is outside the working range 600-2500 mm");
    if (!(o.min_range_mm > 0 && o.min_range_mm < o.max_range_mm)) bad("min_range_mm must be positive and below max_range_mm");
    if (!(o.baseline_mm > 0)) bad("baseline_mm must be positive");
    if (!(o.sensor_width_mm > 0 && o.sensor_height_mm > 0)) bad("sensor size must be positive");
    if (!(o.precision_mm >= 0)) bad("precision_mm must be >= 0");
    if (!(o.max_incidence_deg > 0 && o.max_incidence_deg < 90)) bad("max_incidence_deg must be in (0, 90)");
    if (!(o.detection_threshold >= 0) || !(o.specular_threshold > 0)) bad("thresholds must be >= 0");
    if (!(o.fine_sweep_s > 0 && o.fast_sweep_s > 0)) bad("sweep times must be positive");
    if (!(o.drift_speed_mm_s >= 0 && o.drift_rotation_deg_s >= 0)) bad("drift must be >= 0");
    if (o.colour_width <= 0 || o.colour_height <= 0 || o.colour_width > 8192 || o.colour_height > 8192) bad("colour image size must be 1..8192");
    if (!(o.max_edge_factor > 0)) bad("max_edge_factor must be positive");
    if (o.threads < 1 || o.threads > 64) bad("threads must be 1..64");
    for (const Lamp& l : o.lamps)
        if (!(l.level >= 0 && l.level <= 1)) bad("lamp level must be in [0, 1]");
}

Eigen::Isometry3d place_face(const Positions& V, double distance_mm) {
    if (V.rows() <= 4857) throw_error(ErrorCode::kInvalidArgument, "place_face: not a face-model vertex set");
    const auto narrow = V.topRows(processing::FaceModel::kNarrowFaceVertices.end);
    const Eigen::Vector3d c = 0.5 * (narrow.colwise().minCoeff() + narrow.colwise().maxCoeff()).transpose();
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.translation() = Eigen::Vector3d(-c.x(), -c.y(), -distance_mm - V(4857, 2));
    return pose;
}

namespace {

void check_target(const ScanTarget& target) {
    if (target.V.rows() == 0 || target.F.rows() == 0) throw_error(ErrorCode::kInvalidArgument, "scanner: empty target");
    const auto nf = static_cast<std::size_t>(target.F.rows());
    if (target.material.size() != nf || target.triangle_id.size() != nf || target.raw_region.size() != nf ||
        target.corner_uv.rows() != 3 * target.F.rows())
        throw_error(ErrorCode::kInvalidArgument, "scanner: target's per-triangle arrays do not match its triangles");
    for (std::uint8_t m : target.material)
        if (m >= target.materials.size() || (target.materials[m].textured && !target.texture))
            throw_error(ErrorCode::kInvalidArgument, "scanner: target material out of range or textured without texture");
}

// A point of the target's surface: corners, and the texture coordinates of Embree's (u, v) on a triangle.
struct TargetSurface {
    const ScanTarget& target;
    Eigen::Vector3d corner(int face, int k) const { return target.V.row(target.F(face, k)).transpose(); }
    Eigen::Vector2d uv(int face, double u, double v) const {
        return ((1 - u - v) * target.corner_uv.row(3 * face) + u * target.corner_uv.row(3 * face + 1) + v * target.corner_uv.row(3 * face + 2)).transpose();
    }
};

// The range grid: one ray per pixel, each row at its own time through the moving head, with the laser's
// visibility, detection and triangulation noise. Per pixel also the target triangle hit and Embree's
// (u, v) on it, for the raw mesh's truth.
void sweep_range(const RayScene& scene, const TargetSurface& surface, const Camera& cam, double f, const ScannerOptions& o,
                 ScanTruth& truth, RangeImage& range, std::vector<int>& pixel_face, std::vector<float>& pixel_uv) {
    const ScanTarget& target = surface.target;
    const int W = cam.width, H = cam.height;
    const double cos_max = std::cos(o.max_incidence_deg * kPi / 180.0);
    const double t_max = 4.0 * o.max_range_mm;
    parallel_rows(H, o.threads, [&](int row) {
        Random rng(derive_seed(o.seed, 1000 + static_cast<std::uint64_t>(row)));
        const Eigen::Isometry3d pose = truth.pose_at_row(row), inv = pose.inverse();
        const Eigen::Vector3d origin = inv.translation();
        const Eigen::Vector3d laser = inv * Eigen::Vector3d(0, o.baseline_mm, 0);
        for (int col = 0; col < W; ++col) {
            const std::size_t px = range.pixel(row, col);
            const Eigen::Vector3d d = inv.linear() * cam.direction(row, col);
            const auto hit = scene.intersect(origin, d, t_max);
            if (!hit) continue;
            const int face = hit->triangle;
            pixel_face[px] = face;
            pixel_uv[2 * px] = static_cast<float>(hit->u);
            pixel_uv[2 * px + 1] = static_cast<float>(hit->v);
            truth.pixel_triangle[px] = target.triangle_id[static_cast<std::size_t>(face)];
            auto status = [&](PixelStatus s) { truth.pixel_status[px] = s; };
            const Eigen::Vector3d a = surface.corner(face, 0), b = surface.corner(face, 1), c = surface.corner(face, 2);
            const Eigen::Vector3d P = (1 - hit->u - hit->v) * a + hit->u * b + hit->v * c;
            const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
            const double cos_cam = -n.dot(d);
            if (cos_cam <= 0) { status(PixelStatus::kBackFace); continue; }
            const Eigen::Vector3d Ps = pose * P;
            const double z = -Ps.z();
            if (z < o.min_range_mm || z > o.max_range_mm) { status(PixelStatus::kOutOfRange); continue; }
            if (cos_cam < cos_max) { status(PixelStatus::kGrazingCamera); continue; }
            const Eigen::Vector3d to_laser = laser - P;
            const double laser_distance = to_laser.norm();
            const Eigen::Vector3d l = to_laser / laser_distance;
            const double cos_laser = n.dot(l);
            if (cos_laser <= 0) { status(PixelStatus::kLaserShadow); continue; }
            if (cos_laser < cos_max) { status(PixelStatus::kGrazingLaser); continue; }
            if (scene.occluded(P, l, 0.05, laser_distance)) { status(PixelStatus::kLaserShadow); continue; }
            const SurfaceMaterial& m = target.materials[target.material[static_cast<std::size_t>(face)]];
            double reflectance = m.laser_reflectance;
            if (m.textured) {
                const Eigen::Vector2d uv = surface.uv(face, hit->u, hit->v);
                reflectance = target.texture->sample(uv.x(), uv.y())(3);
            }
            const double falloff = o.distance_mm / laser_distance;
            if (reflectance * cos_laser * falloff * falloff < o.detection_threshold) { status(PixelStatus::kDark); continue; }
            const Eigen::Vector3d mirror = 2.0 * cos_laser * n - l;
            const double lobe = m.specular * std::pow(std::max(0.0, mirror.dot(-d)), m.shininess);
            if (lobe > o.specular_threshold) { status(PixelStatus::kSpecular); continue; }
            if (m.dropout_probability > 0 && rng.uniform() < m.dropout_probability) { status(PixelStatus::kSpecular); continue; }
            const double sigma = o.precision_mm * (z / 600.0) * (z / 600.0) * (25.0 / f) * m.noise_factor / cos_laser;
            const double dz = sigma * rng.normal();
            // The triangulation error lies along the camera ray: the measured point slides on it.
            const Eigen::Vector3d measured = Ps * ((z + dz) / z);
            for (int k = 0; k < 3; ++k) range.xyz[3 * px + static_cast<std::size_t>(k)] = static_cast<float>(measured(k));
            range.valid[px] = 1;
            status(PixelStatus::kMeasured);
        }
    });
}

// Colour image: same camera, taken at colour_time_s, Lambert + Blinn-Phong under the lamps with shadows.
void render_colour(const RayScene& scene, const TargetSurface& surface, const Camera& ccam, const ScanTruth& truth, const ScannerOptions& o,
                   ColourImage& colour) {
    const ScanTarget& target = surface.target;
    const double t_max = 4.0 * o.max_range_mm;
    colour.width = o.colour_width;
    colour.height = o.colour_height;
    colour.rgb.assign(static_cast<std::size_t>(colour.width) * static_cast<std::size_t>(colour.height) * 3, 0);
    const Positions normals = vertex_normals(target.V, target.F);
    const Eigen::Isometry3d pose = truth.motion.pose_at(truth.colour_time_s), inv = pose.inverse();
    const Eigen::Vector3d origin = inv.translation();
    std::vector<Eigen::Vector3d> lamp_pos;
    for (const Lamp& lamp : o.lamps) lamp_pos.push_back(inv * lamp.position);
    parallel_rows(colour.height, o.threads, [&](int row) {
        Random rng(derive_seed(o.seed, 5000000 + static_cast<std::uint64_t>(row)));
        for (int col = 0; col < colour.width; ++col) {
            const Eigen::Vector3d d = inv.linear() * ccam.direction(row, col);
            Eigen::Vector3d rgb(0.02, 0.02, 0.025);  // dark backdrop
            if (const auto hit = scene.intersect(origin, d, t_max)) {
                const int face = hit->triangle;
                const double u = hit->u, v = hit->v;
                const Eigen::Vector3d a = surface.corner(face, 0), b = surface.corner(face, 1), c = surface.corner(face, 2);
                const Eigen::Vector3d P = (1 - u - v) * a + u * b + v * c;
                Eigen::Vector3d N = ((1 - u - v) * normals.row(target.F(face, 0)) + u * normals.row(target.F(face, 1)) +
                                     v * normals.row(target.F(face, 2))).transpose();
                if (N.squaredNorm() < 1e-12 || N.dot(-d) <= 0) N = (b - a).cross(c - a);
                N.normalize();
                if (N.dot(-d) < 0) N = -N;
                const SurfaceMaterial& m = target.materials[target.material[static_cast<std::size_t>(face)]];
                Eigen::Vector3d albedo = m.albedo;
                if (m.textured) {
                    const Eigen::Vector2d uv = surface.uv(face, u, v);
                    albedo = target.texture->sample(uv.x(), uv.y()).head<3>().cast<double>();
                }
                rgb = o.ambient * albedo;
                for (std::size_t i = 0; i < o.lamps.size(); ++i) {
                    const Eigen::Vector3d to = lamp_pos[i] - P;
                    const double dist = to.norm();
                    const Eigen::Vector3d l = to / dist;
                    const double ndl = N.dot(l);
                    if (ndl <= 0 || (o.colour_shadows && scene.occluded(P, l, 0.05, dist))) continue;
                    const double falloff = (1000.0 / dist) * (1000.0 / dist);
                    const Eigen::Vector3d h = (l - d).normalized();
                    const double spec = m.specular * std::pow(std::max(0.0, N.dot(h)), m.shininess);
                    rgb += o.lamps[i].level * falloff * o.lamps[i].colour.cwiseProduct(albedo * ndl + Eigen::Vector3d::Constant(spec));
                }
            }
            for (int k = 0; k < 3; ++k) {
                const double level = 255.0 * srgb_encode(o.exposure * rgb(k)) + o.colour_noise * rng.normal();
                colour.rgb[(static_cast<std::size_t>(row) * static_cast<std::size_t>(colour.width) + static_cast<std::size_t>(col)) * 3 +
                           static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(std::clamp(std::lround(level), 0L, 255L));
            }
        }
    });
}

// Connected components of the triangles (vertex ids 0..vertex_count-1) by union-find; the new id of
// each vertex of a component with at least min_vertices used vertices, -1 for the others (islands and
// unused vertices). `count` gets the number kept.
std::vector<int> keep_large_components(const std::vector<int>& tris, std::size_t vertex_count, int min_vertices, int& count) {
    std::vector<int> parent(vertex_count);
    std::iota(parent.begin(), parent.end(), 0);
    auto find = [&](int x) {
        while (parent[static_cast<std::size_t>(x)] != x) x = parent[static_cast<std::size_t>(x)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(x)])];
        return x;
    };
    for (std::size_t t = 0; t < tris.size(); t += 3) {
        const int r0 = find(tris[t]);
        for (int k = 1; k < 3; ++k) {
            const int rk = find(tris[t + static_cast<std::size_t>(k)]);
            if (rk != r0) parent[static_cast<std::size_t>(std::max(rk, r0))] = std::min(rk, r0);
        }
    }
    std::vector<int> size(vertex_count, 0);
    std::vector<char> used(vertex_count, 0);
    for (int v : tris) used[static_cast<std::size_t>(v)] = 1;
    for (std::size_t v = 0; v < vertex_count; ++v)
        if (used[v]) ++size[static_cast<std::size_t>(find(static_cast<int>(v)))];
    std::vector<int> new_id(vertex_count, -1);
    count = 0;
    for (std::size_t v = 0; v < vertex_count; ++v)
        if (used[v] && size[static_cast<std::size_t>(find(static_cast<int>(v)))] >= min_vertices) new_id[v] = count++;
    return new_id;
}

// Raw mesh: valid samples on the raw region, two triangles per grid cell whose edges are short
// compared with the pixel footprint (a longer edge spans a depth jump: nose silhouette, eyelid).
// Islands below min_component_vertices are dropped. Each vertex takes the colour under its range pixel
// and the truth of the triangle its ray hit.
void build_raw_mesh(const ScanTarget& target, const Camera& cam, const ScannerOptions& o, const std::vector<int>& pixel_face,
                    const std::vector<float>& pixel_uv, SimulatedScan& out) {
    const RangeImage& range = out.scan.range;
    const ColourImage& colour = out.scan.colour;
    ScanTruth& truth = out.truth;
    const int W = cam.width, H = cam.height;
    const std::size_t npix = static_cast<std::size_t>(W) * static_cast<std::size_t>(H);
    std::vector<int> vid(npix, -1);
    std::vector<std::size_t> pix_of;
    for (std::size_t px = 0; px < npix; ++px)
        if (range.valid[px] && target.raw_region[static_cast<std::size_t>(pixel_face[px])]) {
            vid[px] = static_cast<int>(pix_of.size());
            pix_of.push_back(px);
        }
    auto point = [&](std::size_t px) { return Eigen::Vector3d(range.xyz[3 * px], range.xyz[3 * px + 1], range.xyz[3 * px + 2]); };
    const Triangles grid = processing::triangulate_range_grid(range, vid, [&](std::size_t px) {
        return o.max_edge_factor * cam.pitch * (-point(px).z()) / cam.image_distance;
    });
    const std::vector<int> tris(grid.data(), grid.data() + grid.size());
    int count = 0;
    const std::vector<int> new_id = keep_large_components(tris, pix_of.size(), o.min_component_vertices, count);
    Mesh& raw = out.scan.raw;
    raw.V.resize(count, 3);
    raw.colours.resize(count, 3);
    raw.uv.resize(count, 2);
    truth.vertex_triangle.resize(static_cast<std::size_t>(count));
    truth.vertex_barycentric.resize(count, 3);
    out.scan.raw_pixel.resize(static_cast<std::size_t>(count));
    const int scale_x = std::max(1, colour.width / W), scale_y = std::max(1, colour.height / H);
    for (std::size_t v = 0; v < pix_of.size(); ++v) {
        const int i = new_id[v];
        if (i < 0) continue;
        const std::size_t px = pix_of[v];
        const int row = static_cast<int>(px / static_cast<std::size_t>(W)), col = static_cast<int>(px % static_cast<std::size_t>(W));
        raw.V.row(i) = point(px).transpose();
        raw.uv.row(i) = Eigen::Vector2d((col + 0.5) / W, 1.0 - (row + 0.5) / H).transpose();
        // Colour: the block of colour pixels under the range pixel (1 x 1 FINE, 2 x 2 FAST).
        Eigen::Vector3i sum = Eigen::Vector3i::Zero();
        int n = 0;
        for (int dy = 0; dy < scale_y; ++dy)
            for (int dx = 0; dx < scale_x; ++dx) {
                const int cy = std::min(colour.height - 1, row * colour.height / H + dy), cx = std::min(colour.width - 1, col * colour.width / W + dx);
                for (int k = 0; k < 3; ++k) sum(k) += colour.rgb[(static_cast<std::size_t>(cy) * static_cast<std::size_t>(colour.width) + static_cast<std::size_t>(cx)) * 3 + static_cast<std::size_t>(k)];
                ++n;
            }
        for (int k = 0; k < 3; ++k) raw.colours(i, k) = static_cast<std::uint8_t>((sum(k) + n / 2) / n);
        out.scan.raw_pixel[static_cast<std::size_t>(i)] = static_cast<int>(px);
        truth.vertex_triangle[static_cast<std::size_t>(i)] = truth.pixel_triangle[px];
        const double u = pixel_uv[2 * px], w = pixel_uv[2 * px + 1];
        truth.vertex_barycentric.row(i) = Eigen::Vector3d(1 - u - w, u, w).transpose();
    }
    std::vector<int> kept;
    for (std::size_t t = 0; t < tris.size(); t += 3) {
        const int a = new_id[static_cast<std::size_t>(tris[t])];
        if (a < 0) continue;
        kept.insert(kept.end(), {a, new_id[static_cast<std::size_t>(tris[t + 1])], new_id[static_cast<std::size_t>(tris[t + 2])]});
    }
    raw.F = Eigen::Map<Triangles>(kept.data(), static_cast<Eigen::Index>(kept.size() / 3), 3);
}

}  // namespace

SimulatedScan simulate_scan(const ScanTarget& target, const Eigen::Isometry3d& pose0, const ScannerOptions& o) {
    validate_scanner_options(o);
    check_target(target);

    const RayScene scene(target.V, target.F);
    const double f = focal_length_mm(o.lens);
    const double image_distance = f * o.distance_mm / (o.distance_mm - f);  // thin lens focused at the distance
    const int W = range_width(o.mode), H = range_height(o.mode);
    const Camera cam{W, H, o.sensor_width_mm / W, image_distance};
    const Camera ccam{o.colour_width, o.colour_height, o.sensor_width_mm / o.colour_width, image_distance};
    const double sweep = o.mode == ScanMode::kFine ? o.fine_sweep_s : o.fast_sweep_s;

    SimulatedScan out;
    ScanTruth& truth = out.truth;
    truth.width = W;
    truth.height = H;
    truth.pixel_pitch_mm = cam.pitch;
    truth.image_distance_mm = image_distance;
    truth.row_time_s = sweep / H;
    truth.colour_time_s = 0.0;
    {
        Random r(derive_seed(o.seed, 0xD81F7));
        truth.motion.pose0 = pose0;
        truth.motion.velocity = random_unit(r) * o.drift_speed_mm_s;
        truth.motion.omega = random_unit(r) * (o.drift_rotation_deg_s * kPi / 180.0);
        // The head turns about a point behind and below the face, roughly the top of the neck.
        truth.motion.pivot = pose0 * Eigen::Vector3d(target.V.colwise().mean().transpose()) + Eigen::Vector3d(0, -60, -60);
    }
    const std::size_t npix = static_cast<std::size_t>(W) * static_cast<std::size_t>(H);
    RangeImage& range = out.scan.range;
    range.width = W;
    range.height = H;
    range.xyz.assign(3 * npix, 0.0f);
    range.valid.assign(npix, 0);
    truth.pixel_status.assign(npix, PixelStatus::kMiss);
    truth.pixel_triangle.assign(npix, -1);
    std::vector<int> pixel_face(npix, -1);          // target triangle
    std::vector<float> pixel_uv(2 * npix, 0.0f);    // Embree's (u, v) on it

    const TargetSurface surface{target};
    sweep_range(scene, surface, cam, f, o, truth, range, pixel_face, pixel_uv);
    render_colour(scene, surface, ccam, truth, o, out.scan.colour);
    build_raw_mesh(target, cam, o, pixel_face, pixel_uv, out);
    return out;
}

}  // namespace facestation::sim
