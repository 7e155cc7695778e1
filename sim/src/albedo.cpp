// paint_albedo(): rasterises the model's face and head triangles into UV space and paints each texel
// from its rest position: skin tone with low-frequency blotches and pore noise, cheek redness, moles,
// eyebrows along the brow landmarks, lips inside the Multi-PIE outer lip contour, and hair above a
// per-person hairline and on the back of the head.
#include "facestation/sim/albedo.h"

#include <algorithm>
#include <cmath>

#include "facestation/core/error.h"
#include "facestation/processing/base_face.h"
#include "facestation/sim/ict_landmarks.h"
#include "facestation/sim/random.h"

namespace facestation::sim {

namespace {

double smoothstep(double e0, double e1, double x) {
    const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
    return t * t * (3.0 - 2.0 * t);
}

double lattice(std::int64_t x, std::int64_t y, std::int64_t z, std::uint64_t seed) {
    std::uint64_t h = derive_seed(seed, static_cast<std::uint64_t>(x) * 73856093ull ^ static_cast<std::uint64_t>(y) * 19349663ull ^
                                            static_cast<std::uint64_t>(z) * 83492791ull);
    return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0);
}

// Value noise in [0, 1] with cells of `cell` mm (trilinear, smoothstep-weighted).
double value_noise(const Eigen::Vector3d& p, double cell, std::uint64_t seed) {
    const Eigen::Vector3d q = p / cell;
    const double fx = std::floor(q.x()), fy = std::floor(q.y()), fz = std::floor(q.z());
    const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy), iz = static_cast<std::int64_t>(fz);
    const double tx = smoothstep(0, 1, q.x() - fx), ty = smoothstep(0, 1, q.y() - fy), tz = smoothstep(0, 1, q.z() - fz);
    double acc = 0.0;
    for (int c = 0; c < 8; ++c) {
        const int dx = c & 1, dy = (c >> 1) & 1, dz = (c >> 2) & 1;
        const double w = (dx ? tx : 1 - tx) * (dy ? ty : 1 - ty) * (dz ? tz : 1 - tz);
        acc += w * lattice(ix + dx, iy + dy, iz + dz, seed);
    }
    return acc;
}

double segment_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b, double& along) {
    const Eigen::Vector3d ab = b - a;
    along = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    return (p - (a + along * ab)).norm();
}

// Signed 2D distance (x, y) to a closed polygon, negative inside.
double polygon_signed_distance(const Eigen::Vector2d& p, const std::vector<Eigen::Vector2d>& poly) {
    double best = 1e300;
    bool inside = false;
    for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
        const Eigen::Vector2d a = poly[j], b = poly[i], ab = b - a;
        const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
        best = std::min(best, (p - (a + t * ab)).norm());
        if ((a.y() > p.y()) != (b.y() > p.y()) && p.x() < a.x() + (p.y() - a.y()) / (b.y() - a.y()) * (b.x() - a.x()))
            inside = !inside;
    }
    return inside ? -best : best;
}

struct Painter {
    const Appearance& a;
    std::vector<Eigen::Vector3d> brow_l, brow_r;  // outer, middle, inner
    std::vector<Eigen::Vector2d> lips;
    Eigen::Vector3d cheek_l, cheek_r;
    double hairline_y, eye_y, temple_z;
    std::vector<std::pair<Eigen::Vector3d, double>> moles;

