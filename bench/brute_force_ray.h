// The naive baseline of the ray-casting benchmarks: Möller-Trumbore against one triangle, for loops
// that test every triangle (what Embree's BVH saves). Shared by bench/processing's programs.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <optional>

namespace facestation::bench {

// The ray parameter t of the hit of o + t d with triangle (a, b, c), either sign; nullopt on a miss.
inline std::optional<double> ray_triangle(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& a,
                                          const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
    const Eigen::Vector3d e1 = b - a, e2 = c - a, p = d.cross(e2);
    const double det = e1.dot(p);
    if (std::abs(det) < 1e-12) return std::nullopt;
    const Eigen::Vector3d s = o - a;
    const double u = s.dot(p) / det;
    if (u < 0 || u > 1) return std::nullopt;
    const Eigen::Vector3d q = s.cross(e1);
    const double v = d.dot(q) / det;
    if (v < 0 || u + v > 1) return std::nullopt;
    return e2.dot(q) / det;
}

}  // namespace facestation::bench
