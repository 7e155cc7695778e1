// Folded and collapsed triangles against the neutral (see mesh_quality.h).
#include "facestation/processing/mesh_quality.h"

#include <cmath>
#include <nlohmann/json.hpp>

#include "facestation/core/error.h"
#include "facestation/processing/correspondence.h"

namespace facestation::processing {

namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Vector3d area_vector(const Positions& V, const Triangles& F, Eigen::Index f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    return 0.5 * (b - a).cross(c - a);
}

}  // namespace

std::vector<FaceRegion> triangle_regions(const Triangles& F) {
    const auto& regions = vertex_regions(4);
    std::vector<FaceRegion> out(static_cast<std::size_t>(F.rows()));
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
        const FaceRegion a = regions.at(static_cast<std::size_t>(F(f, 0))), b = regions.at(static_cast<std::size_t>(F(f, 1))),
                         c = regions.at(static_cast<std::size_t>(F(f, 2)));
        out[static_cast<std::size_t>(f)] = (b == c && a != b) ? b : a;
    }
    return out;
}

MeshQuality measure_mesh_quality(const Positions& neutral, const Positions& posed, const Triangles& F,
                                 const MeshQualityOptions& options) {
    if (neutral.rows() != posed.rows())
        throw_error(ErrorCode::kInvalidArgument, "mesh quality: the posed mesh has " + std::to_string(posed.rows()) +
                                                     " vertices, its neutral " + std::to_string(neutral.rows()));
    if (!(options.fold_angle_deg > 0.0 && options.fold_angle_deg < 180.0))
        throw_error(ErrorCode::kInvalidArgument, "mesh quality: fold_angle_deg must be between 0 and 180, not " +
                                                     std::to_string(options.fold_angle_deg));
    if (!(options.collapse_area_ratio >= 0.0 && options.collapse_area_ratio < 1.0))
        throw_error(ErrorCode::kInvalidArgument, "mesh quality: collapse_area_ratio must be in [0, 1), not " +
                                                     std::to_string(options.collapse_area_ratio));
    if (F.size() > 0 && (F.minCoeff() < 0 || F.maxCoeff() >= neutral.rows()))
        throw_error(ErrorCode::kInvalidArgument, "mesh quality: a triangle index is out of range");
    const bool regions = neutral.rows() == kTableOne[4].vertices;
    const std::vector<FaceRegion> region = regions ? triangle_regions(F) : std::vector<FaceRegion>{};
    const double min_cos = std::cos(options.fold_angle_deg * kPi / 180.0);
    MeshQuality q;
    q.triangles = static_cast<int>(F.rows());
    // A triangle a millionth of the mean area is degenerate (the corresponded mesh has a few with zero
    // area at the eye and mouth corners): its normal is rounding noise, and a rigid move of the whole
    // face would "fold" it.
    double mean_area = 0.0;
    for (Eigen::Index f = 0; f < F.rows(); ++f) mean_area += area_vector(neutral, F, f).norm();
    const double degenerate = F.rows() > 0 ? 1e-6 * mean_area / static_cast<double>(F.rows()) : 0.0;
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
        const Eigen::Vector3d n0 = area_vector(neutral, F, f), n1 = area_vector(posed, F, f);
        const double a0 = n0.norm(), a1 = n1.norm();
        RegionQuality* r = regions ? &q.per_region[static_cast<std::size_t>(region[static_cast<std::size_t>(f)])] : nullptr;
        if (r) ++r->triangles;
        if (!(a0 > degenerate)) continue;
        // A posed triangle of zero area has turned by an undefined angle: it counts as collapsed only.
        const bool folded = a1 > 0.0 && n0.dot(n1) < min_cos * a0 * a1;
        const bool collapsed = a1 < options.collapse_area_ratio * a0;
        if (folded) {
            ++q.folded;
            q.folded_ids.push_back(static_cast<int>(f));
            if (r) ++r->folded;
        }
        if (collapsed) {
            ++q.collapsed;
            if (r) ++r->collapsed;
        }
    }
    return q;
}

std::string mesh_quality_json(const MeshQuality& q) {
    nlohmann::json regions = nlohmann::json::object();
    for (int r = 0; r < kFaceRegionCount; ++r) {
        const auto& rq = q.per_region[static_cast<std::size_t>(r)];
        if (rq.folded || rq.collapsed)
            regions[std::string(face_region_name(static_cast<FaceRegion>(r)))] = {{"folded", rq.folded}, {"collapsed", rq.collapsed}};
    }
    return nlohmann::json{{"triangles", q.triangles}, {"folded", q.folded}, {"collapsed", q.collapsed}, {"per_region", regions}}.dump();
}

}  // namespace facestation::processing
