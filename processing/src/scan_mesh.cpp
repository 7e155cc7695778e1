// mesh_from_range_image(): grid triangulation with an adaptive cut, spike removal, largest component,
// crop. Written here rather than through PCL's OrganizedFastMesh because the station needs each
// vertex's pixel (for texture and quality checks) and PCL's surface module drags VTK into the link.
#include "facestation/processing/scan_mesh.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>

#include "facestation/core/error.h"

namespace facestation::processing {

namespace {

Eigen::Vector3d point_at(const RangeImage& r, std::size_t px) {
    return Eigen::Vector3d(r.xyz[3 * px], r.xyz[3 * px + 1], r.xyz[3 * px + 2]);
}

// The angle one pixel subtends, from the data itself: the median of |neighbour step| / depth over
// horizontally adjacent valid samples. Avoids needing the lens: it is the same for any lens and mode.
double pixel_angle(const RangeImage& r) {
    std::vector<double> ratios;
    for (int row = 0; row < r.height; row += 4)
        for (int col = 0; col + 1 < r.width; ++col) {
            const std::size_t a = r.pixel(row, col), b = r.pixel(row, col + 1);
            if (!r.valid[a] || !r.valid[b]) continue;
            const Eigen::Vector3d p = point_at(r, a), q = point_at(r, b);
            if (p.norm() > 0) ratios.push_back((p - q).norm() / p.norm());
        }
    if (ratios.empty()) return 0.0;
    std::nth_element(ratios.begin(), ratios.begin() + static_cast<std::ptrdiff_t>(ratios.size() / 2), ratios.end());
    return ratios[ratios.size() / 2];
}

}  // namespace

Triangles triangulate_range_grid(const RangeImage& range, const std::vector<int>& vertex_of_pixel,
                                 const std::function<double(std::size_t pixel)>& max_edge) {
    auto short_edges = [&](std::size_t p, std::size_t q, std::size_t s) {
        const double limit = max_edge(p);
        const Eigen::Vector3d a = point_at(range, p), b = point_at(range, q), c = point_at(range, s);
        return (a - b).norm() <= limit && (b - c).norm() <= limit && (c - a).norm() <= limit;
    };
    const auto& vid = vertex_of_pixel;
    std::vector<int> tris;
    for (int row = 0; row + 1 < range.height; ++row)
        for (int col = 0; col + 1 < range.width; ++col) {
            const std::size_t p00 = range.pixel(row, col), p01 = range.pixel(row, col + 1), p10 = range.pixel(row + 1, col),
                              p11 = range.pixel(row + 1, col + 1);
            // Row r is above row r+1, so (r,c) (r+1,c) (r,c+1) is counter-clockwise seen from the scanner.
            if (vid[p00] >= 0 && vid[p10] >= 0 && vid[p01] >= 0 && short_edges(p00, p10, p01))
                tris.insert(tris.end(), {vid[p00], vid[p10], vid[p01]});
            if (vid[p01] >= 0 && vid[p10] >= 0 && vid[p11] >= 0 && short_edges(p01, p10, p11))
                tris.insert(tris.end(), {vid[p01], vid[p10], vid[p11]});
        }
    return Eigen::Map<Triangles>(tris.data(), static_cast<Eigen::Index>(tris.size() / 3), 3);
}

ScanMesh mesh_from_range_image(const RangeImage& range, const ColourImage* colour, const ScanMeshOptions& o) {
    const std::size_t npix = static_cast<std::size_t>(range.width) * static_cast<std::size_t>(range.height);
    if (range.width <= 1 || range.height <= 1 || range.xyz.size() != 3 * npix || range.valid.size() != npix)
        throw_error(ErrorCode::kInvalidArgument, "range image: " + std::to_string(range.width) + " x " + std::to_string(range.height) +
                                                     " with " + std::to_string(range.xyz.size() / 3) + " samples is inconsistent");
    if (colour && (colour->width <= 0 || colour->rgb.size() != static_cast<std::size_t>(colour->width) * static_cast<std::size_t>(colour->height) * 3))
        throw_error(ErrorCode::kInvalidArgument, "colour image: size does not match its pixels");
    const double angle = pixel_angle(range);
    if (!(angle > 0.0)) throw_error(ErrorCode::kCorrupt, "range image: no two neighbouring samples are valid");
    auto footprint = [&](std::size_t px) { return angle * point_at(range, px).norm(); };

    // Spikes: a sample far off the (component-wise) median of its valid 4-neighbours, so that one
    // glint does not also condemn the samples beside it (specular skin gives such outliers).
    std::vector<std::uint8_t> valid = range.valid;
    ScanMesh out;
    for (int row = 1; row + 1 < range.height; ++row)
        for (int col = 1; col + 1 < range.width; ++col) {
            const std::size_t px = range.pixel(row, col);
            if (!range.valid[px]) continue;
            std::array<Eigen::Vector3d, 4> nb;
            int n = 0;
            for (const std::size_t q : {range.pixel(row - 1, col), range.pixel(row + 1, col), range.pixel(row, col - 1), range.pixel(row, col + 1)})
                if (range.valid[q]) nb[static_cast<std::size_t>(n++)] = point_at(range, q);
            if (n < 3) continue;
            Eigen::Vector3d median;
            for (int k = 0; k < 3; ++k) {
                std::array<double, 4> c{};
                for (int i = 0; i < n; ++i) c[static_cast<std::size_t>(i)] = nb[static_cast<std::size_t>(i)](k);
                std::sort(c.begin(), c.begin() + n);
                median(k) = n == 3 ? c[1] : 0.5 * (c[1] + c[2]);
            }
            if ((point_at(range, px) - median).norm() > o.spike_factor * footprint(px)) {
                valid[px] = 0;
                ++out.spikes_removed;
            }
        }

    std::vector<int> vid(npix, -1);
    std::vector<std::size_t> pix_of;
    for (std::size_t px = 0; px < npix; ++px)
        if (valid[px]) {
            vid[px] = static_cast<int>(pix_of.size());
            pix_of.push_back(px);
        }
    const Triangles grid = triangulate_range_grid(range, vid, [&](std::size_t px) { return o.max_edge_factor * footprint(px); });
    std::vector<int> tris(grid.data(), grid.data() + grid.size());

    // Largest connected piece (union-find over the triangles).
    std::vector<int> parent(pix_of.size());
    std::iota(parent.begin(), parent.end(), 0);
    auto find = [&parent](int x) {
        while (parent[static_cast<std::size_t>(x)] != x) x = parent[static_cast<std::size_t>(x)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(x)])];
        return x;
    };
    for (std::size_t t = 0; t < tris.size(); t += 3)
        for (int k = 1; k < 3; ++k) {
            const int a = find(tris[t]), b = find(tris[t + static_cast<std::size_t>(k)]);
            if (a != b) parent[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
        }
    std::vector<int> size(pix_of.size(), 0);
    std::vector<char> used(pix_of.size(), 0);
    for (const int v : tris) used[static_cast<std::size_t>(v)] = 1;
    for (std::size_t v = 0; v < pix_of.size(); ++v)
        if (used[v]) ++size[static_cast<std::size_t>(find(static_cast<int>(v)))];
    const auto biggest = std::max_element(size.begin(), size.end());
    if (biggest == size.end() || *biggest < o.min_component_vertices)
        throw_error(ErrorCode::kCorrupt, "range image: no connected surface of at least " + std::to_string(o.min_component_vertices) +
                                             " samples (is anyone in front of the scanner?)");
    const int root = static_cast<int>(biggest - size.begin());
    out.vertices_before_crop = *biggest;

    // Crop around the nose tip: the piece's point nearest the scanner.
    Eigen::Vector3d tip = Eigen::Vector3d::Zero();
    double nearest = std::numeric_limits<double>::infinity();
    for (std::size_t v = 0; v < pix_of.size(); ++v)
        if (used[v] && find(static_cast<int>(v)) == root) {
            const double d = point_at(range, pix_of[v]).norm();
            if (d < nearest) {
                nearest = d;
                tip = point_at(range, pix_of[v]);
            }
        }
    std::vector<int> new_id(pix_of.size(), -1);
    int count = 0;
    for (std::size_t v = 0; v < pix_of.size(); ++v)
        if (used[v] && find(static_cast<int>(v)) == root &&
            (o.crop_radius_mm <= 0.0 || (point_at(range, pix_of[v]) - tip).norm() <= o.crop_radius_mm))
            new_id[v] = count++;

    Mesh& m = out.mesh;
    m.V.resize(count, 3);
    m.uv.resize(count, 2);
    if (colour) m.colours.resize(count, 3);
    out.pixel.resize(static_cast<std::size_t>(count));
    for (std::size_t v = 0; v < pix_of.size(); ++v) {
        const int i = new_id[v];
        if (i < 0) continue;
        const std::size_t px = pix_of[v];
        const int row = static_cast<int>(px / static_cast<std::size_t>(range.width)), col = static_cast<int>(px % static_cast<std::size_t>(range.width));
        m.V.row(i) = point_at(range, px).transpose();
        m.uv.row(i) << (col + 0.5) / range.width, 1.0 - (row + 0.5) / range.height;
        if (colour) {
            // The colour pixel under the range pixel's centre (the colour grid may be finer, e.g. FAST).
            const int cy = std::min(colour->height - 1, (2 * row + 1) * colour->height / (2 * range.height));
            const int cx = std::min(colour->width - 1, (2 * col + 1) * colour->width / (2 * range.width));
            for (int k = 0; k < 3; ++k)
                m.colours(i, k) = colour->rgb[(static_cast<std::size_t>(cy) * static_cast<std::size_t>(colour->width) + static_cast<std::size_t>(cx)) * 3 + static_cast<std::size_t>(k)];
        }
        out.pixel[static_cast<std::size_t>(i)] = static_cast<int>(px);
    }
    std::vector<int> kept;
    for (std::size_t t = 0; t < tris.size(); t += 3) {
        const int a = new_id[static_cast<std::size_t>(tris[t])], b = new_id[static_cast<std::size_t>(tris[t + 1])],
                  c = new_id[static_cast<std::size_t>(tris[t + 2])];
        if (a >= 0 && b >= 0 && c >= 0) kept.insert(kept.end(), {a, b, c});
    }
    m.F = Eigen::Map<Triangles>(kept.data(), static_cast<Eigen::Index>(kept.size() / 3), 3);
    return out;
}

}  // namespace facestation::processing
