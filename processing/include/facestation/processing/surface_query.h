// Ray and closest-point queries against a triangle mesh, on one Embree 3 BVH built per mesh.
// Used for projecting subdivided vertices onto a raw scan, and for measuring distances to a surface.
// Thread-safe for concurrent queries once constructed; not copyable.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <optional>

#include "facestation/core/mesh.h"

namespace facestation::processing {

struct SurfacePoint {
    Eigen::Vector3d point;         // mm, in the mesh's frame
    Eigen::Vector3d normal;        // unit geometric normal of the triangle (its winding order)
    int triangle = -1;             // triangle id in the mesh
    Eigen::Vector2d barycentric;   // (u, v): point = (1-u-v) a + u b + v c
    double t = 0.0;                // signed ray parameter (line queries) or distance (closest point)
};

class SurfaceQuery {
public:
    // Builds the BVH (positions are copied as float, Embree's precision). Throws Error(kInternal)
    // if Embree fails.
    SurfaceQuery(const Positions& V, const Triangles& F);
    ~SurfaceQuery();
    SurfaceQuery(const SurfaceQuery&) = delete;
    SurfaceQuery& operator=(const SurfaceQuery&) = delete;

    // Intersections of the line origin + t * direction (direction unit length) with t in [-t_max, t_max]:
    // the hit with the smallest |t| among those `accept` approves (all, when accept is empty).
    std::optional<SurfacePoint> nearest_hit_on_line(
        const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double t_max,
        const std::function<bool(const SurfacePoint&)>& accept = {}) const;

    // First hit along a ray, t in [t_min, t_max].
    std::optional<SurfacePoint> first_hit(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                                          double t_min, double t_max) const;

    // Closest point of the surface to p within max_distance (infinity for unbounded).
    std::optional<SurfacePoint> closest_point(const Eigen::Vector3d& p,
                                              double max_distance = std::numeric_limits<double>::infinity()) const;

    const Positions& vertices() const { return V_; }
    const Triangles& triangles() const { return F_; }

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
    Positions V_;
    Triangles F_;
};

}  // namespace facestation::processing
