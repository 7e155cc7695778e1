// evaluate_correspondence() and the nearest-point baseline: material points through the model's
// triangles (closest point on the true neutral surface -> triangle + barycentric -> the same point on
// the true expression surface). Regions: the base-face landmark nearest to the point's rest position.
#include "facestation/sim/correspondence_eval.h"
#include "facestation/sim/enrolment_eval.h"

#include "facestation/core/error.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/surface_query.h"
#include "facestation/sim/ict_landmarks.h"

namespace facestation::sim {

namespace {

int region_of_landmark(const std::string& name) {
    auto starts = [&](const char* p) { return name.rfind(p, 0) == 0; };
    if (starts("forehead") || starts("temple")) return 0;
    if (starts("brow")) return 1;
    if (starts("eye")) return 2;
    if (starts("nose") || starts("subnasale")) return 3;
    if (starts("cheek")) return 4;
    if (starts("lip")) return 5;
    return 6;  // chin, jaw
}

struct Evaluator {
    const processing::FaceModel& model;
    Triangles F;  // face-area triangles (the first rows of model.triangles)
    Positions rest_landmarks;

    explicit Evaluator(const processing::FaceModel& m) : model(m) {
        Eigen::Index n = 0;
        while (n < m.triangles.rows() && m.triangle_polygon[static_cast<std::size_t>(n)] < processing::FaceModel::kFacePolygons.end) ++n;
        F = m.triangles.topRows(n);
        rest_landmarks = true_landmarks(m.neutral);
    }

    struct Material {
        int triangle;
        Eigen::Vector3d w;
        int region;
    };
    Material material(const processing::SurfaceQuery& neutral_surface, const Eigen::Vector3d& p_model) const {
        const auto hit = neutral_surface.closest_point(p_model);
        Material m{hit->triangle, {1 - hit->barycentric.x() - hit->barycentric.y(), hit->barycentric.x(), hit->barycentric.y()}, 6};
        const Eigen::Vector3d rest = at(model.neutral, m);
        Eigen::Index best = 0;
        (rest_landmarks.rowwise() - rest.transpose()).rowwise().squaredNorm().minCoeff(&best);
        m.region = region_of_landmark(processing::base_face().landmarks[static_cast<std::size_t>(best)].name);
        return m;
    }
    Eigen::Vector3d at(const Positions& V, const Material& m) const {
        return m.w(0) * V.row(F(m.triangle, 0)).transpose() + m.w(1) * V.row(F(m.triangle, 1)).transpose() + m.w(2) * V.row(F(m.triangle, 2)).transpose();
    }
};

void check(const EvalTruth& t) {
    if (!t.scan || !t.face_vertices || t.face_vertices->rows() < processing::FaceModel::kFaceVertices.end)
        throw_error(ErrorCode::kInvalidArgument, "evaluation: scan truth or face vertices missing");
}

CorrespondenceEvaluation summarise_errors(std::vector<double> err, std::vector<int> region) {
    CorrespondenceEvaluation e;
    e.overall = summarise(err);
    for (std::size_t r = 0; r < face_regions().size(); ++r) {
        std::vector<double> sel;
        for (std::size_t i = 0; i < err.size(); ++i)
            if (region[i] == static_cast<int>(r)) sel.push_back(err[i]);
        e.per_region.push_back(summarise(sel));
    }
    e.error_mm = std::move(err);
    e.region = std::move(region);
    return e;
}

template <typename Landing>
CorrespondenceEvaluation evaluate(const processing::FaceModel& model, const EvalTruth& neutral, const EvalTruth& expression,
                                  const Positions& neutral_V, const Landing& landing) {
    check(neutral);
    check(expression);
    const Evaluator ev(model);
    const processing::SurfaceQuery neutral_surface(neutral.face_vertices->topRows(processing::FaceModel::kFaceVertices.end), ev.F);
    std::vector<double> err(static_cast<std::size_t>(neutral_V.rows()));
    std::vector<int> region(err.size());
    for (Eigen::Index i = 0; i < neutral_V.rows(); ++i) {
        const Eigen::Vector3d p_model = neutral.scan->to_model(neutral_V.row(i).transpose());
        const auto m = ev.material(neutral_surface, p_model);
        const Eigen::Vector3d truth = ev.at(*expression.face_vertices, m);
        err[static_cast<std::size_t>(i)] = (expression.scan->to_model(landing(i, p_model)) - truth).norm();
        region[static_cast<std::size_t>(i)] = m.region;
    }
    return summarise_errors(std::move(err), std::move(region));
}

}  // namespace

const std::vector<std::string>& face_regions() {
    static const std::vector<std::string> kRegions{"forehead", "brows", "eyes", "nose", "cheeks", "mouth", "jaw"};
    return kRegions;
}

CorrespondenceEvaluation evaluate_correspondence(const processing::FaceModel& model, const EvalTruth& neutral,
                                                 const EvalTruth& expression, const Positions& neutral_V,
                                                 const Positions& expression_V) {
    if (neutral_V.rows() != expression_V.rows())
        throw_error(ErrorCode::kInvalidArgument, "evaluation: corresponded meshes differ in vertex count");
    return evaluate(model, neutral, expression, neutral_V,
                    [&](Eigen::Index i, const Eigen::Vector3d&) -> Eigen::Vector3d { return expression_V.row(i).transpose(); });
}

CorrespondenceEvaluation evaluate_nearest_point_baseline(const processing::FaceModel& model, const EvalTruth& neutral,
                                                         const EvalTruth& expression, const Positions& neutral_V,
                                                         const Mesh& expression_scan) {
    const processing::SurfaceQuery scan(expression_scan.V, expression_scan.F);
    return evaluate(model, neutral, expression, neutral_V, [&](Eigen::Index, const Eigen::Vector3d& p_model) -> Eigen::Vector3d {
        return scan.closest_point(expression.scan->to_scanner(p_model))->point;
    });
}

}  // namespace facestation::sim

