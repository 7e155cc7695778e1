// Photometric refinement by dense optical flow in the neutral's image chart (see photometric_refinement.h).
// Hand-written here: the two small rasterisers (a triangle lookup per pixel cell of the raw grid mesh, and
// the z-buffered corresponded mesh in the neutral's image) that define the resampling map; OpenCV does the
// image work (normalisation, remap, DIS flow).
#include "facestation/processing/photometric_refinement.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "facestation/core/error.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/surface_query.h"

namespace facestation::processing {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

void require(bool ok, const std::string& what) {
    if (!ok) throw_error(ErrorCode::kInvalidArgument, "photometric refinement: " + what);
}

// A raw scan in its colour image: each vertex's pixel position, and per pixel cell the triangles whose
// bounding box touches it (the raw mesh is the range grid's triangulation, so one or two per cell).
struct ImageMesh {
    const Mesh& mesh;
    int width, height;
    std::vector<Eigen::Vector2d> px;   // per raw vertex
    std::vector<int> cell_start, cell_tris;

    ImageMesh(const Mesh& m, const ColourImage& c, const Misregistration* mis) : mesh(m), width(c.width), height(c.height) {
        px.resize(static_cast<std::size_t>(m.V.rows()));
        for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
            px[static_cast<std::size_t>(i)] = {m.uv(i, 0) * width - 0.5, (1.0 - m.uv(i, 1)) * height - 0.5};
            if (mis && mis->used) px[static_cast<std::size_t>(i)] += mis->offset_px[static_cast<std::size_t>(i)];
        }
        std::vector<int> count(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) + 1, 0);
        const auto cells = [&](Eigen::Index f, const auto& visit) {
            Eigen::Vector2d lo = px[static_cast<std::size_t>(m.F(f, 0))], hi = lo;
            for (int k = 1; k < 3; ++k) {
                lo = lo.cwiseMin(px[static_cast<std::size_t>(m.F(f, k))]);
                hi = hi.cwiseMax(px[static_cast<std::size_t>(m.F(f, k))]);
            }
            const int x0 = std::max(0, static_cast<int>(std::floor(lo.x()))), x1 = std::min(width - 1, static_cast<int>(std::floor(hi.x())));
            const int y0 = std::max(0, static_cast<int>(std::floor(lo.y()))), y1 = std::min(height - 1, static_cast<int>(std::floor(hi.y())));
            for (int y = y0; y <= y1; ++y)
                for (int x = x0; x <= x1; ++x) visit(static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x));
        };
        for (Eigen::Index f = 0; f < m.F.rows(); ++f) cells(f, [&](std::size_t c) { ++count[c + 1]; });
        for (std::size_t c = 1; c < count.size(); ++c) count[c] += count[c - 1];
        cell_start = count;
        cell_tris.resize(static_cast<std::size_t>(count.back()));
        for (Eigen::Index f = 0; f < m.F.rows(); ++f) cells(f, [&](std::size_t c) { cell_tris[static_cast<std::size_t>(count[c]++)] = static_cast<int>(f); });
    }

    Eigen::Vector2d pixel_of(const SurfacePoint& hit) const {
        const double u = hit.barycentric.x(), v = hit.barycentric.y();
        return (1 - u - v) * px[static_cast<std::size_t>(mesh.F(hit.triangle, 0))] + u * px[static_cast<std::size_t>(mesh.F(hit.triangle, 1))] +
               v * px[static_cast<std::size_t>(mesh.F(hit.triangle, 2))];
    }

    // The scan's surface point seen at pixel position q, if a triangle covers it.
    std::optional<Eigen::Vector3d> back_project(const Eigen::Vector2d& q) const {
        const int x = static_cast<int>(std::floor(q.x())), y = static_cast<int>(std::floor(q.y()));
        if (x < 0 || y < 0 || x >= width || y >= height) return std::nullopt;
        const std::size_t c = static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x);
        for (int k = cell_start[c]; k < cell_start[c + 1]; ++k) {
            const int f = cell_tris[static_cast<std::size_t>(k)];
            const Eigen::Vector2d a = px[static_cast<std::size_t>(mesh.F(f, 0))], b = px[static_cast<std::size_t>(mesh.F(f, 1))],
                                  d = px[static_cast<std::size_t>(mesh.F(f, 2))];
            Eigen::Matrix2d M;
            M << b - a, d - a;
            if (std::abs(M.determinant()) < 1e-12) continue;
            const Eigen::Vector2d w = M.inverse() * (q - a);
            if (w.x() < -1e-9 || w.y() < -1e-9 || w.x() + w.y() > 1 + 1e-9) continue;
            return ((1 - w.x() - w.y()) * mesh.V.row(mesh.F(f, 0)) + w.x() * mesh.V.row(mesh.F(f, 1)) + w.y() * mesh.V.row(mesh.F(f, 2))).transpose();
        }
        return std::nullopt;
    }
};