    Eigen::Vector4d paint(const Eigen::Vector3d& p, int tile) const {
        const std::uint64_t s = a.texture_seed;
        Eigen::Vector3d rgb = a.skin;
        double laser = a.skin_laser;
        // Blotches (15 mm) and pores (0.6 mm): a few per cent of brightness, as on real skin.
        const double blotch = value_noise(p, 15.0, s + 1) - 0.5, pore = value_noise(p, 0.6, s + 2) - 0.5;
        rgb *= 1.0 + 0.12 * blotch + 0.08 * pore;
        laser *= 1.0 + 0.06 * blotch + 0.04 * pore;
        for (const auto& c : {cheek_l, cheek_r}) {
            const double w = std::exp(-(p - c).squaredNorm() / (2.0 * 18.0 * 18.0));
            rgb = rgb.cwiseProduct(Eigen::Vector3d(1.0 + 0.10 * w, 1.0 - 0.06 * w, 1.0 - 0.06 * w));
        }
        for (const auto& [c, r] : moles) {
            const double w = 1.0 - smoothstep(r * 0.6, r, (p - c).norm());
            rgb = (1 - 0.6 * w) * rgb + 0.6 * w * Eigen::Vector3d(0.10, 0.05, 0.03);
        }
        if (tile == 0) {
            const double d = polygon_signed_distance(p.head<2>(), lips);
            const double w = a.lip_strength * (1.0 - smoothstep(-1.0, 1.0, d)) * (p.z() > temple_z ? 1.0 : 0.0);
            rgb = rgb.cwiseProduct(Eigen::Vector3d(1.0 - 0.12 * w, 1.0 - 0.45 * w, 1.0 - 0.40 * w));
            laser *= 1.0 - 0.1 * w;
            for (const auto* brow : {&brow_l, &brow_r}) {
                double best = 1e300, along = 0.0, t = 0.0;
                for (int k = 0; k < 2; ++k) {
                    const double d = segment_distance(p, (*brow)[static_cast<std::size_t>(k)], (*brow)[static_cast<std::size_t>(k) + 1], t);
                    if (d < best) { best = d; along = 0.5 * (k + t); }
                }
                // Thickest between middle and inner end, tapering to the outer end.
                const double half = 0.5 * a.brow_thickness_mm * (0.55 + 0.45 * std::min(1.0, 1.6 * along));
                const double hairs = 0.75 + 0.25 * value_noise(Eigen::Vector3d(p.x() * 0.5, p.y() * 3.0, p.z()), 0.5, s + 3);
                // Dense in the middle of the brow (hair covers the skin), thinning at its edges.
                const double w2 = std::min(1.0, 1.4 * a.brow_density * hairs) * (1.0 - smoothstep(half - 0.8, half + 0.8, best));
                rgb = (1 - w2) * rgb + w2 * a.hair;
                laser = (1 - w2) * laser + w2 * a.hair_laser;
            }
        }
        const double edge = 3.0 * (value_noise(p, 4.0, s + 4) - 0.5);
        double hair = smoothstep(hairline_y - 1.5, hairline_y + 1.5, p.y() + edge);
        if (tile == 1) hair = std::max(hair, smoothstep(-2, 2, (p.y() + edge) - eye_y - 12.0) * smoothstep(-2, 2, temple_z - 15.0 - p.z()));
        rgb = (1 - hair) * rgb + hair * a.hair * (0.8 + 0.4 * value_noise(p, 0.8, s + 5));
        laser = (1 - hair) * laser + hair * a.hair_laser;
        return {rgb.x(), rgb.y(), rgb.z(), laser};
    }
};

}  // namespace

Eigen::Vector4f AlbedoTexture::sample(double u, double v) const {
    const int tile = u < 1.0 ? 0 : 1;
    const int n = size[tile];
    const auto& t = texels[tile];
    const double x = std::clamp((u - tile) * n - 0.5, 0.0, n - 1.0), y = std::clamp((1.0 - v) * n - 0.5, 0.0, n - 1.0);
    const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
    const int x1 = std::min(x0 + 1, n - 1), y1 = std::min(y0 + 1, n - 1);
    const float fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
    auto at = [&](int xx, int yy) { return Eigen::Map<const Eigen::Vector4f>(&t[(static_cast<std::size_t>(yy) * static_cast<std::size_t>(n) + static_cast<std::size_t>(xx)) * 4]); };
    return (1 - fy) * ((1 - fx) * at(x0, y0) + fx * at(x1, y0)) + fy * ((1 - fx) * at(x0, y1) + fx * at(x1, y1));
}

