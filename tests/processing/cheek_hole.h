// Shared by the refinement tests: a raw scan with a hole cut over one cheek (every raw triangle with a
// corner within `radius` of the mean of that cheek's corresponded vertices), so a test can check that
// the vertices over the hole keep their bare positions and are flagged.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/processing/face_regions.h"

namespace facestation::processing {

struct CheekHole {
    Mesh mesh;                // the raw scan without the hole's triangles
    Eigen::Vector3d centre;   // the hole's centre (scan frame, mm)
    double radius = 0.0;      // mm
    int cheek_vertices = 0;   // corresponded cheek vertices the centre was taken from
};

inline CheekHole cut_cheek_hole(const Mesh& raw, const Positions& corresponded, double radius = 10.0) {
    CheekHole hole;
    hole.radius = radius;
    const auto& regions = vertex_regions();
    const double mid_x = corresponded.col(0).mean();
    hole.centre.setZero();
    for (std::size_t i = 0; i < regions.size(); ++i)
        if (regions[i] == FaceRegion::kCheeks && corresponded(static_cast<Eigen::Index>(i), 0) < mid_x) {
            hole.centre += corresponded.row(static_cast<Eigen::Index>(i)).transpose();
            ++hole.cheek_vertices;
        }
    if (hole.cheek_vertices > 0) hole.centre /= hole.cheek_vertices;
    hole.mesh = raw;
    std::vector<int> keep;
    for (Eigen::Index f = 0; f < raw.F.rows(); ++f) {
        bool inside = false;
        for (int k = 0; k < 3; ++k) inside |= (raw.V.row(raw.F(f, k)).transpose() - hole.centre).norm() < radius;
        if (!inside) keep.push_back(static_cast<int>(f));
    }
    hole.mesh.F.resize(static_cast<Eigen::Index>(keep.size()), 3);
    for (std::size_t k = 0; k < keep.size(); ++k) hole.mesh.F.row(static_cast<Eigen::Index>(k)) = raw.F.row(keep[k]);
    return hole;
}

}  // namespace facestation::processing