// The image the flow runs on, as 8 bits around 128 (DIS takes CV_8UC1). Chromaticity (the red share
// r / (r + g + b), where the simulated blotches are) is blind to shading; grey sees the pores as well.
// Both are normalised to zero local mean and unit local contrast, with a floor on the contrast so that
// sensor noise on flat skin is not amplified into texture.
cv::Mat flow_image(const ColourImage& c, const PhotometricOptions& o) {
    const cv::Mat rgb(c.height, c.width, CV_8UC3, const_cast<std::uint8_t*>(c.rgb.data()));
    cv::Mat f;
    if (o.chromaticity) {
        std::vector<cv::Mat> ch;
        cv::Mat rgbf;
        rgb.convertTo(rgbf, CV_32F);
        cv::split(rgbf, ch);
        cv::Mat sum = ch[0] + ch[1] + ch[2] + 1.0f;
        f = 255.0f * ch[0] / sum;
    } else {
        cv::Mat grey;
        cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
        grey.convertTo(f, CV_32F);
    }
    if (o.prefilter_sigma_px > 0.0) cv::GaussianBlur(f, f, cv::Size(), o.prefilter_sigma_px);
    cv::Mat mean, d, var;
    cv::GaussianBlur(f, mean, cv::Size(), o.normalise_sigma_px);
    d = f - mean;
    cv::GaussianBlur(d.mul(d), var, cv::Size(), o.normalise_sigma_px);
    cv::sqrt(var + static_cast<float>(o.contrast_floor * o.contrast_floor), var);
    cv::Mat n = d / var, out;
    n.convertTo(out, CV_8U, 32.0, 128.0);
    return out;
}

template <typename T>
T bilinear(const cv::Mat& m, const Eigen::Vector2d& p, bool& ok) {
    const int x = static_cast<int>(std::floor(p.x())), y = static_cast<int>(std::floor(p.y()));
    ok = x >= 0 && y >= 0 && x + 1 < m.cols && y + 1 < m.rows;
    if (!ok) return T{};
    const double fx = p.x() - x, fy = p.y() - y;
    return static_cast<T>((1 - fy) * ((1 - fx) * m.at<T>(y, x) + fx * m.at<T>(y, x + 1)) + fy * ((1 - fx) * m.at<T>(y + 1, x) + fx * m.at<T>(y + 1, x + 1)));
}


double srgb_decode(double c) { return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4); }

// Smallest angle (degrees) of a triangle, and its (unnormalised) normal.
double triangle_min_angle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
    const auto angle = [](const Eigen::Vector3d& p, const Eigen::Vector3d& q, const Eigen::Vector3d& r) {
        const Eigen::Vector3d u = q - p, v = r - p;
        return std::atan2(u.cross(v).norm(), u.dot(v));
    };
    return std::min({angle(a, b, c), angle(b, c, a), angle(c, a, b)}) * 180.0 / 3.14159265358979323846;
}

void check_scan(const Mesh* raw, const ColourImage* colour) {
    require(raw && colour, "a scan's raw mesh or colour image is missing");
    require(raw->uv.rows() == raw->V.rows() && raw->V.rows() > 0, "a raw scan has no uv into its colour image");
    require(colour->width > 0 && colour->height > 0 &&
                colour->rgb.size() == static_cast<std::size_t>(colour->width) * static_cast<std::size_t>(colour->height) * 3,
            "a colour image's size does not match its pixels");
}

}  // namespace

