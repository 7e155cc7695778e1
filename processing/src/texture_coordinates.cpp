// Texture coordinates by projection through the scan's camera, and from the raw scan's registered uv
// (texture_coordinates.h).
#include "facestation/processing/texture_coordinates.h"

#include <cmath>
#include <optional>
#include <string>

#include "facestation/core/error.h"
#include "facestation/processing/surface_query.h"

namespace facestation::processing {

namespace {

[[noreturn]] void invalid(const std::string& message) { throw_error(ErrorCode::kInvalidArgument, message); }

// Least squares y = a + b x over the pairs; false when x does not vary.
bool fit_line(double n, double sx, double sy, double sxx, double sxy, double& a, double& b) {
    const double det = n * sxx - sx * sx;
    if (!(std::abs(det) > 1e-12 * n * n)) return false;
    b = (n * sxy - sx * sy) / det;
    a = (sy - b * sx) / n;
    return true;
}

// The uv of the closest point on `raw` to p, interpolated in its raw triangle; nullopt when none is found.
std::optional<Eigen::RowVector2d> closest_uv(const SurfaceQuery& query, const Mesh& raw, const Eigen::Vector3d& p) {
    const auto hit = query.closest_point(p);
    if (!hit) return std::nullopt;
    const auto t = raw.F.row(hit->triangle);
    const double b1 = hit->barycentric.x(), b2 = hit->barycentric.y(), b0 = 1.0 - b1 - b2;
    return Eigen::RowVector2d(b0 * raw.uv.row(t(0)) + b1 * raw.uv.row(t(1)) + b2 * raw.uv.row(t(2)));
}

}  // namespace

Eigen::Vector2d ScanCamera::project(const Eigen::Vector3d& p) const {
    const double iz = 1.0 / -p.z();
    return {u0 + fu * p.x() * iz, v0 + fv * p.y() * iz};
}

ScanCamera scan_camera(const RangeImage& range) {
    // Sums for u = u0 + fu a (a = x / -z) over the columns and v = v0 + fv b (b = y / -z) over the rows.
    double n = 0, sa = 0, su = 0, saa = 0, sau = 0, sb = 0, sv = 0, sbb = 0, sbv = 0;
    for (int row = 0; row < range.height; ++row)
        for (int col = 0; col < range.width; ++col) {
            const std::size_t px = range.pixel(row, col);
            if (!range.valid[px]) continue;
            const double x = range.xyz[3 * px], y = range.xyz[3 * px + 1], z = range.xyz[3 * px + 2];
            if (!(z < 0.0)) continue;
            const double a = x / -z, b = y / -z;
            const double u = (col + 0.5) / range.width, v = 1.0 - (row + 0.5) / range.height;
            n += 1;
            sa += a, su += u, saa += a * a, sau += a * u;
            sb += b, sv += v, sbb += b * b, sbv += b * v;
        }
    if (n < 6) invalid("scan camera: the range image has " + std::to_string(static_cast<long long>(n)) +
                       " valid pixels in front of the camera, at least 6 are needed");
    ScanCamera c;
    if (!fit_line(n, sa, su, saa, sau, c.u0, c.fu) || !fit_line(n, sb, sv, sbb, sbv, c.v0, c.fv))
        invalid("scan camera: the valid pixels span no width or no height");
    return c;
}

TexCoords texture_coordinates(const ScanCamera& camera, const RangeImage& range, const Mesh& raw, const Positions& V,
                              const ProjectionOptions& options) {
    if (raw.uv.rows() != raw.V.rows() || raw.V.rows() == 0)
        invalid("texture coordinates need a raw mesh with one uv per vertex");
    if (!(options.occlusion_mm > 0.0)) invalid("texture coordinates: occlusion_mm must be positive");
    std::optional<SurfaceQuery> query;  // built for the first hidden vertex only
    TexCoords uv(V.rows(), 2);
    for (Eigen::Index i = 0; i < V.rows(); ++i) {
        const Eigen::Vector3d p = V.row(i).transpose();
        if (!(p.z() < 0.0)) invalid("texture coordinates: vertex " + std::to_string(i) + " lies behind the camera");
        const Eigen::Vector2d t = camera.project(p);
        uv.row(i) = t.transpose();
        // The range pixel under the vertex: a measured point well in front of it hides it.
        const long col = std::lround(t.x() * range.width - 0.5), row = std::lround((1.0 - t.y()) * range.height - 0.5);
        if (col < 0 || row < 0 || col >= range.width || row >= range.height) continue;
        const std::size_t px = range.pixel(static_cast<int>(row), static_cast<int>(col));
        if (!range.valid[px] || -range.xyz[3 * px + 2] >= -p.z() - options.occlusion_mm) continue;
        if (!query) query.emplace(raw.V, raw.F);
        if (const auto hidden = closest_uv(*query, raw, p)) uv.row(i) = *hidden;
    }
    return uv;
}

TexCoords texture_coordinates(const Mesh& raw, const Positions& V) {
    if (raw.uv.rows() != raw.V.rows() || raw.V.rows() == 0)
        invalid("texture coordinates need a raw mesh with one uv per vertex");
    const SurfaceQuery query(raw.V, raw.F);
    TexCoords uv(V.rows(), 2);
    for (Eigen::Index i = 0; i < V.rows(); ++i) {
        const auto t = closest_uv(query, raw, V.row(i).transpose());
        if (!t) invalid("texture coordinates: no closest point on the raw mesh");
        uv.row(i) = *t;
    }
    return uv;
}

}  // namespace facestation::processing