AlbedoTexture paint_albedo(const processing::FaceModel& model, const Person& person, const AlbedoOptions& options) {
    if (options.face_size < 16 || options.face_size > 4096 || options.head_size < 16 || options.head_size > 4096)
        throw_error(ErrorCode::kInvalidArgument, "albedo: tile sizes must be 16..4096 texels");
    const Positions L = true_landmarks(model.neutral);
    const auto& bf = processing::base_face();
    auto lm = [&](const char* name) -> Eigen::Vector3d { return L.row(*bf.index_of(name)).transpose(); };
    Painter painter{person.appearance, {lm("brow_outer_l"), lm("brow_middle_l"), lm("brow_inner_l")},
                    {lm("brow_outer_r"), lm("brow_middle_r"), lm("brow_inner_r")}, {}, lm("cheek_l"), lm("cheek_r"),
                    lm("forehead_centre").y() + person.appearance.hairline_mm,
                    0.5 * (lm("eye_outer_corner_l").y() + lm("eye_outer_corner_r").y()), lm("temple_l").z(), {}};
    for (int k = 48; k < 60; ++k) painter.lips.push_back(model.neutral.row(model.multipie68[static_cast<std::size_t>(k)]).head<2>().transpose());
    Random r(person.appearance.texture_seed);
    for (int m = 0; m < person.appearance.moles; ++m)
        painter.moles.emplace_back(model.neutral.row(r.index(processing::FaceModel::kNarrowFaceVertices.end)).transpose(), r.uniform(0.6, 1.6));

    AlbedoTexture tex;
    tex.size[0] = options.face_size;
    tex.size[1] = options.head_size;
    for (int tile = 0; tile < 2; ++tile) {
        const int n = tex.size[tile];
        tex.texels[tile].assign(static_cast<std::size_t>(n) * static_cast<std::size_t>(n) * 4, 0.0f);
        for (int k = 0; k < n * n; ++k) {  // texels no triangle covers get plain skin (safe for bilinear seams)
            for (int c = 0; c < 3; ++c) tex.texels[tile][static_cast<std::size_t>(k) * 4 + static_cast<std::size_t>(c)] = static_cast<float>(person.appearance.skin(c));
            tex.texels[tile][static_cast<std::size_t>(k) * 4 + 3] = static_cast<float>(person.appearance.skin_laser);
        }
    }
    for (Eigen::Index f = 0; f < model.triangles.rows(); ++f) {
        const int poly = model.triangle_polygon[static_cast<std::size_t>(f)];
        if (poly >= 11144) continue;  // face (0-9229) and head/neck (9230-11143) only
        Eigen::Vector2d uv[3];
        Eigen::Vector3d P[3];
        for (int k = 0; k < 3; ++k) {
            uv[k] = model.uv.row(model.triangle_uv(f, k)).transpose();
            P[k] = model.neutral.row(model.triangles(f, k)).transpose();
        }
        const int tile = (uv[0].x() + uv[1].x() + uv[2].x()) / 3.0 < 1.0 ? 0 : 1;
        const int n = tex.size[tile];
        Eigen::Vector2d px[3];
        for (int k = 0; k < 3; ++k) px[k] = Eigen::Vector2d((uv[k].x() - tile) * n, (1.0 - uv[k].y()) * n);
        const double area = (px[1] - px[0]).x() * (px[2] - px[0]).y() - (px[1] - px[0]).y() * (px[2] - px[0]).x();
        if (std::abs(area) < 1e-12) continue;
        const int x0 = std::max(0, static_cast<int>(std::floor(std::min({px[0].x(), px[1].x(), px[2].x()}))));
        const int x1 = std::min(n - 1, static_cast<int>(std::ceil(std::max({px[0].x(), px[1].x(), px[2].x()}))));
        const int y0 = std::max(0, static_cast<int>(std::floor(std::min({px[0].y(), px[1].y(), px[2].y()}))));
        const int y1 = std::min(n - 1, static_cast<int>(std::ceil(std::max({px[0].y(), px[1].y(), px[2].y()}))));
        for (int y = y0; y <= y1; ++y)
            for (int x = x0; x <= x1; ++x) {
                const Eigen::Vector2d q(x + 0.5, y + 0.5);
                auto edge = [&](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
                    return ((b - a).x() * (q - a).y() - (b - a).y() * (q - a).x()) / area;
                };
                const double w0 = edge(px[1], px[2]), w1 = edge(px[2], px[0]), w2 = edge(px[0], px[1]);
                // A small negative tolerance paints texels just outside each triangle too, so no seam is left bare.
                if (w0 < -0.02 || w1 < -0.02 || w2 < -0.02) continue;
                const Eigen::Vector4d c = painter.paint(w0 * P[0] + w1 * P[1] + w2 * P[2], tile);
                float* t = &tex.texels[tile][(static_cast<std::size_t>(y) * static_cast<std::size_t>(n) + static_cast<std::size_t>(x)) * 4];
                for (int k = 0; k < 4; ++k) t[k] = static_cast<float>(c(k));
            }
    }
    return tex;
}

}  // namespace facestation::sim
