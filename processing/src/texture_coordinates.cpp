// Texture coordinates from the raw scan's registered uv (texture_coordinates.h).
#include "facestation/processing/texture_coordinates.h"

#include "facestation/core/error.h"
#include "facestation/processing/surface_query.h"

namespace facestation::processing {

TexCoords texture_coordinates(const Mesh& raw, const Positions& V) {
    if (raw.uv.rows() != raw.V.rows() || raw.V.rows() == 0)
        throw_error(ErrorCode::kInvalidArgument, "texture coordinates need a raw mesh with one uv per vertex");
    const SurfaceQuery query(raw.V, raw.F);
    TexCoords uv(V.rows(), 2);
    for (Eigen::Index i = 0; i < V.rows(); ++i) {
        const auto hit = query.closest_point(V.row(i).transpose());
        if (!hit) throw_error(ErrorCode::kInvalidArgument, "texture coordinates: no closest point on the raw mesh");
        const auto t = raw.F.row(hit->triangle);
        const double b1 = hit->barycentric.x(), b2 = hit->barycentric.y(), b0 = 1.0 - b1 - b2;
        uv.row(i) = b0 * raw.uv.row(t(0)) + b1 * raw.uv.row(t(1)) + b2 * raw.uv.row(t(2));
    }
    return uv;
}

}  // namespace facestation::processing
