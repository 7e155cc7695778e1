// Embree 3 implementation of SurfaceQuery: line queries through a context filter that collects every
// hit on the segment in one traversal, closest-point queries through rtcPointQuery.
#include "facestation/processing/surface_query.h"

#include <embree3/rtcore.h>

#include <cmath>
#include <limits>
#include <mutex>

#include "facestation/core/error.h"
#include "facestation/processing/embree_device.h"

namespace facestation::processing {

namespace {

// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection, 5.1.5). Embree 3 has no
// built-in closest-point primitive, only the traversal (rtcPointQuery) that calls this per candidate.
Eigen::Vector3f closest_on_triangle(const Eigen::Vector3f& p, const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                                    const Eigen::Vector3f& c, float& u, float& v) {
    const Eigen::Vector3f ab = b - a, ac = c - a, ap = p - a;
    const float d1 = ab.dot(ap), d2 = ac.dot(ap);
    if (d1 <= 0 && d2 <= 0) { u = 0; v = 0; return a; }
    const Eigen::Vector3f bp = p - b;
    const float d3 = ab.dot(bp), d4 = ac.dot(bp);
    if (d3 >= 0 && d4 <= d3) { u = 1; v = 0; return b; }
    const float vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) { const float w = d1 / (d1 - d3); u = w; v = 0; return a + w * ab; }
    const Eigen::Vector3f cp = p - c;
    const float d5 = ab.dot(cp), d6 = ac.dot(cp);
    if (d6 >= 0 && d5 <= d6) { u = 0; v = 1; return c; }
    const float vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) { const float w = d2 / (d2 - d6); u = 0; v = w; return a + w * ac; }
    const float va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
        const float w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        u = 1 - w; v = w;
        return b + w * (c - b);
    }
    const float denom = 1.0f / (va + vb + vc);
    const float wb = vb * denom, wc = vc * denom;
    u = wb; v = wc;
    return a + ab * wb + ac * wc;
}

}  // namespace

struct SurfaceQuery::Impl {
    RTCScene scene = nullptr;
    Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> Vf;
};

namespace {
// Unit normal of triangle f in its winding order, computed when a query needs it: a scan has ~120,000
// triangles and a correspondence touches about a tenth of them, so precomputing them all is waste.
Eigen::Vector3d triangle_normal(const Positions& V, const Triangles& F, int f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const double len = n.norm();
    return len > 0.0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
}
}  // namespace

SurfaceQuery::SurfaceQuery(const Positions& V, const Triangles& F) : impl_(std::make_unique<Impl>()), V_(V), F_(F) {
    RTCDevice device = embree_device();
    impl_->Vf = V.cast<float>();
    impl_->scene = rtcNewScene(device);
    rtcSetSceneFlags(impl_->scene, RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION);
    // Low quality (Morton) builds several times faster; the short projection lines barely notice.
    rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_LOW);
    RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    // Shared buffers: Embree reads our arrays directly (vertex buffer needs 16 bytes of slack at the end,
    // hence the padded copy).
    auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                           3 * sizeof(float), static_cast<std::size_t>(V.rows())));
    auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                              3 * sizeof(unsigned), static_cast<std::size_t>(F.rows())));
    if (!vb || !ib) throw_error(ErrorCode::kInternal, "Embree: cannot allocate geometry buffers");
    std::memcpy(vb, impl_->Vf.data(), sizeof(float) * 3 * static_cast<std::size_t>(V.rows()));
    for (Eigen::Index f = 0; f < F.rows(); ++f)
        for (int k = 0; k < 3; ++k) ib[3 * f + k] = static_cast<unsigned>(F(f, k));
    rtcCommitGeometry(geom);
    rtcAttachGeometry(impl_->scene, geom);
    rtcReleaseGeometry(geom);
    rtcCommitScene(impl_->scene);
    if (rtcGetDeviceError(device) != RTC_ERROR_NONE) throw_error(ErrorCode::kInternal, "Embree: building the BVH failed");
}

SurfaceQuery::~SurfaceQuery() {
    if (impl_ && impl_->scene) rtcReleaseScene(impl_->scene);
}

