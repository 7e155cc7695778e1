// Subdivision with projection onto the raw scan (see correspondence.h).
#include "facestation/processing/correspondence.h"

#include <cmath>
#include <memory>
#include <mutex>

#include "facestation/core/error.h"
#include "facestation/core/mesh_io.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/subdivision.h"

namespace facestation::processing {

namespace {

constexpr double kPi = 3.14159265358979323846;

// The refinement of the base face is the same for every face: its stencils, topologies and boundary
// flags are built once per schedule and shared (read-only) by every correspondence in the process.
struct RefinementPlan {
    struct Step {
        SubdivisionStencil stencil;
        std::vector<char> on_boundary;  // per vertex after the step: 0 interior, 1 outer contour, 2 mouth opening
        Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor> edges;
    };
    std::vector<SubdivisionScheme> schedule;
    std::vector<Step> steps;
};

const RefinementPlan& refinement_plan(const std::vector<SubdivisionScheme>& schedule) {
    static std::mutex mutex;
    static std::vector<std::unique_ptr<RefinementPlan>> plans;
    const std::lock_guard lock(mutex);
    for (const auto& p : plans)
        if (p->schedule == schedule) return *p;
    auto plan = std::make_unique<RefinementPlan>();
    plan->schedule = schedule;
    Triangles F = base_face().triangles;
    Eigen::Index nv = BaseFace::kLandmarkCount;
    for (const auto scheme : schedule) {
        RefinementPlan::Step step;
        step.stencil = subdivision_stencil(F, nv, scheme);
        F = step.stencil.F;
        nv = step.stencil.S.rows();
        step.on_boundary.assign(static_cast<std::size_t>(nv), 0);
        const auto B = boundary_edges(F);
        std::vector<std::vector<int>> along(static_cast<std::size_t>(nv));
        for (Eigen::Index e = 0; e < B.rows(); ++e) {
            step.on_boundary[static_cast<std::size_t>(B(e, 0))] = step.on_boundary[static_cast<std::size_t>(B(e, 1))] = 1;
            along[static_cast<std::size_t>(B(e, 0))].push_back(B(e, 1));
            along[static_cast<std::size_t>(B(e, 1))].push_back(B(e, 0));
        }
        // The mouth opening: the boundary loop through the inner lip corner (old vertices keep their ids).
        std::vector<int> stack{*base_face().index_of("lip_inner_corner_r")};
        while (!stack.empty()) {
            const auto v = static_cast<std::size_t>(stack.back());
            stack.pop_back();
            if (step.on_boundary[v] != 1) continue;
            step.on_boundary[v] = 2;
            stack.insert(stack.end(), along[v].begin(), along[v].end());
        }
        step.edges = unique_edges(F);
        plan->steps.push_back(std::move(step));
    }
    plans.push_back(std::move(plan));
    return *plans.back();
}

// Mean length of the edges at each vertex: the local scale that bounds its projection line.
Eigen::VectorXd mean_incident_edge_length(const Positions& V, const Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor>& E) {
    Eigen::VectorXd sum = Eigen::VectorXd::Zero(V.rows());
    Eigen::VectorXd count = Eigen::VectorXd::Zero(V.rows());
    for (Eigen::Index e = 0; e < E.rows(); ++e) {
        const double len = (V.row(E(e, 0)) - V.row(E(e, 1))).norm();
        sum(E(e, 0)) += len;
        sum(E(e, 1)) += len;
        count(E(e, 0)) += 1;
        count(E(e, 1)) += 1;
    }
    return sum.cwiseQuotient(count.cwiseMax(1.0));
}

// Projects the vertices listed in `which` along their normals; returns the level report.
// Vertices on the mouth opening go to the closest point instead: their normal averages only one side of
// the fan, and a line along it passes through the gap between the lips. The outer contour's do too
// unless options.contour_along_normal.
// `step_moves` holds, per vertex, how far the step's smoothing moved it off the surface it was on
// (zero for new vertices): the line must reach at least that far back.
LevelReport project(const SurfaceQuery& scan, Positions& V, const RefinementPlan::Step& step, const std::vector<int>& which,
                    const Eigen::VectorXd& step_moves, double orientation, const CorrespondenceOptions& options,
                    std::vector<char>& fallback) {
    const Positions N = vertex_normals(V, step.stencil.F);
    const auto& on_boundary = step.on_boundary;
    const Eigen::VectorXd scale = mean_incident_edge_length(V, step.edges);
    const double min_cos = std::cos(options.max_normal_angle_deg * kPi / 180.0);
    LevelReport report;
    std::vector<double> moved;
    moved.reserve(which.size());
    for (const int v : which) {
        const Eigen::Vector3d p = V.row(v).transpose();
        const Eigen::Vector3d n = N.row(v).transpose();
        const double bound = std::max({options.min_ray_bound_mm, options.ray_bound_factor * scale(v),
                                       options.smoothing_bound_factor * step_moves(v)});
        std::optional<SurfacePoint> hit;
        const char loop = on_boundary[static_cast<std::size_t>(v)];
        if (loop == 2 || (loop == 1 && !options.contour_along_normal)) {
            hit = scan.closest_point(p, bound);
            if (hit) {
                fallback[static_cast<std::size_t>(v)] = 0;
                moved.push_back((hit->point - p).norm());
                V.row(v) = hit->point.transpose();
                continue;
            }
        } else if (n.squaredNorm() > 0.5) {
            hit = scan.nearest_hit_on_line(p, n, bound, [&](const SurfacePoint& s) {
                return orientation * s.normal.dot(n) >= min_cos;
            });
        }
        bool fell_back = false;
        if (!hit) {
            // Over a hole the line finds nothing: the closest point is the best guess, and the vertex is
            // flagged so later stages (quality checks, evaluation) know it is not a true projection.
            // Only a nearby closest point is taken: across a larger hole it would pull every vertex over
            // the hole onto the rim; there the subdivided position (a smooth fill) is kept instead.
            fell_back = true;
            if (options.fallback_radius_factor > 0.0) hit = scan.closest_point(p, options.fallback_radius_factor * scale(v));
        }
        fallback[static_cast<std::size_t>(v)] = fell_back ? 1 : 0;
        if (fell_back) ++report.fallbacks;
        if (hit) {
            moved.push_back((hit->point - p).norm());
            V.row(v) = hit->point.transpose();
        }
    }
    report.projection_mm = summarise(std::move(moved));
    return report;
}

}  // namespace

CorrespondenceResult correspond(const SurfaceQuery& scan, const Positions& landmarks, const CorrespondenceOptions& options) {
    const BaseFace& face = base_face();
    if (options.levels < 0 || options.levels > static_cast<int>(options.schedule.size()))
        throw_error(ErrorCode::kInvalidArgument, "correspondence: levels must be between 0 and " +
                                                     std::to_string(options.schedule.size()) + ", not " + std::to_string(options.levels));
    if (landmarks.rows() != BaseFace::kLandmarkCount)
        throw_error(ErrorCode::kInvalidArgument, "correspondence: expected 48 landmarks, got " + std::to_string(landmarks.rows()));
    if (!landmarks.allFinite()) throw_error(ErrorCode::kInvalidArgument, "correspondence: a landmark position is not finite");

    CorrespondenceResult result;
    Positions V = landmarks;
    Triangles F = face.triangles;
    result.fallback.assign(static_cast<std::size_t>(V.rows()), 0);

    // Level 0: snap each landmark to the scan, and learn from the same queries whether the scan's
    // triangles wind like the base mesh (normals out of the face) or the other way round.
    const Positions base_normals = vertex_normals(V, F);
    std::vector<double> snapped;
    double agreement = 0.0;
    for (int i = 0; i < BaseFace::kLandmarkCount; ++i) {
        const auto cp = scan.closest_point(V.row(i).transpose());
        const double d = cp ? cp->t : std::numeric_limits<double>::infinity();
        if (d > options.max_landmark_distance_mm) {
            char buf[64];
            std::snprintf(buf, sizeof buf, "%.1f", d);
            throw_error(ErrorCode::kInvalidArgument, "landmark \"" + face.landmarks[static_cast<std::size_t>(i)].name + "\" is " +
                                                         buf + " mm from the scan surface (limit " +
                                                         std::to_string(static_cast<int>(options.max_landmark_distance_mm)) + " mm)");
        }
        agreement += cp->normal.dot(base_normals.row(i).transpose());
        snapped.push_back(d);
        if (d <= options.landmark_snap_mm) V.row(i) = cp->point.transpose();
    }
    const double orientation = agreement >= 0.0 ? 1.0 : -1.0;
    // A landmark off the surface moves along the base normal onto it; over a hole it stays (flagged).
    const double min_cos = std::cos(options.max_normal_angle_deg * kPi / 180.0);
    for (int i = 0; i < BaseFace::kLandmarkCount; ++i) {
        if (snapped[static_cast<std::size_t>(i)] <= options.landmark_snap_mm) continue;
        const Eigen::Vector3d p = V.row(i).transpose(), n = base_normals.row(i).transpose();
        const auto hit = n.squaredNorm() > 0.5 ? scan.nearest_hit_on_line(p, n, std::max(options.min_ray_bound_mm, 2.0),
                                                                          [&](const SurfacePoint& s) { return orientation * s.normal.dot(n) >= min_cos; })
                                               : std::nullopt;
        if (hit) V.row(i) = hit->point.transpose();
        else result.fallback[static_cast<std::size_t>(i)] = 1;
    }
    LevelReport level0;
    level0.level = 0;
    level0.vertices = static_cast<int>(V.rows());
    level0.triangles = static_cast<int>(F.rows());
    level0.projection_mm = summarise(snapped);
    result.levels.push_back(level0);

    const RefinementPlan& plan = refinement_plan(options.schedule);
    for (int level = 1; level <= options.levels; ++level) {
        const auto scheme = options.schedule[static_cast<std::size_t>(level - 1)];
        const auto& step = plan.steps[static_cast<std::size_t>(level - 1)];
        const int old_count = static_cast<int>(V.rows());
        const Positions before = V;
        V = step.stencil.S * V;
        Eigen::VectorXd step_moves = Eigen::VectorXd::Zero(V.rows());
        step_moves.head(old_count) = (V.topRows(old_count) - before).rowwise().norm();
        F = step.stencil.F;
        result.fallback.resize(static_cast<std::size_t>(V.rows()), 0);
        // Linear steps leave old vertices where they were (already on the scan); Loop moves every vertex.
        std::vector<int> which;
        for (int v = scheme == SubdivisionScheme::kLinear ? old_count : 0; v < V.rows(); ++v) which.push_back(v);
        LevelReport report = project(scan, V, step, which, step_moves, orientation, options, result.fallback);
        report.level = level;
        report.vertices = static_cast<int>(V.rows());
        report.triangles = static_cast<int>(F.rows());
        result.levels.push_back(report);
    }
    result.mesh.V = std::move(V);
    result.mesh.F = std::move(F);
    return result;
}

CorrespondenceResult correspond(const Mesh& scan, const Positions& landmarks, const CorrespondenceOptions& options) {
    validate_mesh(scan, "scan");
    const SurfaceQuery query(scan.V, scan.F);
    return correspond(query, landmarks, options);
}

}  // namespace facestation::processing
