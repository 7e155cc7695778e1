// The simulated scanner's picture sources: an analytic head (fast, no model), a face of the ICT model
// rasterised through the scanner's pinhole (its field of view derived from the VIVID 910 specification),
// and the full sim/scanner
// physics. All return the organized grid of the configured mode and a 640 x 480 colour image.
#include <algorithm>
#include <array>
#include <cmath>
#include <mutex>
#include <optional>

#include <Eigen/Core>

#include "facestation/core/error.h"
#include "facestation/drivers/frame_source.h"
#include "facestation/sim/simulated_subject.h"
#include "facestation/processing/face_model.h"
#include "facestation/sim/albedo.h"
#include "facestation/sim/person.h"
#include "facestation/sim/person_scan.h"
#include "facestation/sim/resampled_face.h"
#include "facestation/sim/scanner.h"

namespace facestation::drivers {

namespace {

constexpr double kSensorWidthMm = 4.8;   // 1/3-inch CCD (derived from the VIVID 910 specification)
constexpr double kSensorHeightMm = 3.6;
constexpr int kColourWidth = 640;
constexpr int kColourHeight = 480;

double focal_mm(ScannerLens lens) {
    switch (lens) {
        case ScannerLens::kTele: return 25.0;
        case ScannerLens::kMiddle: return 14.0;
        case ScannerLens::kWide: return 8.0;
    }
    return 14.0;
}

// Ray of pixel (row, col) of a width x height grid: direction through the pinhole, z = -1.
Eigen::Vector3d pixel_ray(double f, int width, int height, double row, double col) {
    return {((col + 0.5) / width - 0.5) * kSensorWidthMm / f, (0.5 - (row + 0.5) / height) * kSensorHeightMm / f, -1.0};
}

// Lamps to the left and right of the scanner, a little in front (as sim::ScannerOptions' defaults).
const std::array<Eigen::Vector3d, 2> kLampPositions{Eigen::Vector3d(-450.0, 250.0, -150.0), Eigen::Vector3d(450.0, 200.0, -150.0)};

double lamp_light(const std::vector<double>& levels, const Eigen::Vector3d& p, const Eigen::Vector3d& n) {
    double light = 0.12;  // ambient
    for (std::size_t i = 0; i < kLampPositions.size() && i < levels.size(); ++i)
        light += 0.8 * levels[i] * std::max(0.0, n.dot((kLampPositions[i] - p).normalized()));
    return light;
}

void put_rgb(ColourImage& img, std::size_t pixel, double light, const Eigen::Vector3d& albedo) {
    for (int c = 0; c < 3; ++c)
        img.rgb[3 * pixel + static_cast<std::size_t>(c)] =
            static_cast<std::uint8_t>(std::clamp(255.0 * albedo[c] * light, 0.0, 255.0));
}

// The analytic head: an ellipsoid (radii 75 x 105 x 95 mm) whose front is at the focus distance, plus
// a Gaussian nose.
struct Head {
    Eigen::Vector3d centre;
    Eigen::Vector3d radii{75.0, 105.0, 95.0};

