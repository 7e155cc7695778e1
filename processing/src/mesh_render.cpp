// render_mesh(): one primary ray per pixel through an Embree 3 BVH of the mesh (rows split among a few
// threads), shaded from interpolated vertex normals; colour_map() and the PNG codec on OpenCV.
#include "facestation/processing/mesh_render.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <thread>
#include <vector>

#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"
#include "facestation/processing/embree_device.h"

namespace facestation::processing {

namespace {

[[noreturn]] void bad(const std::string& what) { throw_error(ErrorCode::kInvalidArgument, "render: " + what); }

// Owns an Embree scene for the duration of one render.
class Bvh {
public:
    Bvh(const Positions& V, const Triangles& F) {
        RTCDevice device = embree_device();
        scene_ = rtcNewScene(device);
        // Every frame of an animation is a new mesh, so build speed matters more than trace speed.
        rtcSetSceneBuildQuality(scene_, RTC_BUILD_QUALITY_LOW);
        RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
        auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                               3 * sizeof(float), static_cast<std::size_t>(V.rows())));
        auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                  3 * sizeof(unsigned), static_cast<std::size_t>(F.rows())));
        if (!vb || !ib) {
            rtcReleaseGeometry(geom);
            throw_error(ErrorCode::kInternal, "Embree: cannot allocate geometry buffers");
        }
        for (Eigen::Index i = 0; i < V.rows(); ++i)
            for (int k = 0; k < 3; ++k) vb[3 * i + k] = static_cast<float>(V(i, k));
        for (Eigen::Index f = 0; f < F.rows(); ++f)
            for (int k = 0; k < 3; ++k) ib[3 * f + k] = static_cast<unsigned>(F(f, k));
        rtcCommitGeometry(geom);
        rtcAttachGeometry(scene_, geom);
        rtcReleaseGeometry(geom);
        rtcCommitScene(scene_);
        if (rtcGetDeviceError(device) != RTC_ERROR_NONE) throw_error(ErrorCode::kInternal, "Embree: building the BVH failed");
    }
    ~Bvh() { rtcReleaseScene(scene_); }
    Bvh(const Bvh&) = delete;
    Bvh& operator=(const Bvh&) = delete;
    RTCScene scene() const { return scene_; }

private:
    RTCScene scene_ = nullptr;
};

// Frontal pinhole camera at +z looking along -z, placed so the framing box (plus margin) fills the
// image at the box's front face; image row 0 at the top.
struct Camera {
    Eigen::Vector3d eye;
    double tan_half_y = 0, tan_half_x = 0;
    int width = 0, height = 0;

    Eigen::Vector3d ray(double px, double py) const {  // unnormalised direction through pixel centre coords
        return {(2.0 * px / width - 1.0) * tan_half_x, (1.0 - 2.0 * py / height) * tan_half_y, -1.0};
    }
    // Pixel coordinates (continuous, pixel centres at +0.5) of a point; false if behind the camera.
    bool project(const Eigen::Vector3d& p, double& px, double& py) const {
        const Eigen::Vector3d r = p - eye;
        if (r.z() >= 0) return false;
        px = (r.x() / -r.z() / tan_half_x + 1.0) * 0.5 * width;
        py = (1.0 - r.y() / -r.z() / tan_half_y) * 0.5 * height;
        return true;
    }
};

Camera frontal_camera(const Eigen::AlignedBox3d& box, const RenderOptions& o) {
    Camera cam;
    cam.width = o.width;
    cam.height = o.height;
    const double aspect = static_cast<double>(o.width) / o.height;
    cam.tan_half_y = std::tan(0.5 * o.vertical_fov_deg * M_PI / 180.0);
    cam.tan_half_x = cam.tan_half_y * aspect;
    const Eigen::Vector3d size = box.sizes() * (1.0 + 2.0 * o.margin);
    const double half_h = std::max(0.5 * size.y(), 0.5 * size.x() / aspect);
    const Eigen::Vector3d c = box.center();
    cam.eye = {c.x(), c.y(), box.max().z() + half_h / cam.tan_half_y};
    return cam;
}

}  // namespace