Misregistration estimate_misregistration(const Mesh& raw, const ColourImage& colour, const MisregistrationOptions& o) {
    check_scan(&raw, &colour);
    require(o.levels >= 1 && o.levels <= 5 && o.iterations_per_level >= 1 && o.iterations_per_level <= 50 && o.vertex_step >= 1 &&
                o.robust_scale > 0.0 && o.max_shift_px > 0.0,
            "misregistration options out of range (levels 1..5, iterations 1..50, vertex_step >= 1, positive scales)");
    const Eigen::Index nv = raw.V.rows();
    const int W = colour.width, H = colour.height;
    Misregistration m;
    m.offset_px.assign(static_cast<std::size_t>(nv), Eigen::Vector2d::Zero());

    // Luminance in linear light (the shading model is linear in light, not in sRGB levels).
    cv::Mat lum(H, W, CV_32F);
    {
        std::vector<float> lut(256);
        for (int k = 0; k < 256; ++k) lut[static_cast<std::size_t>(k)] = static_cast<float>(srgb_decode(k / 255.0));
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                const std::uint8_t* p = &colour.rgb[(static_cast<std::size_t>(y) * static_cast<std::size_t>(W) + static_cast<std::size_t>(x)) * 3];
                lum.at<float>(y, x) = 0.2126f * lut[p[0]] + 0.7152f * lut[p[1]] + 0.0722f * lut[p[2]];
            }
    }
    // The camera from the raw vertices themselves: pixel = a + b x (X / -Z) per axis (the scanner looks
    // along -z); its Jacobian turns a 3D move into a pixel move.
    std::vector<Eigen::Vector2d> px(static_cast<std::size_t>(nv));
    Eigen::Matrix2d Nx = Eigen::Matrix2d::Zero(), Ny = Eigen::Matrix2d::Zero();
    Eigen::Vector2d bx = Eigen::Vector2d::Zero(), by = Eigen::Vector2d::Zero();
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (Eigen::Index i = 0; i < nv; ++i) {
        const Eigen::Vector2d p{raw.uv(i, 0) * W - 0.5, (1.0 - raw.uv(i, 1)) * H - 0.5};
        px[static_cast<std::size_t>(i)] = p;
        const Eigen::Vector3d X = raw.V.row(i).transpose();
        centroid += X;
        if (X.z() >= -1.0) continue;
        const Eigen::Vector2d ux(1.0, X.x() / -X.z()), uy(1.0, X.y() / -X.z());
        Nx += ux * ux.transpose();
        bx += ux * p.x();
        Ny += uy * uy.transpose();
        by += uy * p.y();
    }
    centroid /= static_cast<double>(nv);
    const Eigen::Vector2d cam_x = Nx.ldlt().solve(bx), cam_y = Ny.ldlt().solve(by);
    const Positions normals = vertex_normals(raw.V, raw.F);
    double facing = 0.0;
    for (Eigen::Index i = 0; i < nv; ++i) facing += normals(i, 2);
    const double orient = facing >= 0.0 ? 1.0 : -1.0;

    struct Sample {
        Eigen::Vector2d p;
        Eigen::Matrix<double, 2, 6> D;  // pixel move per twist (omega, v)
        Eigen::Vector4d basis;          // shading model: 1, n
    };
    std::vector<Sample> samples;
    const auto twist_jacobian = [&](Eigen::Index i) {
        const Eigen::Vector3d X = raw.V.row(i).transpose(), d = X - centroid;
        const double s = (px[static_cast<std::size_t>(i)].y() + 0.5) / H;  // sweep fraction
        const double z = -X.z();
        Eigen::Matrix<double, 2, 3> J;
        J << cam_x(1) / z, 0.0, cam_x(1) * X.x() / (z * z), 0.0, cam_y(1) / z, cam_y(1) * X.y() / (z * z);
        Eigen::Matrix3d dx;  // [d]x: omega x d = -[d]x omega
        dx << 0, -d.z(), d.y(), d.z(), 0, -d.x(), -d.y(), d.x(), 0;
        Eigen::Matrix<double, 3, 6> dX;  // X' = X - s (omega x d + v)
        dX << s * dx, -s * Eigen::Matrix3d::Identity();
        return Eigen::Matrix<double, 2, 6>(J * dX);
    };
    for (Eigen::Index i = 0; i < nv; i += o.vertex_step) {
        const Eigen::Vector3d n = orient * normals.row(i).transpose();
        if (raw.V(i, 2) >= -1.0 || !(n.norm() > 0.5) || n.z() < 0.2) continue;  // grazing: shading and pixel unreliable
        samples.push_back({px[static_cast<std::size_t>(i)], twist_jacobian(i), Eigen::Vector4d(1.0, n.x(), n.y(), n.z())});
    }
    if (samples.size() < 200) return m;

    Eigen::Matrix<double, 6, 1> theta = Eigen::Matrix<double, 6, 1>::Zero();
    Eigen::Vector4d light = Eigen::Vector4d::Zero();
    const auto robust_residual = [&](const cv::Mat& img, const Eigen::Matrix<double, 6, 1>& t, const Eigen::Vector4d& c) {
        double sum = 0.0;
        int count = 0;
        for (const Sample& smp : samples) {
            bool ok = false;
            const float l = bilinear<float>(img, smp.p + smp.D * t, ok);
            if (!ok) continue;
            const double r = (l - c.dot(smp.basis)) / o.robust_scale;
            sum += std::log1p(r * r);
            ++count;
        }
        return count ? sum / count : 0.0;
    };
    cv::Mat finest;
    for (int level = o.levels - 1; level >= 0; --level) {
        const double sigma = std::pow(2.0, level);
        cv::Mat img, gx, gy;
        cv::GaussianBlur(lum, img, cv::Size(), sigma);
        cv::Sobel(img, gx, CV_32F, 1, 0, 3, 1.0 / 8.0);
        cv::Sobel(img, gy, CV_32F, 0, 1, 3, 1.0 / 8.0);
        if (level == 0) finest = img;
        for (int it = 0; it < o.iterations_per_level; ++it) {
            // Weighted least squares in (d theta, light): r = L(p + D theta) + G D d theta - light . basis.
            Eigen::Matrix<double, 10, 10> A = Eigen::Matrix<double, 10, 10>::Zero();
            Eigen::Matrix<double, 10, 1> b = Eigen::Matrix<double, 10, 1>::Zero();
            const bool first = level == o.levels - 1 && it == 0;
            for (const Sample& smp : samples) {
                const Eigen::Vector2d q = smp.p + smp.D * theta;
                bool ok = false, okx = false, oky = false;
                const float l = bilinear<float>(img, q, ok);
                const float dgx = bilinear<float>(gx, q, okx), dgy = bilinear<float>(gy, q, oky);
                if (!ok || !okx || !oky) continue;
                const double r0 = l - light.dot(smp.basis);
                const double w = first ? 1.0 : 1.0 / (1.0 + (r0 / o.robust_scale) * (r0 / o.robust_scale));
                Eigen::Matrix<double, 10, 1> row;
                row.head<6>() = (Eigen::RowVector2d(dgx, dgy) * smp.D).transpose();
                row.tail<4>() = -smp.basis;
                A += w * row * row.transpose();
                b -= w * row * l;
            }
            // A weak prior on the twist: directions the shading does not see stay at zero.
            // The weight 1e-3 of the mean diagonal: on the test person's scans the estimate's error against
            // the truth fell from 0.49 (1e-6) to 0.37 of the naive (zero) one; 1e-2 already held it back.
            for (int k = 0; k < 6; ++k) A(k, k) += 1e-3 * A.trace() / 10.0 + 1e-12;
            if (first) {  // the light alone first: no motion until the shading model fits
                light = A.bottomRightCorner<4, 4>().ldlt().solve(-b.tail<4>());
                continue;
            }
            const Eigen::Matrix<double, 10, 1> x = A.ldlt().solve(b);
            if (!x.allFinite()) return m;
            theta += x.head<6>();
            light = x.tail<4>();
        }
    }
    m.omega = theta.head<3>();
    m.v = theta.tail<3>();
    m.residual_before = robust_residual(finest, Eigen::Matrix<double, 6, 1>::Zero(), light);
    m.residual_after = robust_residual(finest, theta, light);
    double sum = 0.0, largest = 0.0;
    for (Eigen::Index i = 0; i < nv; ++i) {
        if (raw.V(i, 2) >= -1.0) continue;
        const Eigen::Vector2d d = twist_jacobian(i) * theta;
        m.offset_px[static_cast<std::size_t>(i)] = d;
        sum += d.norm();
        largest = std::max(largest, d.norm());
    }
    if (!(largest <= o.max_shift_px) || !(m.residual_after < m.residual_before)) {
        m.offset_px.assign(static_cast<std::size_t>(nv), Eigen::Vector2d::Zero());
        return m;
    }
    m.mean_px = sum / static_cast<double>(nv);
    m.max_px = largest;
    m.used = true;
    return m;
}