namespace {

struct LineContext {
    RTCIntersectContext context;  // must be first: Embree hands the filter a pointer to it
    const SurfaceQuery* query;
    const Positions* V;
    const Triangles* F;
    const std::function<bool(const SurfacePoint&)>* accept;
    Eigen::Vector3d origin, direction;
    double t_centre;
    std::optional<SurfacePoint> best;
};

void collect_line_hits(const RTCFilterFunctionNArguments* args) {
    auto* ctx = reinterpret_cast<LineContext*>(args->context);
    RTCHit hit = rtcGetHitFromHitN(args->hit, args->N, 0);
    RTCRay ray = rtcGetRayFromRayN(args->ray, args->N, 0);
    SurfacePoint sp;
    sp.t = static_cast<double>(ray.tfar) - ctx->t_centre;
    sp.triangle = static_cast<int>(hit.primID);
    sp.barycentric = Eigen::Vector2d(hit.u, hit.v);
    sp.point = ctx->origin + sp.t * ctx->direction;
    sp.normal = triangle_normal(*ctx->V, *ctx->F, sp.triangle);
    const bool ok = !(*ctx->accept) || (*ctx->accept)(sp);
    if (ok && (!ctx->best || std::abs(sp.t) < std::abs(ctx->best->t))) ctx->best = sp;
    args->valid[0] = 0;  // reject, so traversal goes on and every hit on the segment is seen
}

struct PointContext {
    const Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>* Vf;
    const Triangles* F;
    Eigen::Vector3f p;
    SurfacePoint best;
    float best_d2 = std::numeric_limits<float>::infinity();
};

bool closest_point_callback(RTCPointQueryFunctionArguments* args) {
    auto* ctx = static_cast<PointContext*>(args->userPtr);
    const int f = static_cast<int>(args->primID);
    const auto& F = *ctx->F;
    const auto& Vf = *ctx->Vf;
    float u = 0, v = 0;
    const Eigen::Vector3f q = closest_on_triangle(ctx->p, Vf.row(F(f, 0)), Vf.row(F(f, 1)), Vf.row(F(f, 2)), u, v);
    const float d2 = (q - ctx->p).squaredNorm();
    if (d2 < ctx->best_d2) {
        ctx->best_d2 = d2;
        ctx->best.point = q.cast<double>();
        ctx->best.triangle = f;
        ctx->best.barycentric = Eigen::Vector2d(u, v);
        args->query->radius = std::sqrt(d2);
        return true;  // the search radius shrank
    }
    return false;
}

}  // namespace

std::optional<SurfacePoint> SurfaceQuery::nearest_hit_on_line(const Eigen::Vector3d& origin,
                                                             const Eigen::Vector3d& direction, double t_max,
                                                             const std::function<bool(const SurfacePoint&)>& accept) const {
    LineContext ctx;
    rtcInitIntersectContext(&ctx.context);
    ctx.context.filter = collect_line_hits;
    ctx.query = this;
    ctx.V = &V_;
    ctx.F = &F_;
    ctx.accept = &accept;
    ctx.origin = origin;
    ctx.direction = direction;
    ctx.t_centre = t_max;
    // One ray over the whole segment [-t_max, t_max] instead of two opposite rays: a single traversal.
    const Eigen::Vector3d start = origin - t_max * direction;
    RTCRayHit rh{};
    rh.ray.org_x = static_cast<float>(start.x());
    rh.ray.org_y = static_cast<float>(start.y());
    rh.ray.org_z = static_cast<float>(start.z());
    rh.ray.dir_x = static_cast<float>(direction.x());
    rh.ray.dir_y = static_cast<float>(direction.y());
    rh.ray.dir_z = static_cast<float>(direction.z());
    rh.ray.tnear = 0.0f;
    rh.ray.tfar = static_cast<float>(2.0 * t_max);
    rh.ray.mask = 0xFFFFFFFFu;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(impl_->scene, &ctx.context, &rh);
    return ctx.best;
}

std::optional<SurfacePoint> SurfaceQuery::first_hit(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                                                   double t_min, double t_max) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRayHit rh{};
    rh.ray.org_x = static_cast<float>(origin.x());
    rh.ray.org_y = static_cast<float>(origin.y());
    rh.ray.org_z = static_cast<float>(origin.z());
    rh.ray.dir_x = static_cast<float>(direction.x());
    rh.ray.dir_y = static_cast<float>(direction.y());
    rh.ray.dir_z = static_cast<float>(direction.z());
    rh.ray.tnear = static_cast<float>(t_min);
    rh.ray.tfar = static_cast<float>(t_max);
    rh.ray.mask = 0xFFFFFFFFu;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(impl_->scene, &context, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
    SurfacePoint sp;
    sp.t = rh.ray.tfar;
    sp.triangle = static_cast<int>(rh.hit.primID);
    sp.barycentric = Eigen::Vector2d(rh.hit.u, rh.hit.v);
    sp.point = origin + sp.t * direction;
    sp.normal = triangle_normal(V_, F_, sp.triangle);
    return sp;
}

std::optional<SurfacePoint> SurfaceQuery::closest_point(const Eigen::Vector3d& p, double max_distance) const {
    RTCPointQuery query;
    query.x = static_cast<float>(p.x());
    query.y = static_cast<float>(p.y());
    query.z = static_cast<float>(p.z());
    query.radius = std::isfinite(max_distance) ? static_cast<float>(max_distance) : std::numeric_limits<float>::infinity();
    query.time = 0.0f;
    RTCPointQueryContext context;
    rtcInitPointQueryContext(&context);
    PointContext ctx;
    ctx.Vf = &impl_->Vf;
    ctx.F = &F_;
    ctx.p = p.cast<float>();
    rtcPointQuery(impl_->scene, &query, &context, closest_point_callback, &ctx);
    if (ctx.best.triangle < 0 || std::sqrt(ctx.best_d2) > max_distance) return std::nullopt;
    ctx.best.t = std::sqrt(static_cast<double>(ctx.best_d2));
    ctx.best.normal = triangle_normal(V_, F_, ctx.best.triangle);
    return ctx.best;
}

}  // namespace facestation::processing