ColourImage render_mesh(const Mesh& mesh, const RenderOptions& o, const LineSegments& lines) {
    const auto& V = mesh.V;
    const auto& F = mesh.F;
    if (V.rows() == 0 || F.rows() == 0) bad("the mesh has no vertices or no triangles");
    if (F.minCoeff() < 0 || F.maxCoeff() >= V.rows()) bad("a triangle index is out of range");
    if (!V.allFinite()) bad("the mesh has non-finite positions");
    const bool coloured = mesh.colours.rows() != 0;
    if (coloured && mesh.colours.rows() != V.rows()) bad("colours must be empty or one row per vertex");
    if (o.width < 1 || o.height < 1 || o.width > 8192 || o.height > 8192) bad("image size must be 1..8192 pixels");
    if (o.threads < 1) bad("threads must be >= 1");
    if (lines.from.rows() != lines.to.rows()) bad("line segments: from and to differ in length");

    Eigen::AlignedBox3d box;
    if (o.framing) {
        box = *o.framing;
    } else {
        for (Eigen::Index i = 0; i < V.rows(); ++i) box.extend(V.row(i).transpose());
    }
    if (box.isEmpty() || !(box.sizes().x() > 0) || !(box.sizes().y() > 0)) bad("the framing box is degenerate");
    const Camera cam = frontal_camera(box, o);

    const Positions N = vertex_normals(V, F);
    const Bvh bvh(V, F);

    ColourImage img;
    img.width = o.width;
    img.height = o.height;
    img.rgb.resize(static_cast<std::size_t>(o.width) * static_cast<std::size_t>(o.height) * 3);
    for (std::size_t p = 0; p < img.rgb.size(); p += 3) std::memcpy(&img.rgb[p], o.background.data(), 3);

    // Rays only inside the mesh's projected bounding rectangle: the rest is background.
    double x0 = o.width, x1 = 0, y0 = o.height, y1 = 0;
    for (Eigen::Index i = 0; i < V.rows(); ++i) {
        double px, py;
        if (!cam.project(V.row(i).transpose(), px, py)) { x0 = 0; x1 = o.width; y0 = 0; y1 = o.height; break; }
        x0 = std::min(x0, px); x1 = std::max(x1, px); y0 = std::min(y0, py); y1 = std::max(y1, py);
    }
    const int c0 = std::max(0, static_cast<int>(std::floor(x0)) - 1), c1 = std::min(o.width, static_cast<int>(std::ceil(x1)) + 1);
    const int r0 = std::max(0, static_cast<int>(std::floor(y0)) - 1), r1 = std::min(o.height, static_cast<int>(std::ceil(y1)) + 1);

    const Eigen::Vector3d light = o.light_direction.normalized();
    const Eigen::Vector3d base(o.base_colour[0], o.base_colour[1], o.base_colour[2]);

    auto shade_rows = [&](int row_begin, int row_end) {
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;  // primary rays of neighbouring pixels
        // A whole row goes to Embree as one ray stream, which it traces in SIMD packets (several times
        // faster than one rtcIntersect1 per pixel for these coherent rays).
        std::vector<RTCRayHit> rays(static_cast<std::size_t>(std::max(0, c1 - c0)));
        for (int r = row_begin; r < row_end; ++r) {
            for (int c = c0; c < c1; ++c) {
                const Eigen::Vector3d d = cam.ray(c + 0.5, r + 0.5);
                RTCRayHit& rh = rays[static_cast<std::size_t>(c - c0)];
                rh.ray.org_x = static_cast<float>(cam.eye.x());
                rh.ray.org_y = static_cast<float>(cam.eye.y());
                rh.ray.org_z = static_cast<float>(cam.eye.z());
                rh.ray.dir_x = static_cast<float>(d.x());
                rh.ray.dir_y = static_cast<float>(d.y());
                rh.ray.dir_z = static_cast<float>(d.z());
                rh.ray.tnear = 0.0f;
                rh.ray.tfar = std::numeric_limits<float>::infinity();
                rh.ray.mask = 0xFFFFFFFFu;
                rh.ray.time = 0.0f;
                rh.ray.flags = 0;
                rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
                rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
            }
            if (rays.empty()) continue;
            rtcIntersect1M(bvh.scene(), &ctx, rays.data(), static_cast<unsigned>(rays.size()), sizeof(RTCRayHit));
            for (int c = c0; c < c1; ++c) {
                const RTCRayHit& rh = rays[static_cast<std::size_t>(c - c0)];
                if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
                const Eigen::Vector3d d(rh.ray.dir_x, rh.ray.dir_y, rh.ray.dir_z);
                const int f = static_cast<int>(rh.hit.primID);
                const double u = rh.hit.u, v = rh.hit.v, w = 1.0 - u - v;
                const int a = F(f, 0), b = F(f, 1), cc = F(f, 2);
                Eigen::Vector3d n = w * N.row(a).transpose() + u * N.row(b).transpose() + v * N.row(cc).transpose();
                if (!(n.squaredNorm() > 0)) n = Eigen::Vector3d(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
                n.normalize();
                const Eigen::Vector3d view = -d.normalized();
                if (n.dot(view) < 0) n = -n;  // the back of an open surface (inside the mouth) shades as its front
                Eigen::Vector3d albedo = base;
                if (coloured)
                    for (int k = 0; k < 3; ++k)
                        albedo[k] = w * mesh.colours(a, k) + u * mesh.colours(b, k) + v * mesh.colours(cc, k);
                const double lambert = std::max(0.0, n.dot(light));
                const double spec = std::pow(std::max(0.0, n.dot((light + view).normalized())), o.shininess);
                const Eigen::Vector3d col = albedo * (o.ambient + o.diffuse * lambert) + Eigen::Vector3d::Constant(255.0 * o.specular * spec);
                std::uint8_t* px = &img.rgb[(static_cast<std::size_t>(r) * static_cast<std::size_t>(o.width) + static_cast<std::size_t>(c)) * 3];
                for (int k = 0; k < 3; ++k) px[k] = static_cast<std::uint8_t>(std::lround(std::clamp(col[k], 0.0, 255.0)));
            }
        }
    };
    const int rows = std::max(0, r1 - r0);
    const int nthreads = std::min(o.threads, std::max(1, rows / 16));
    if (nthreads <= 1) {
        shade_rows(r0, r1);
    } else {
        // Interleaved bands so both threads get face and background alike.
        std::vector<std::thread> pool;
        const int band = 8;
        for (int t = 0; t < nthreads; ++t)
            pool.emplace_back([&, t] {
                for (int b = r0 + t * band; b < r1; b += nthreads * band) shade_rows(b, std::min(r1, b + band));
            });
        for (auto& th : pool) th.join();
    }

    if (lines.from.rows() > 0) {
        cv::Mat canvas(o.height, o.width, CV_8UC3, img.rgb.data());
        const cv::Scalar colour(lines.colour[0], lines.colour[1], lines.colour[2]);  // canvas is RGB-ordered
        const int thickness = std::max(1, static_cast<int>(std::lround(lines.width_px)));
        const double tolerance = 0.005 * box.sizes().norm();
        constexpr int kShift = 4;  // sub-pixel endpoints (1/16 px)
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        for (Eigen::Index i = 0; i < lines.from.rows(); ++i) {
            const Eigen::Vector3d p = lines.from.row(i).transpose(), q = lines.to.row(i).transpose();
            if (!p.allFinite() || !q.allFinite()) continue;
            double px, py, qx, qy;
            if (!cam.project(p, px, py) || !cam.project(q, qx, qy)) continue;
            // Visible if the first surface hit on the way to p is (about) p itself.
            const Eigen::Vector3d d = p - cam.eye;
            RTCRay ray;
            ray.org_x = static_cast<float>(cam.eye.x());
            ray.org_y = static_cast<float>(cam.eye.y());
            ray.org_z = static_cast<float>(cam.eye.z());
            ray.dir_x = static_cast<float>(d.x());
            ray.dir_y = static_cast<float>(d.y());
            ray.dir_z = static_cast<float>(d.z());
            ray.tnear = 0.0f;
            ray.tfar = static_cast<float>(std::max(0.0, 1.0 - tolerance / d.norm()));
            ray.mask = 0xFFFFFFFFu;
            ray.time = 0.0f;
            ray.flags = 0;
            rtcOccluded1(bvh.scene(), &ctx, &ray);
            if (ray.tfar < 0) continue;  // Embree sets tfar to -inf when something is in the way
            const auto fix = [](double x) { return static_cast<int>(std::lround((x - 0.5) * (1 << kShift))); };
            const double length = std::hypot(qx - px, qy - py);
            if (lines.head_px > 0.0 && length > 0.0)
                cv::arrowedLine(canvas, cv::Point(fix(px), fix(py)), cv::Point(fix(qx), fix(qy)), colour, thickness, cv::LINE_AA, kShift,
                                std::min(0.5, lines.head_px / length));
            else
                cv::line(canvas, cv::Point(fix(px), fix(py)), cv::Point(fix(qx), fix(qy)), colour, thickness, cv::LINE_AA, kShift);
        }
    }
    return img;
}

Colours colour_map(const Eigen::VectorXd& values, double lo, double hi) {
    if (!(hi > lo)) bad("colour map: hi must exceed lo");
    const int n = static_cast<int>(values.size());
    Colours out(n, 3);
    if (n == 0) return out;
    cv::Mat grey(n, 1, CV_8UC1);
    for (int i = 0; i < n; ++i) {
        const double t = std::isfinite(values[i]) ? std::clamp((values[i] - lo) / (hi - lo), 0.0, 1.0) : 0.0;
        grey.at<std::uint8_t>(i, 0) = static_cast<std::uint8_t>(std::lround(255.0 * t));
    }
    cv::Mat bgr;
    try {
        cv::applyColorMap(grey, bgr, cv::COLORMAP_TURBO);
    } catch (const cv::Exception& e) {
        throw_error(ErrorCode::kInternal, std::string("colour map: OpenCV: ") + e.what());
    }
    for (int i = 0; i < n; ++i) {
        const auto& p = bgr.at<cv::Vec3b>(i, 0);
        out(i, 0) = p[2];
        out(i, 1) = p[1];
        out(i, 2) = p[0];
    }
    return out;
}

Colours displacement_colours(const Positions& displacement, double max_mm) {
    const Eigen::VectorXd mag = displacement.rowwise().norm();
    double hi = max_mm > 0 ? max_mm : (mag.size() ? mag.maxCoeff() : 0.0);
    if (!(hi > 0)) hi = 1.0;  // no motion at all: everything maps to the low end
    return colour_map(mag, 0.0, hi);
}

}  // namespace facestation::processing