namespace {

// A scan's colour-to-range misregistration: the one given, else estimated (when the options ask for it,
// into `estimated`), else none.
const Misregistration* misregistration_of(const FlowScan& scan, const PhotometricOptions& o, Misregistration& estimated) {
    if (!o.estimate_misregistration) return nullptr;
    if (scan.misregistration) return scan.misregistration;
    estimated = estimate_misregistration(*scan.raw, *scan.colour, o.misregistration);
    return &estimated;
}

// The neutral's image chart: each corresponded neutral vertex's pixel (fixed), the z-buffered
// rasterisation of the corresponded mesh (per pixel the front-most triangle and its barycentrics), the
// face's bounding box and which vertices the chart observes.
struct Chart {
    int W = 0, H = 0;
    std::vector<Eigen::Vector2d> pn;  // per neutral vertex, its pixel
    std::vector<char> n_ok;           // the vertex found the neutral scan
    cv::Mat tri, depth, bary;         // per pixel: triangle (-1: none), its depth, barycentrics
    cv::Rect roi;                     // the face pixels' bounding box with the margin
    std::vector<char> visible;        // the vertex is the front surface at its own pixel
};

Chart make_chart(const Positions& neutral_V, const Triangles& F, const SurfaceQuery& nsurf, const ImageMesh& nimg, int W, int H,
                 const PhotometricOptions& o) {
    const Eigen::Index n = neutral_V.rows();
    Chart c;
    c.W = W;
    c.H = H;
    // Each corresponded neutral vertex's pixel (fixed: the chart).
    c.pn.resize(static_cast<std::size_t>(n));
    c.n_ok.assign(static_cast<std::size_t>(n), 0);
    for (Eigen::Index i = 0; i < n; ++i) {
        const auto hit = nsurf.closest_point(neutral_V.row(i).transpose(), o.max_surface_distance_mm);
        if (!hit) continue;
        c.pn[static_cast<std::size_t>(i)] = nimg.pixel_of(*hit);
        c.n_ok[static_cast<std::size_t>(i)] = 1;
    }
    // The chart's rasterisation: per neutral pixel, the front-most corresponded triangle and barycentrics
    // (depth: the scanner looks along -z, so larger z is nearer).
    c.tri = cv::Mat(H, W, CV_32S, cv::Scalar(-1));
    c.depth = cv::Mat(H, W, CV_64F, cv::Scalar(-1e30));
    c.bary = cv::Mat(H, W, CV_64FC2);
    const auto& pn = c.pn;
    const auto& n_ok = c.n_ok;
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
        const int a = F(f, 0), b = F(f, 1), d = F(f, 2);
        if (!n_ok[static_cast<std::size_t>(a)] || !n_ok[static_cast<std::size_t>(b)] || !n_ok[static_cast<std::size_t>(d)]) continue;
        const Eigen::Vector2d pa = pn[static_cast<std::size_t>(a)], pb = pn[static_cast<std::size_t>(b)], pc = pn[static_cast<std::size_t>(d)];
        Eigen::Matrix2d M;
        M << pb - pa, pc - pa;
        if (std::abs(M.determinant()) < 1e-9) continue;
        const Eigen::Matrix2d Mi = M.inverse();
        const int x0 = std::max(0, static_cast<int>(std::ceil(std::min({pa.x(), pb.x(), pc.x()})))),
                  x1 = std::min(W - 1, static_cast<int>(std::floor(std::max({pa.x(), pb.x(), pc.x()}))));
        const int y0 = std::max(0, static_cast<int>(std::ceil(std::min({pa.y(), pb.y(), pc.y()})))),
                  y1 = std::min(H - 1, static_cast<int>(std::floor(std::max({pa.y(), pb.y(), pc.y()}))));
        for (int y = y0; y <= y1; ++y)
            for (int x = x0; x <= x1; ++x) {
                const Eigen::Vector2d w = Mi * (Eigen::Vector2d(x, y) - pa);
                if (w.x() < -1e-9 || w.y() < -1e-9 || w.x() + w.y() > 1 + 1e-9) continue;
                const double z = (1 - w.x() - w.y()) * neutral_V(a, 2) + w.x() * neutral_V(b, 2) + w.y() * neutral_V(d, 2);
                if (z <= c.depth.at<double>(y, x)) continue;
                c.depth.at<double>(y, x) = z;
                c.tri.at<int>(y, x) = static_cast<int>(f);
                c.bary.at<cv::Vec2d>(y, x) = {w.x(), w.y()};
            }
    }
    // The chart's face pixels' bounding box, with a margin for the patches and the largest flow.
    c.roi = cv::Rect(0, 0, W, H);
    {
        std::vector<cv::Point> on;
        cv::findNonZero(c.tri >= 0, on);
        if (!on.empty()) {
            const int margin = o.roi_margin_px;
            const cv::Rect box = cv::boundingRect(on);
            c.roi = cv::Rect(box.x - margin, box.y - margin, box.width + 2 * margin, box.height + 2 * margin) & cv::Rect(0, 0, W, H);
        }
    }
    // A neutral vertex is observed if it is the front surface at its own pixel (within 1 mm of the z-buffer).
    c.visible.assign(static_cast<std::size_t>(n), 0);
    for (Eigen::Index i = 0; i < n; ++i) {
        if (!n_ok[static_cast<std::size_t>(i)]) continue;
        const Eigen::Vector2d p = pn[static_cast<std::size_t>(i)];
        const int x = static_cast<int>(std::lround(p.x())), y = static_cast<int>(std::lround(p.y()));
        if (x < 0 || y < 0 || x >= W || y >= H || c.tri.at<int>(y, x) < 0) continue;
        c.visible[static_cast<std::size_t>(i)] = std::abs(c.depth.at<double>(y, x) - neutral_V(i, 2)) < 1.0;
    }
    return c;
}

