// The pinhole camera and registered pixels (photo_camera.h).
#include "facestation/processing/photo_camera.h"

#include <Eigen/QR>

#include "facestation/core/error.h"
#include "facestation/processing/texture_coordinates.h"

namespace facestation::processing {

Eigen::Vector2d PinholeCamera::project(const Eigen::Vector3d& p) const {
    const double iz = 1.0 / -p.z();
    return {cx + focal_px * p.x() * iz, cy - focal_px * p.y() * iz};
}

Pixels registered_pixels(const Mesh& raw, const Positions& V, int width, int height) {
    if (raw.uv.rows() != raw.V.rows() || raw.V.rows() == 0)
        throw_error(ErrorCode::kInvalidArgument, "registered_pixels: the raw mesh carries no uv");
    return uv_pixels(texture_coordinates(raw, V), width, height);
}

Pixels uv_pixels(const TexCoords& uv, int width, int height) {
    Pixels out(uv.rows(), 2);
    out.col(0) = uv.col(0).array() * width - 0.5;
    out.col(1) = (1.0 - uv.col(1).array()) * height - 0.5;
    return out;
}

PinholeCamera fit_pinhole(const Positions& points, const Pixels& pixels, int width, int height) {
    const Eigen::Index n = points.rows();
    if (n < 6 || pixels.rows() != n) throw_error(ErrorCode::kInvalidArgument, "fit_pinhole: needs at least 6 point/pixel pairs");
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2 * n, 3);
    Eigen::VectorXd b(2 * n);
    for (Eigen::Index i = 0; i < n; ++i) {
        if (points(i, 2) >= 0) throw_error(ErrorCode::kInvalidArgument, "fit_pinhole: a point is behind the camera");
        const double iz = 1.0 / -points(i, 2);
        A(2 * i, 0) = points(i, 0) * iz;
        A(2 * i, 1) = 1;
        b(2 * i) = pixels(i, 0);
        A(2 * i + 1, 0) = -points(i, 1) * iz;
        A(2 * i + 1, 2) = 1;
        b(2 * i + 1) = pixels(i, 1);
    }
    const Eigen::Vector3d x = A.colPivHouseholderQr().solve(b);
    return PinholeCamera{width, height, x(0), x(1), x(2)};
}

}  // namespace facestation::processing