namespace facestation::sim {

std::vector<SubjectPoseTruth> evaluate_subject_poses(const processing::FaceModel& model, const ScanTruthRecord& neutral,
                                                     const Positions& neutral_face, const Positions& neutral_V,
                                                     const std::vector<PoseTruthInput>& poses) {
    const Evaluator ev(model);
    const processing::SurfaceQuery neutral_surface(neutral_face.topRows(processing::FaceModel::kFaceVertices.end), ev.F);
    // The material point of every corresponded neutral vertex, found once for all the poses.
    std::vector<Evaluator::Material> material;
    material.reserve(static_cast<std::size_t>(neutral_V.rows()));
    for (Eigen::Index i = 0; i < neutral_V.rows(); ++i)
        material.push_back(ev.material(neutral_surface, neutral.camera.to_model(neutral_V.row(i).transpose())));
    const Eigen::Isometry3d mid = neutral.camera.pose_at_row(0.5 * neutral.camera.height);
    std::vector<SubjectPoseTruth> out;
    for (const auto& p : poses) {
        if (!p.truth || !p.face || !p.corresponded || p.corresponded->rows() != neutral_V.rows())
            throw_error(ErrorCode::kInvalidArgument, "evaluation: a pose's truth or mesh is missing or of another size");
        SubjectPoseTruth r;
        std::vector<double> err(material.size());
        std::vector<int> region(material.size());
        r.true_displacement.resize(neutral_V.rows(), 3);
        for (std::size_t i = 0; i < material.size(); ++i) {
            const Eigen::Vector3d truth = ev.at(*p.face, material[i]);
            const auto row = static_cast<Eigen::Index>(i);
            err[i] = (p.truth->camera.to_model(p.corresponded->row(row).transpose()) - truth).norm();
            region[i] = material[i].region;
            r.true_displacement.row(row) = (mid.linear() * (truth - ev.at(neutral_face, material[i]))).transpose();
        }
        r.correspondence = summarise_errors(std::move(err), std::move(region));
        out.push_back(std::move(r));
    }
    return out;
}

Positions true_displacements(const processing::FaceModel& model, const ScanTruthRecord& neutral, const Positions& neutral_face,
                             const Positions& expression_face, const Positions& neutral_V) {
    const Evaluator ev(model);
    const processing::SurfaceQuery neutral_surface(neutral_face.topRows(processing::FaceModel::kFaceVertices.end), ev.F);
    const Eigen::Isometry3d mid = neutral.camera.pose_at_row(0.5 * neutral.camera.height);
    Positions D(neutral_V.rows(), 3);
    for (Eigen::Index i = 0; i < neutral_V.rows(); ++i) {
        const auto m = ev.material(neutral_surface, neutral.camera.to_model(neutral_V.row(i).transpose()));
        D.row(i) = (mid.linear() * (ev.at(expression_face, m) - ev.at(neutral_face, m))).transpose();
    }
    return D;
}

}  // namespace facestation::sim
