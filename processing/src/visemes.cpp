// The artificial viseme head: OpenMesh quadric decimation of the ICT face region, poses from recipes,
// and the correspondence of every pose (visemes.h).
#include "facestation/processing/visemes.h"

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "facestation/core/error.h"
#include "speech_data.h"

namespace facestation::processing {

std::vector<PoseRecipe> parse_pose_recipes(std::string_view text) {
    const auto j = nlohmann::json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("poses") || !j["poses"].is_object())
        throw_error(ErrorCode::kInvalidArgument, "viseme recipes: expected {\"poses\": {name: {shape: weight}}}");
    std::vector<PoseRecipe> out;
    for (const auto& [pose, shapes] : j["poses"].items()) {
        if (!shapes.is_object()) throw_error(ErrorCode::kInvalidArgument, "viseme recipes: " + pose + " is not an object");
        PoseRecipe r;
        r.pose = pose;
        for (const auto& [shape, w] : shapes.items()) {
            if (!w.is_number() || !(w.get<double>() >= -1.0 && w.get<double>() <= 1.5))
                throw_error(ErrorCode::kInvalidArgument, "viseme recipes: " + pose + "." + shape + " must be a number in -1..1.5");
            r.shapes.emplace_back(shape, w.get<double>());
        }
        out.push_back(std::move(r));
    }
    return out;
}

const std::vector<PoseRecipe>& default_viseme_recipes() {
    static const std::vector<PoseRecipe> r = parse_pose_recipes(detail::kVisemeRecipes);
    return r;
}

Eigen::VectorXd recipe_weights(const FaceModel& model, const PoseRecipe& recipe) {
    Eigen::VectorXd w = Eigen::VectorXd::Zero(model.expression_count());
    for (const auto& [shape, weight] : recipe.shapes) {
        const auto one = model.expression_index(shape);
        const auto l = model.expression_index(shape + "_L"), r = model.expression_index(shape + "_R");
        if (one) w(*one) += weight;
        else if (l && r) {
            w(*l) += weight;
            w(*r) += weight;
        } else {
            throw_error(ErrorCode::kInvalidArgument, "pose " + recipe.pose + ": the face model has no expression shape '" + shape + "'");
        }
    }
    return w;
}

namespace {
using OmMesh = OpenMesh::TriMesh_ArrayKernelT<>;
}