// Undirected edges for the smoothing: per vertex, its neighbours.
std::vector<std::vector<int>> vertex_neighbours(const Triangles& F, Eigen::Index n) {
    std::vector<std::vector<int>> adjacency(static_cast<std::size_t>(n));
    const auto E = unique_edges(F);
    for (Eigen::Index e = 0; e < E.rows(); ++e) {
        adjacency[static_cast<std::size_t>(E(e, 0))].push_back(E(e, 1));
        adjacency[static_cast<std::size_t>(E(e, 1))].push_back(E(e, 0));
    }
    return adjacency;
}

// The fold guard: a triangle folds when it turns over against the input mesh or its smallest angle
// falls below min(min_angle_deg, min_angle_fraction x the input's).
class FoldGuard {
public:
    FoldGuard(const Positions& input, const Triangles& F, const PhotometricOptions& o) : F_(F) {
        // The reference: each triangle's normal and smallest angle in the input.
        input_normal_.resize(static_cast<std::size_t>(F.rows()));
        angle_floor_.resize(static_cast<std::size_t>(F.rows()));
        vertex_triangles_.resize(static_cast<std::size_t>(input.rows()));
        for (Eigen::Index f = 0; f < F.rows(); ++f) {
            const Eigen::Vector3d a = input.row(F(f, 0)), b = input.row(F(f, 1)), c = input.row(F(f, 2));
            input_normal_[static_cast<std::size_t>(f)] = (b - a).cross(c - a);
            angle_floor_[static_cast<std::size_t>(f)] = std::min(o.min_angle_deg, o.min_angle_fraction * triangle_min_angle(a, b, c));
            for (int k = 0; k < 3; ++k) vertex_triangles_[static_cast<std::size_t>(F(f, k))].push_back(static_cast<int>(f));
        }
    }

    // Undoes this pass's moves (V against `before`) at the triangles that would fold, until none does
    // (the previous positions satisfy the bound, so this ends). Returns the vertex moves undone.
    int undo_folds(Positions& V, const Positions& before) const {
        int reverted = 0;
        std::vector<int> check;
        for (Eigen::Index f = 0; f < F_.rows(); ++f) check.push_back(static_cast<int>(f));
        while (!check.empty()) {
            std::vector<int> undone;
            for (int f : check) {
                if (!folds(V, f)) continue;
                for (int c = 0; c < 3; ++c) {
                    const int v = F_(f, c);
                    if (V.row(v) == before.row(v)) continue;
                    V.row(v) = before.row(v);
                    undone.push_back(v);
                    ++reverted;
                }
            }
            check.clear();
            for (int v : undone)
                for (int f : vertex_triangles_[static_cast<std::size_t>(v)]) check.push_back(f);
            std::sort(check.begin(), check.end());
            check.erase(std::unique(check.begin(), check.end()), check.end());
        }
        return reverted;
    }

private:
    bool folds(const Positions& P, Eigen::Index f) const {
        const Eigen::Vector3d a = P.row(F_(f, 0)), b = P.row(F_(f, 1)), c = P.row(F_(f, 2));
        const Eigen::Vector3d& n0 = input_normal_[static_cast<std::size_t>(f)];
        if (n0.squaredNorm() < 1e-18) return false;  // degenerate already in the input: nothing to keep
        return (b - a).cross(c - a).dot(n0) <= 0.0 || triangle_min_angle(a, b, c) < angle_floor_[static_cast<std::size_t>(f)];
    }

    const Triangles& F_;
    std::vector<Eigen::Vector3d> input_normal_;
    std::vector<double> angle_floor_;
    std::vector<std::vector<int>> vertex_triangles_;
};