    // Nearest hit along `ray` from the origin: point and normal.
    std::optional<std::pair<Eigen::Vector3d, Eigen::Vector3d>> hit(const Eigen::Vector3d& ray) const {
        const Eigen::Vector3d d = ray.cwiseQuotient(radii);
        const Eigen::Vector3d o = (-centre).cwiseQuotient(radii);
        const double a = d.squaredNorm(), b = 2 * o.dot(d), c = o.squaredNorm() - 1.0;
        const double disc = b * b - 4 * a * c;
        if (disc < 0) return std::nullopt;
        const double t = (-b - std::sqrt(disc)) / (2 * a);
        Eigen::Vector3d p = ray * t;
        Eigen::Vector3d n = (p - centre).cwiseQuotient(radii.cwiseProduct(radii)).normalized();
        const double dx = p.x() - centre.x(), dy = p.y() - centre.y() + 5.0;
        const double nose = 22.0 * std::exp(-(dx * dx) / (2 * 11.0 * 11.0) - (dy * dy) / (2 * 22.0 * 22.0));
        p.z() += nose * std::max(0.0, n.z());
        if (nose > 0.5) n = (n + Eigen::Vector3d(-dx / 11.0, -dy / 22.0, 0.0) * 0.5 * nose / 22.0).normalized();
        if (n.dot(-p.normalized()) < 0.2) return std::nullopt;  // grazing: the stripe gives no peak
        return std::make_pair(p, n);
    }
};

}  // namespace

FrameSource make_synthetic_head_source() {
    return [](const FrameRequest& request) {
        const double f = focal_mm(request.config.lens);
        const double distance = request.config.focus_distance_mm;
        const Head head{Eigen::Vector3d(0.0, 0.0, -distance - 95.0)};
        ScanImages s;
        auto& r = s.range;
        r.width = range_width(request.config.mode);
        r.height = range_height(request.config.mode);
        r.xyz.assign(static_cast<std::size_t>(r.width) * r.height * 3, 0.0f);
        r.valid.assign(static_cast<std::size_t>(r.width) * r.height, 0);
        const bool laser_on = request.config.laser_power > 0;
        for (int row = 0; row < r.height; ++row)
            for (int col = 0; col < r.width; ++col) {
                const auto h = head.hit(pixel_ray(f, r.width, r.height, row, col));
                if (!h || !laser_on) continue;
                const std::size_t i = static_cast<std::size_t>(row) * r.width + col;
                for (int k = 0; k < 3; ++k) r.xyz[3 * i + static_cast<std::size_t>(k)] = static_cast<float>(h->first[k]);
                r.valid[i] = 1;
            }
        auto& c = s.colour;
        c.width = kColourWidth;
        c.height = kColourHeight;
        c.rgb.assign(static_cast<std::size_t>(c.width) * c.height * 3, 0);
        const Eigen::Vector3d skin(0.85, 0.62, 0.50);
        for (int row = 0; row < c.height; ++row)
            for (int col = 0; col < c.width; ++col) {
                const auto h = head.hit(pixel_ray(f, c.width, c.height, row, col));
                if (!h) continue;
                put_rgb(c, static_cast<std::size_t>(row) * c.width + col, lamp_light(request.lamp_levels, h->first, h->second), skin);
            }
        return s;
    };
}

namespace {

// Rasterises a mesh (scanner frame) into a width x height grid through the pinhole: per pixel the
// nearest surface point (interpolated in the image plane, good enough for sub-millimetre triangles)
// and its normal.
struct Raster {
    int width, height;
    std::vector<float> depth;  // -z of the nearest point, 0 = none
    std::vector<Eigen::Vector3f> point, normal;
};

Raster rasterise(const Positions& V, const Positions& N, const Triangles& F, double f, int width, int height) {
    Raster out{width, height, std::vector<float>(static_cast<std::size_t>(width) * height, 0.0f), {}, {}};
    out.point.resize(out.depth.size(), Eigen::Vector3f::Zero());
    out.normal.resize(out.depth.size(), Eigen::Vector3f::Zero());
    const double sx = f / kSensorWidthMm * width, sy = f / kSensorHeightMm * height;
    auto project = [&](const Eigen::Vector3d& p) {
        return Eigen::Vector2d(sx * p.x() / -p.z() + 0.5 * width - 0.5, 0.5 * height - 0.5 - sy * p.y() / -p.z());
    };
    for (Eigen::Index t = 0; t < F.rows(); ++t) {
        const Eigen::Vector3d p[3] = {V.row(F(t, 0)).transpose(), V.row(F(t, 1)).transpose(), V.row(F(t, 2)).transpose()};
        if (p[0].z() >= 0 || p[1].z() >= 0 || p[2].z() >= 0) continue;
        const Eigen::Vector2d q[3] = {project(p[0]), project(p[1]), project(p[2])};
        const double area = (q[1] - q[0]).x() * (q[2] - q[0]).y() - (q[1] - q[0]).y() * (q[2] - q[0]).x();
        if (std::abs(area) < 1e-12) continue;
        const int c0 = std::max(0, static_cast<int>(std::ceil(std::min({q[0].x(), q[1].x(), q[2].x()}))));
        const int c1 = std::min(width - 1, static_cast<int>(std::floor(std::max({q[0].x(), q[1].x(), q[2].x()}))));
        const int r0 = std::max(0, static_cast<int>(std::ceil(std::min({q[0].y(), q[1].y(), q[2].y()}))));
        const int r1 = std::min(height - 1, static_cast<int>(std::floor(std::max({q[0].y(), q[1].y(), q[2].y()}))));
        for (int r = r0; r <= r1; ++r)
            for (int c = c0; c <= c1; ++c) {
                const Eigen::Vector2d x(c, r);
                double w[3];
                for (int k = 0; k < 3; ++k) {
                    const auto& a = q[(k + 1) % 3];
                    const auto& b = q[(k + 2) % 3];
                    w[k] = ((b - a).x() * (x - a).y() - (b - a).y() * (x - a).x()) / area;
                }
                if (w[0] < 0 || w[1] < 0 || w[2] < 0) continue;
                const Eigen::Vector3d point = w[0] * p[0] + w[1] * p[1] + w[2] * p[2];
                const std::size_t i = static_cast<std::size_t>(r) * width + c;
                if (out.depth[i] != 0.0f && out.depth[i] <= -point.z()) continue;
                out.depth[i] = static_cast<float>(-point.z());
                out.point[i] = point.cast<float>();
                Eigen::Vector3d n = w[0] * N.row(F(t, 0)) + w[1] * N.row(F(t, 1)) + w[2] * N.row(F(t, 2));
                out.normal[i] = n.normalized().cast<float>();
            }
    }
    return out;
}

}  // namespace

FrameSource make_resampled_face_source(std::uint64_t seed) {
    // The face is made once (it takes a second), placed per request at the focus distance.
    struct State {
        std::once_flag once;
        Mesh mesh;
        Positions normals;
        Positions truth;
    };
    auto state = std::make_shared<State>();
    return [state, seed](const FrameRequest& request) {
        std::call_once(state->once, [&] {
            const auto face = sim::make_resampled_face(processing::default_face_model(), seed);
            state->mesh = face.scan.mesh;
            state->truth = face.truth.V;
        });
        const Eigen::Isometry3d pose = sim::place_face(state->truth, request.config.focus_distance_mm);
        Positions V = (state->mesh.V * pose.linear().transpose()).rowwise() + pose.translation().transpose();
        const Positions N = vertex_normals(V, state->mesh.F);
        const double f = focal_mm(request.config.lens);
        ScanImages s;
        const int w = range_width(request.config.mode), h = range_height(request.config.mode);
        const Raster range = rasterise(V, N, state->mesh.F, f, w, h);
        s.range.width = w;
        s.range.height = h;
        s.range.xyz.assign(static_cast<std::size_t>(w) * h * 3, 0.0f);
        s.range.valid.assign(static_cast<std::size_t>(w) * h, 0);
        for (std::size_t i = 0; i < range.depth.size(); ++i) {
            if (range.depth[i] == 0.0f || request.config.laser_power == 0) continue;
            const Eigen::Vector3f view = -range.point[i].normalized();
            if (range.normal[i].dot(view) < 0.26f) continue;  // beyond 75 degrees incidence
            for (int k = 0; k < 3; ++k) s.range.xyz[3 * i + static_cast<std::size_t>(k)] = range.point[i][k];
            s.range.valid[i] = 1;
        }
        const Raster colour = rasterise(V, N, state->mesh.F, f, kColourWidth, kColourHeight);
        s.colour.width = kColourWidth;
        s.colour.height = kColourHeight;
        s.colour.rgb.assign(static_cast<std::size_t>(kColourWidth) * kColourHeight * 3, 0);
        const Eigen::Vector3d skin(0.85, 0.62, 0.50);
        for (std::size_t i = 0; i < colour.depth.size(); ++i)
            if (colour.depth[i] != 0.0f)
                put_rgb(s.colour, i, lamp_light(request.lamp_levels, colour.point[i].cast<double>(), colour.normal[i].cast<double>()), skin);
        return s;
    };
}

namespace {

// The device's configuration and lamp levels as the simulated scanner's options.
sim::ScannerOptions scanner_options(const FrameRequest& request) {
    sim::ScannerOptions options;
    options.lens = static_cast<sim::Lens>(static_cast<int>(request.config.lens));
    options.mode = request.config.mode == ScanMode::kFine ? sim::ScanMode::kFine : sim::ScanMode::kFast;
    options.distance_mm = request.config.focus_distance_mm;
    // Lamp output scales the configured lamps, so a dead lamp leaves its side of the face dark.
    for (std::size_t i = 0; i < options.lamps.size(); ++i)
        options.lamps[i].level = i < request.lamp_levels.size() ? request.lamp_levels[i] : options.lamps[i].level;
    return options;
}

ScanImages images_of(const sim::PersonScan& scan) {
    ScanImages s;
    s.range = scan.scan.scan.range;
    s.colour = scan.scan.scan.colour;
    return s;
}

}  // namespace

FrameSource make_sim_scanner_source(std::uint64_t seed) {
    struct State {
        std::once_flag once;
        std::optional<sim::Person> person;
        std::optional<sim::AlbedoTexture> albedo;
    };
    auto state = std::make_shared<State>();
    return [state, seed](const FrameRequest& request) {
        const auto& model = processing::default_face_model();
        std::call_once(state->once, [&] {
            state->person = sim::make_person(model, seed);
            state->albedo = sim::paint_albedo(model, *state->person);
        });
        sim::ScannerOptions options = scanner_options(request);
        options.seed = seed * 7919u + request.scan_id;
        return images_of(sim::scan_person(model, *state->person, *state->albedo, Pose::kNeutral,
                                          static_cast<int>(request.scan_id), options));
    };
}

FrameSource make_sim_subject_source(std::shared_ptr<sim::SimulatedSubject> subject) {
    if (!subject) throw_error(ErrorCode::kInvalidArgument, "simulated subject source: no subject");
    return [subject](const FrameRequest& request) { return images_of(subject->scan(scanner_options(request))); };
}

FrameSource make_sim_subject_camera_source(std::shared_ptr<sim::SimulatedSubject> subject) {
    if (!subject) throw_error(ErrorCode::kInvalidArgument, "simulated subject camera: no subject");
    return [subject](const FrameRequest& request) { return images_of(subject->photograph(scanner_options(request))); };
}

}  // namespace facestation::drivers
