// resample_regular(): grid of rays along -z through an Embree BVH (SurfaceQuery), then two triangles
// per grid cell whose corners all hit and whose depths are close.
#include "facestation/sim/surface_resampling.h"

#include "facestation/core/error.h"
#include "facestation/processing/surface_query.h"

namespace facestation::sim {

ResampledSurface resample_regular(const Positions& V, const Triangles& F, const ResamplingOptions& options) {
    if (!(options.spacing_mm > 0.0)) throw_error(ErrorCode::kInvalidArgument, "resampling: spacing must be positive");
    const processing::SurfaceQuery query(V, F);
    const Eigen::Vector3d lo = V.colwise().minCoeff(), hi = V.colwise().maxCoeff();
    const double h = options.spacing_mm;
    const int nx = static_cast<int>((hi.x() - lo.x()) / h) + 1;
    const int ny = static_cast<int>((hi.y() - lo.y()) / h) + 1;
    const double z_start = hi.z() + 10.0, depth = hi.z() - lo.z() + 20.0;
    std::vector<int> id(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny), -1);
    std::vector<double> xyz, bary;
    ResampledSurface out;
    for (int j = 0; j < ny; ++j) {
        for (int i = 0; i < nx; ++i) {
            const Eigen::Vector3d origin(lo.x() + i * h, hi.y() - j * h, z_start);
            const auto hit = query.first_hit(origin, Eigen::Vector3d(0, 0, -1), 0.0, depth);
            if (!hit || hit->normal.z() <= 0.0) continue;  // back faces are not seen from the front
            id[static_cast<std::size_t>(j) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(i)] = static_cast<int>(xyz.size() / 3);
            xyz.insert(xyz.end(), {hit->point.x(), hit->point.y(), hit->point.z()});
            const double u = hit->barycentric.x(), v = hit->barycentric.y();
            bary.insert(bary.end(), {1.0 - u - v, u, v});
            out.source_triangle.push_back(hit->triangle);
        }
    }
    out.mesh.V = Eigen::Map<Positions>(xyz.data(), static_cast<Eigen::Index>(xyz.size() / 3), 3);
    out.barycentric = Eigen::Map<Positions>(bary.data(), static_cast<Eigen::Index>(bary.size() / 3), 3);
    std::vector<int> tris;
    auto at = [&](int i, int j) { return id[static_cast<std::size_t>(j) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(i)]; };
    auto close = [&](int a, int b, int c) {
        const double za = out.mesh.V(a, 2), zb = out.mesh.V(b, 2), zc = out.mesh.V(c, 2);
        return std::max({za, zb, zc}) - std::min({za, zb, zc}) <= options.max_depth_step_mm;
    };
    for (int j = 0; j + 1 < ny; ++j)
        for (int i = 0; i + 1 < nx; ++i) {
            // Row j is above row j+1 (y decreases with j), so (i,j) (i,j+1) (i+1,j) is counter-clockwise from +z.
            const int a = at(i, j), b = at(i + 1, j), c = at(i, j + 1), d = at(i + 1, j + 1);
            if (a >= 0 && c >= 0 && b >= 0 && close(a, c, b)) tris.insert(tris.end(), {a, c, b});
            if (b >= 0 && c >= 0 && d >= 0 && close(b, c, d)) tris.insert(tris.end(), {b, c, d});
        }
    out.mesh.F = Eigen::Map<Triangles>(tris.data(), static_cast<Eigen::Index>(tris.size() / 3), 3);
    return out;
}

ResampledSurface resample_in_texture_space(const Positions& V, const Triangles& F, const TexCoords& UV,
                                           const Triangles& FUV, int grid_cells_per_unit) {
    if (grid_cells_per_unit < 2) throw_error(ErrorCode::kInvalidArgument, "resampling: grid must have at least 2 cells");
    // The texture triangles as a flat mesh at z = 0: a ray along -z through (u, v) finds the triangle
    // that contains the grid point and its barycentric coordinates, in one BVH query.
    Positions flat(F.rows() * 3, 3);
    Triangles flat_f(F.rows(), 3);
    for (Eigen::Index f = 0; f < F.rows(); ++f)
        for (int k = 0; k < 3; ++k) {
            flat.row(3 * f + k) << UV(FUV(f, k), 0), UV(FUV(f, k), 1), 0.0;
            flat_f(f, k) = static_cast<int>(3 * f + k);
        }
    const processing::SurfaceQuery query(flat, flat_f);
    const int n = grid_cells_per_unit;
    std::vector<int> id(static_cast<std::size_t>(n + 1) * static_cast<std::size_t>(n + 1), -1);
    std::vector<double> xyz, bary;
    ResampledSurface out;
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) {
            const Eigen::Vector3d origin(static_cast<double>(i) / n, static_cast<double>(j) / n, 1.0);
            const auto hit = query.first_hit(origin, Eigen::Vector3d(0, 0, -1), 0.0, 2.0);
            if (!hit) continue;
            const int f = hit->triangle;
            const double u = hit->barycentric.x(), v = hit->barycentric.y();
            const Eigen::RowVector3d p = (1.0 - u - v) * V.row(F(f, 0)) + u * V.row(F(f, 1)) + v * V.row(F(f, 2));
            id[static_cast<std::size_t>(j) * static_cast<std::size_t>(n + 1) + static_cast<std::size_t>(i)] = static_cast<int>(xyz.size() / 3);
            xyz.insert(xyz.end(), {p.x(), p.y(), p.z()});
            bary.insert(bary.end(), {1.0 - u - v, u, v});
            out.source_triangle.push_back(f);
        }
    out.mesh.V = Eigen::Map<Positions>(xyz.data(), static_cast<Eigen::Index>(xyz.size() / 3), 3);
    out.barycentric = Eigen::Map<Positions>(bary.data(), static_cast<Eigen::Index>(bary.size() / 3), 3);
    auto at = [&](int i, int j) { return id[static_cast<std::size_t>(j) * static_cast<std::size_t>(n + 1) + static_cast<std::size_t>(i)]; };
    std::vector<int> tris;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            // Counter-clockwise in the texture plane: (i,j) (i+1,j) (i,j+1) and (i+1,j) (i+1,j+1) (i,j+1).
            const int a = at(i, j), b = at(i + 1, j), c = at(i, j + 1), d = at(i + 1, j + 1);
            if (a >= 0 && b >= 0 && c >= 0) tris.insert(tris.end(), {a, b, c});
            if (b >= 0 && d >= 0 && c >= 0) tris.insert(tris.end(), {b, d, c});
        }
    out.mesh.F = Eigen::Map<Triangles>(tris.data(), static_cast<Eigen::Index>(tris.size() / 3), 3);
    // The chart may be mirrored relative to the surface: orient the grid like the source triangles.
    const Positions source_normals = face_normals(V, F), grid_normals = face_normals(out.mesh.V, out.mesh.F);
    double agreement = 0.0;
    for (Eigen::Index t = 0; t < out.mesh.F.rows(); ++t) {
        const int src = out.source_triangle[static_cast<std::size_t>(out.mesh.F(t, 0))];
        agreement += grid_normals.row(t).dot(source_normals.row(src));
    }
    if (agreement < 0.0) out.mesh.F.col(1).swap(out.mesh.F.col(2));
    return out;
}

}  // namespace facestation::sim