// The resampling map neutral pixel -> expression pixel, through the corresponded meshes, and the mask
// of the chart pixels it covers.
void resampling_map(const Chart& chart, const Triangles& F, const std::vector<char>& usable, const std::vector<Eigen::Vector2d>& pe,
                    cv::Mat& map, cv::Mat& mask) {
    map = cv::Mat(chart.H, chart.W, CV_32FC2, cv::Scalar(-1.0f, -1.0f));
    mask = cv::Mat(chart.H, chart.W, CV_8U, cv::Scalar(0));
    for (int y = 0; y < chart.H; ++y)
        for (int x = 0; x < chart.W; ++x) {
            const int f = chart.tri.at<int>(y, x);
            if (f < 0) continue;
            const int a = F(f, 0), b = F(f, 1), c = F(f, 2);
            if (!usable[static_cast<std::size_t>(a)] || !usable[static_cast<std::size_t>(b)] || !usable[static_cast<std::size_t>(c)]) continue;
            const cv::Vec2d w = chart.bary.at<cv::Vec2d>(y, x);
            const Eigen::Vector2d q = (1 - w[0] - w[1]) * pe[static_cast<std::size_t>(a)] + w[0] * pe[static_cast<std::size_t>(b)] +
                                      w[1] * pe[static_cast<std::size_t>(c)];
            map.at<cv::Vec2f>(y, x) = {static_cast<float>(q.x()), static_cast<float>(q.y())};
            mask.at<std::uint8_t>(y, x) = 255;
        }
}

// The observed flow per vertex with its forward-backward check (weight 1 where it passed), and the
// figures of the pass.
struct ObservedFlow {
    std::vector<Eigen::Vector2d> obs;
    std::vector<double> weight;
    std::vector<double> flows, inconsistencies;
    int consistent = 0, candidates = 0;
};

ObservedFlow observe_flow(const Chart& chart, const std::vector<char>& usable, const cv::Mat& forward, const cv::Mat& backward,
                          const PhotometricOptions& o) {
    const std::size_t n = chart.pn.size();
    ObservedFlow out;
    out.obs.assign(n, Eigen::Vector2d::Zero());
    out.weight.assign(n, 0.0);
    for (std::size_t k = 0; k < n; ++k) {
        if (!chart.visible[k] || !usable[k]) continue;
        ++out.candidates;
        bool ok1 = false, ok2 = false;
        const cv::Vec2f fw = bilinear<cv::Vec2f>(forward, chart.pn[k], ok1);
        const Eigen::Vector2d f(fw[0], fw[1]);
        const cv::Vec2f bw = bilinear<cv::Vec2f>(backward, chart.pn[k] + f, ok2);
        if (!ok1 || !ok2) continue;
        const double inconsistency = (f + Eigen::Vector2d(bw[0], bw[1])).norm();
        out.inconsistencies.push_back(inconsistency);
        if (inconsistency > o.max_inconsistency_px || f.norm() > o.max_flow_px) continue;
        out.obs[k] = f;
        out.weight[k] = 1.0;
        out.flows.push_back(f.norm());
        ++out.consistent;
    }
    return out;
}

// The colour image is taken at one instant and the range rows over the 2.5 s sweep, so as the head
// drifts each scan's colour is misregistered against its own raw mesh by a smooth, scan-specific
// field (simulated: up to ~4 mm, 10 px, by the last row). The flow cannot tell it from sliding;
// an affine field in the chart, fitted to the flow at the landmark vertices (where the bare
// result is right, within the clicking) or at every consistent vertex, is taken off.
void remove_flow_bias(const Chart& chart, ObservedFlow& flow, const PhotometricOptions& o, PhotometricResult& r) {
    const auto& pn = chart.pn;
    const int W = chart.W, H = chart.H;
    const Eigen::Index n = static_cast<Eigen::Index>(pn.size());
    std::vector<Eigen::Index> at;
    const Eigen::Index upto = o.bias == FlowBias::kAllVertices ? n : std::min<Eigen::Index>(n, BaseFace::kLandmarkCount);
    for (Eigen::Index i = 0; i < upto; ++i)
        if (flow.weight[static_cast<std::size_t>(i)] > 0.0) at.push_back(i);
    r.bias_landmarks = static_cast<int>(at.size());
    if (at.size() < 8) return;
    Eigen::MatrixXd A(static_cast<Eigen::Index>(at.size()), 3), B(static_cast<Eigen::Index>(at.size()), 2);
    for (std::size_t k = 0; k < at.size(); ++k) {
        const auto i = static_cast<std::size_t>(at[k]);
        A.row(static_cast<Eigen::Index>(k)) << pn[i].x() / W, pn[i].y() / H, 1.0;
        B.row(static_cast<Eigen::Index>(k)) = flow.obs[i].transpose();
    }
    const Eigen::MatrixXd X = A.colPivHouseholderQr().solve(B);
    for (Eigen::Index i = 0; i < n; ++i) {
        const auto k = static_cast<std::size_t>(i);
        if (flow.weight[k] > 0.0) flow.obs[k] -= (Eigen::RowVector3d(pn[k].x() / W, pn[k].y() / H, 1.0) * X).transpose();
    }
    r.bias_px = (Eigen::RowVector3d(0.5, 0.5, 1.0) * X).norm();
}