ArtificialHead build_artificial_head(const FaceModel& model, const std::vector<int>& landmark_model_vertices,
                                     const ArtificialHeadOptions& options) {
    const IndexRange range = FaceModel::kFaceVertices;
    if (options.target_vertices < 500 || options.target_vertices > 9000)
        throw_error(ErrorCode::kInvalidArgument, "artificial head: target of " + std::to_string(options.target_vertices) +
                                                     " vertices is outside 500..9,000");
    for (const int id : landmark_model_vertices)
        if (id < range.begin || id >= range.end)
            throw_error(ErrorCode::kInvalidArgument, "artificial head: landmark vertex " + std::to_string(id) + " is outside the face region");

    const Triangles F = model.triangles_of(FaceModel::kFacePolygons, range);
    OmMesh m;
    std::vector<OmMesh::VertexHandle> vh(static_cast<std::size_t>(range.size()));
    for (int i = 0; i < range.size(); ++i) {
        const auto p = model.neutral.row(range.begin + i);
        vh[static_cast<std::size_t>(i)] = m.add_vertex(OmMesh::Point(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())));
    }
    for (Eigen::Index f = 0; f < F.rows(); ++f)
        m.add_face(vh[static_cast<std::size_t>(F(f, 0))], vh[static_cast<std::size_t>(F(f, 1))], vh[static_cast<std::size_t>(F(f, 2))]);
    OpenMesh::VPropHandleT<int> source;
    m.add_property(source);
    for (int i = 0; i < range.size(); ++i) m.property(source, vh[static_cast<std::size_t>(i)]) = range.begin + i;
    m.request_vertex_status();
    m.request_edge_status();
    m.request_face_status();
    m.request_face_normals();
    m.update_face_normals();
    // Landmark vertices are locked: they survive, so the known correspondence carries over exactly.
    for (const int id : landmark_model_vertices) m.status(vh[static_cast<std::size_t>(id - range.begin)]).set_locked(true);
    // Isolated vertices (none in the face region's polygons, or dropped as non-manifold) are removed first
    // so that the target counts surface vertices.
    for (auto v : m.vertices())
        if (m.is_isolated(v)) m.delete_vertex(v, false);
    m.garbage_collection();

    OpenMesh::Decimater::DecimaterT<OmMesh> dec(m);
    OpenMesh::Decimater::ModQuadricT<OmMesh>::Handle quadric;
    OpenMesh::Decimater::ModNormalFlippingT<OmMesh>::Handle flipping;
    dec.add(quadric);
    dec.add(flipping);
    dec.module(quadric).unset_max_err();
    if (!dec.initialize()) throw_error(ErrorCode::kInternal, "artificial head: OpenMesh's decimater did not initialise");
    dec.decimate_to(static_cast<std::size_t>(options.target_vertices));
    m.garbage_collection();

    ArtificialHead head;
    const auto nv = static_cast<Eigen::Index>(m.n_vertices());
    head.mesh.V.resize(nv, 3);
    head.model_vertex.resize(static_cast<std::size_t>(nv));
    std::vector<int> head_of_model(static_cast<std::size_t>(range.end), -1);
    for (auto v : m.vertices()) {
        const int id = m.property(source, v);
        head.model_vertex[static_cast<std::size_t>(v.idx())] = id;
        head_of_model[static_cast<std::size_t>(id)] = v.idx();
        // The decimater collapses halfedges onto surviving vertices without moving them, so every head
        // vertex is exactly an ICT vertex: poses are the model's own positions at those vertices.
        head.mesh.V.row(v.idx()) = model.neutral.row(id);
    }
    head.mesh.F.resize(static_cast<Eigen::Index>(m.n_faces()), 3);
    for (auto f : m.faces()) {
        int k = 0;
        for (auto v : m.fv_range(f)) head.mesh.F(f.idx(), k++) = v.idx();
    }
    for (const int id : landmark_model_vertices) {
        const int h = head_of_model[static_cast<std::size_t>(id)];
        if (h < 0) throw_error(ErrorCode::kInternal, "artificial head: landmark vertex " + std::to_string(id) + " did not survive the decimation");
        head.landmark_vertex.push_back(h);
    }
    const Eigen::VectorXd no_identity;
    for (const auto& recipe : options.recipes) {
        const Positions all = model.evaluate(no_identity, recipe_weights(model, recipe), range);
        Positions p(nv, 3);
        for (Eigen::Index i = 0; i < nv; ++i) p.row(i) = all.row(head.model_vertex[static_cast<std::size_t>(i)] - range.begin);
        head.poses.push_back(recipe.pose);
        head.pose_vertices.push_back(std::move(p));
    }
    return head;
}

Positions head_landmarks(const ArtificialHead& head, int pose) {
    const Positions& V = pose < 0 ? head.mesh.V : head.pose_vertices.at(static_cast<std::size_t>(pose));
    Positions out(static_cast<Eigen::Index>(head.landmark_vertex.size()), 3);
    for (std::size_t i = 0; i < head.landmark_vertex.size(); ++i) out.row(static_cast<Eigen::Index>(i)) = V.row(head.landmark_vertex[i]);
    return out;
}

VisemeSet correspond_artificial_head(const ArtificialHead& head, const CorrespondenceOptions& options) {
    VisemeSet set;
    set.head_vertices = static_cast<int>(head.mesh.V.rows());
    set.head_triangles = static_cast<int>(head.mesh.F.rows());
    set.neutral = correspond(head.mesh, head_landmarks(head), options).mesh;
    set.basis.neutral = set.neutral.V;
    for (std::size_t p = 0; p < head.poses.size(); ++p) {
        Mesh posed = head.mesh;
        posed.V = head.pose_vertices[p];
        const Mesh c = correspond(posed, head_landmarks(head, static_cast<int>(p)), options).mesh;
        set.basis.names.push_back(head.poses[p]);
        set.basis.displacements.push_back(c.V - set.neutral.V);
    }
    validate_pose_basis(set.basis);
    return set;
}

}  // namespace facestation::processing
