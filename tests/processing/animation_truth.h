// Ground truth for the animation tests: simulated people (sim::make_person) in the 9,648-vertex
// correspondence, exactly. The model's mean neutral face area is corresponded once with its true
// landmarks; each corresponded vertex is pinned to a material point of the model's face triangles
// (triangle + barycentric weights); evaluating those points on any person in any pose gives that
// person's corresponded mesh with no correspondence error, so a transfer is judged against the
// target's own expression and nothing else.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/processing/animation.h"
#include "facestation/processing/correspondence.h"
#include "facestation/processing/face_model.h"
#include "facestation/processing/surface_query.h"
#include "facestation/sim/expression_recipes.h"
#include "facestation/sim/ict_landmarks.h"
#include "facestation/sim/person.h"

namespace facestation::testing {

struct MaterialPoints {
    Triangles F;     // the model's face-area triangles
    Eigen::VectorXi triangle;  // per corresponded vertex
    Positions w;     // per corresponded vertex: barycentric weights on the triangle's corners

    Positions at(const Positions& ict_vertices) const {
        Positions out(triangle.size(), 3);
        for (Eigen::Index i = 0; i < triangle.size(); ++i) {
            const int t = triangle(i);
            out.row(i) = w(i, 0) * ict_vertices.row(F(t, 0)) + w(i, 1) * ict_vertices.row(F(t, 1)) +
                         w(i, 2) * ict_vertices.row(F(t, 2));
        }
        return out;
    }
};

inline const MaterialPoints& material_points(const processing::FaceModel& model) {
    static const MaterialPoints mp = [&] {
        MaterialPoints m;
        Eigen::Index n = 0;
        while (n < model.triangles.rows() &&
               model.triangle_polygon[static_cast<std::size_t>(n)] < processing::FaceModel::kFacePolygons.end)
            ++n;
        m.F = model.triangles.topRows(n);
        Mesh face;
        face.V = model.neutral.topRows(processing::FaceModel::kFaceVertices.end);
        face.F = m.F;
        const processing::SurfaceQuery surface(face.V, face.F);
        const auto c = processing::correspond(surface, sim::true_landmarks(model.neutral));
        m.triangle.resize(c.mesh.V.rows());
        m.w.resize(c.mesh.V.rows(), 3);
        for (Eigen::Index i = 0; i < c.mesh.V.rows(); ++i) {
            const auto hit = surface.closest_point(c.mesh.V.row(i).transpose());
            m.triangle(i) = hit->triangle;
            m.w.row(i) << 1.0 - hit->barycentric.x() - hit->barycentric.y(), hit->barycentric.x(), hit->barycentric.y();
        }
        return m;
    }();
    return mp;
}

// The expression poses (neutral excluded), in sim order, and their names.
inline std::vector<Pose> expression_poses() {
    return {sim::kAllPoses.begin() + 1, sim::kAllPoses.end()};
}

// One simulated person in the correspondence (model frame, mm): the basis from their true poses
// (displacements = pose - neutral, exact) and the pose meshes themselves.
struct SimSubject {
    sim::Person person;
    processing::PoseBasis basis;
    std::vector<Positions> poses;  // per basis name: the true corresponded mesh of the pose
};

inline SimSubject make_subject(const processing::FaceModel& model, std::uint64_t seed,
                               const sim::PersonOptions& options = {}) {
    const MaterialPoints& mp = material_points(model);
    SimSubject s;
    s.person = sim::make_person(model, seed, options);
    s.basis.neutral = mp.at(sim::person_vertices(model, s.person, Eigen::VectorXd()));
    for (const Pose pose : expression_poses()) {
        const Positions V =
            mp.at(sim::person_vertices(model, s.person, s.person.style.pose_weights[sim::seed_index(pose)]));
        s.basis.names.emplace_back(pose_name(pose));
        s.basis.displacements.push_back(V - s.basis.neutral);
        s.poses.push_back(V);
    }
    return s;
}

inline Positions moved(const Eigen::Isometry3d& T, const Positions& V) {
    Positions out = V * T.linear().transpose();
    out.rowwise() += T.translation().transpose();
    return out;
}

}  // namespace facestation::testing