// Screened smoothing (Jacobi), starting from the observations.
std::vector<Eigen::Vector2d> smooth_flow(const ObservedFlow& observed, const std::vector<std::vector<int>>& adjacency, const PhotometricOptions& o) {
    const std::size_t n = observed.obs.size();
    std::vector<Eigen::Vector2d> flow = observed.obs, next(n);
    for (int it = 0; it < o.smoothing_iterations; ++it) {
        for (std::size_t k = 0; k < n; ++k) {
            Eigen::Vector2d sum = observed.weight[k] * observed.obs[k];
            double den = observed.weight[k];
            for (int j : adjacency[k]) {
                sum += o.smoothing * flow[static_cast<std::size_t>(j)];
                den += o.smoothing;
            }
            next[k] = den > 0.0 ? Eigen::Vector2d(sum / den) : flow[k];
        }
        std::swap(flow, next);
    }
    return flow;
}

// Support: whether any observation reached the vertex through the smoothing.
std::vector<double> flow_support(const ObservedFlow& observed, const std::vector<std::vector<int>>& adjacency, const PhotometricOptions& o) {
    const std::size_t n = observed.weight.size();
    std::vector<double> support = observed.weight, snext(n);
    for (int it = 0; it < o.smoothing_iterations; ++it) {
        for (std::size_t i = 0; i < n; ++i) {
            double m = support[i];
            for (int j : adjacency[i]) m = std::max(m, support[static_cast<std::size_t>(j)]);
            snext[i] = m;
        }
        std::swap(support, snext);
    }
    return support;
}

}  // namespace

void validate_photometric_options(const PhotometricOptions& o) {
    require(o.iterations >= 1 && o.iterations <= 10, "iterations must be 1..10");
    require(o.patch_size >= 4 && o.patch_size <= 32, "patch_size must be 4..32 pixels");
    require(o.patch_stride >= 1 && o.patch_stride <= o.patch_size, "patch_stride must be 1..patch_size");
    require(o.finest_scale >= 0 && o.finest_scale <= 4, "finest_scale must be 0..4");
    require(o.min_angle_deg >= 0.0 && o.min_angle_deg <= 30.0, "min_angle_deg must be 0..30");
    require(o.min_angle_fraction >= 0.0 && o.min_angle_fraction <= 1.0, "min_angle_fraction must be 0..1");
    require(o.roi_margin_px >= 0 && o.roi_margin_px <= 640, "roi_margin_px must be 0..640");
    const auto positive = [](double v) { return v > 0.0 && std::isfinite(v); };
    require(positive(o.normalise_sigma_px), "normalise_sigma_px must be positive and finite");
    require(positive(o.max_inconsistency_px), "max_inconsistency_px must be positive and finite");
    require(positive(o.max_flow_px), "max_flow_px must be positive and finite");
    require(o.smoothing >= 0.0 && std::isfinite(o.smoothing), "smoothing must be non-negative and finite");
    require(o.smoothing_iterations >= 0 && o.smoothing_iterations <= 1000, "smoothing_iterations must be 0..1000");
    require(positive(o.max_surface_distance_mm), "max_surface_distance_mm must be positive and finite");
    require(positive(o.max_move_mm), "max_move_mm must be positive and finite");
}

PhotometricResult refine_photometric(const Positions& neutral_V, const Triangles& F, const FlowScan& neutral,
                                     const CorrespondenceResult& bare, const FlowScan& expression, const PhotometricOptions& o) {
    const auto t0 = Clock::now();
    validate_photometric_options(o);
    const Eigen::Index n = neutral_V.rows();
    require(bare.mesh.V.rows() == n && static_cast<Eigen::Index>(bare.fallback.size()) == n,
            "the neutral has " + std::to_string(n) + " vertices and the bare result " + std::to_string(bare.mesh.V.rows()) +
                " (and " + std::to_string(bare.fallback.size()) + " fallback flags); they must match");
    require(F.rows() > 0 && F.maxCoeff() < n, "the triangles index vertices the meshes do not have");
    for (const FlowScan* s : {&neutral, &expression}) {
        check_scan(s->raw, s->colour);
        require(!s->misregistration || s->misregistration->offset_px.size() == static_cast<std::size_t>(s->raw->V.rows()),
                "a scan's misregistration does not match its raw mesh");
    }

    PhotometricResult r;
    // Each scan's colour-to-range misregistration (given, estimated, or none).
    Misregistration nmis, emis;
    const Misregistration* nm = misregistration_of(neutral, o, nmis);
    const Misregistration* em = misregistration_of(expression, o, emis);
    r.misregistration_px[0] = nm && nm->used ? nm->mean_px : 0.0;
    r.misregistration_px[1] = em && em->used ? em->mean_px : 0.0;
    const ImageMesh nimg(*neutral.raw, *neutral.colour, nm), eimg(*expression.raw, *expression.colour, em);
    const SurfaceQuery nsurf(neutral.raw->V, neutral.raw->F), esurf(expression.raw->V, expression.raw->F);
    const cv::Mat ngrey = flow_image(*neutral.colour, o);
    const cv::Mat egrey = flow_image(*expression.colour, o);
    const int W = ngrey.cols, H = ngrey.rows;
    const Chart chart = make_chart(neutral_V, F, nsurf, nimg, W, H, o);
    const auto& pn = chart.pn;
    const std::vector<std::vector<int>> adjacency = vertex_neighbours(F, n);

    r.V = bare.mesh.V;
    const FoldGuard guard(bare.mesh.V, F, o);
    std::vector<char> moved_once(static_cast<std::size_t>(n), 0);
    std::vector<char> usable(static_cast<std::size_t>(n), 0);  // placed on the expression scan by the bare method
    std::vector<Eigen::Vector2d> pe(static_cast<std::size_t>(n));
    const auto locate_expression = [&] {
        for (Eigen::Index i = 0; i < n; ++i) {
            usable[static_cast<std::size_t>(i)] = 0;
            if (bare.fallback[static_cast<std::size_t>(i)]) continue;
            const auto hit = esurf.closest_point(r.V.row(i).transpose(), o.max_surface_distance_mm);
            if (!hit) continue;
            pe[static_cast<std::size_t>(i)] = eimg.pixel_of(*hit);
            usable[static_cast<std::size_t>(i)] = 1;
        }
    };
    cv::Ptr<cv::DISOpticalFlow> dis = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM);
    dis->setFinestScale(o.finest_scale);
    dis->setPatchSize(o.patch_size);
    dis->setPatchStride(o.patch_stride);

    const bool move_landmarks = o.move_landmarks;
    for (int pass = 0; pass < o.iterations; ++pass) {
        locate_expression();
        cv::Mat map, mask;
        resampling_map(chart, F, usable, pe, map, mask);
        cv::Mat warped;
        cv::remap(egrey, warped, map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(128));
        ngrey.copyTo(warped, ~mask);  // off the face: the neutral itself, no flow
        const auto tf = Clock::now();
        // DIS on the face's bounding box only (the rest of the chart has no vertex to move); the flow
        // outside it is zero.
        cv::Mat forward(H, W, CV_32FC2, cv::Scalar(0.0f, 0.0f)), backward(H, W, CV_32FC2, cv::Scalar(0.0f, 0.0f));
        {
            cv::Mat fw, bw;
            const cv::Mat a = ngrey(chart.roi).clone(), b = warped(chart.roi).clone();  // DIS takes continuous images
            dis->calc(a, b, fw);
            dis->calc(b, a, bw);
            fw.copyTo(forward(chart.roi));
            bw.copyTo(backward(chart.roi));
        }
        r.flow_ms += ms_since(tf);

        ObservedFlow observed = observe_flow(chart, usable, forward, backward, o);
        if (o.bias != FlowBias::kNone) remove_flow_bias(chart, observed, o, r);
        const std::vector<Eigen::Vector2d> flow = smooth_flow(observed, adjacency, o);
        const std::vector<double> support = flow_support(observed, adjacency, o);

        // Move: the flowed chart point's expression pixel, back-projected onto the raw expression scan.
        const Positions before = r.V;
        for (Eigen::Index i = 0; i < n; ++i) {
            const auto k = static_cast<std::size_t>(i);
            if (!usable[k] || !chart.n_ok[k] || support[k] <= 0.0) continue;
            if (!move_landmarks && i < BaseFace::kLandmarkCount) continue;
            bool ok = false;
            const cv::Vec2f q = bilinear<cv::Vec2f>(map, pn[k] + flow[k], ok);
            if (!ok || q[0] < 0.0f) continue;
            // All four map pixels must be on the chart (a -1 corner would drag the interpolation).
            const int x = static_cast<int>(std::floor(pn[k].x() + flow[k].x())), y = static_cast<int>(std::floor(pn[k].y() + flow[k].y()));
            if (!mask.at<std::uint8_t>(y, x) || !mask.at<std::uint8_t>(y, x + 1) || !mask.at<std::uint8_t>(y + 1, x) || !mask.at<std::uint8_t>(y + 1, x + 1))
                continue;
            const auto p = eimg.back_project({q[0], q[1]});
            if (!p || (*p - bare.mesh.V.row(i).transpose()).norm() > o.max_move_mm) continue;
            r.V.row(i) = p->transpose();
            moved_once[k] = 1;
        }
        r.fold_reverted += guard.undo_folds(r.V, before);
        r.iterations = pass + 1;
        r.consistent_share = observed.candidates ? double(observed.consistent) / double(observed.candidates) : 0.0;
        r.flow_px = summarise(observed.flows);
        r.inconsistency_px = summarise(observed.inconsistencies);
    }

    r.kept.assign(static_cast<std::size_t>(n), 0);
    std::vector<double> moved(static_cast<std::size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) {
        const double d = (r.V.row(i) - bare.mesh.V.row(i)).norm();
        moved[static_cast<std::size_t>(i)] = d;
        const bool landmark_held = !move_landmarks && i < BaseFace::kLandmarkCount;
        if (!moved_once[static_cast<std::size_t>(i)] && !landmark_held) {
            r.kept[static_cast<std::size_t>(i)] = 1;
            ++r.kept_count;
        }
    }
    r.moved_mm = summarise(moved);
    r.min_angle_deg = 180.0;
    for (Eigen::Index f = 0; f < F.rows(); ++f)
        r.min_angle_deg = std::min(r.min_angle_deg, triangle_min_angle(r.V.row(F(f, 0)), r.V.row(F(f, 1)), r.V.row(F(f, 2))));
    r.total_ms = ms_since(t0);
    return r;
}

}  // namespace facestation::processing
