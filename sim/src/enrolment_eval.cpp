// evaluate_enrolment(): the figures of enrolment_eval.h, against the truth records.
#include "facestation/sim/enrolment_eval.h"

#include "facestation/core/error.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/correspondence.h"
#include "facestation/processing/face_regions.h"
#include "facestation/processing/pose_alignment.h"
#include "facestation/processing/rigid_alignment.h"
#include "facestation/sim/correspondence_eval.h"

namespace facestation::sim {
namespace {

nlohmann::json figure(const DistanceStats& s) { return {{"mean", s.mean}, {"p95", s.p95}, {"max", s.max}, {"count", s.count}}; }

// |A - B| per vertex, summarised per processing face region (FaceRegion order).
std::vector<DistanceStats> region_errors(const Positions& A, const Positions& B) {
    std::vector<std::vector<double>> e(processing::kFaceRegionCount);
    if (A.rows() != processing::kTableOne[4].vertices) return {};
    const auto& regions = processing::vertex_regions(4);
    for (Eigen::Index i = 0; i < A.rows(); ++i) e[static_cast<std::size_t>(regions[static_cast<std::size_t>(i)])].push_back((A.row(i) - B.row(i)).norm());
    std::vector<DistanceStats> out;
    for (auto& v : e) out.push_back(summarise(std::move(v)));
    return out;
}

template <typename F>
nlohmann::json figure_of(const std::vector<PoseFigures>& poses, F value) {
    std::vector<double> v;
    for (const auto& p : poses) v.push_back(value(p));
    return figure(summarise(v));
}

// The per-vertex matrix errors pooled per region as the mean of the poses' means and p95s.
nlohmann::json matrix_error_json(const std::vector<PoseFigures>& poses) {
    nlohmann::json per_region = nlohmann::json::object();
    for (int r = 0; r < processing::kFaceRegionCount; ++r) {
        const auto at = [r](const std::vector<DistanceStats>& v) { return v.empty() ? DistanceStats{} : v[static_cast<std::size_t>(r)]; };
        const auto mean_of = [&](auto value) {
            double sum = 0.0;
            for (const auto& p : poses) sum += value(p);
            return poses.empty() ? 0.0 : sum / static_cast<double>(poses.size());
        };
        per_region[std::string(processing::face_region_name(static_cast<processing::FaceRegion>(r)))] = {
            {"stored", {{"mean", mean_of([&](const PoseFigures& p) { return at(p.matrix_per_region).mean; })},
                        {"p95", mean_of([&](const PoseFigures& p) { return at(p.matrix_per_region).p95; })}}},
            {"raw", {{"mean", mean_of([&](const PoseFigures& p) { return at(p.raw_matrix_per_region).mean; })},
                     {"p95", mean_of([&](const PoseFigures& p) { return at(p.raw_matrix_per_region).p95; })}}}};
    }
    return {{"per_region", per_region}, {"note", "per region: the mean over the poses of each pose's per-vertex mean and p95"}};
}

// Counts over poses: mean and max.
nlohmann::json count_figure(const std::vector<PoseFigures>& poses, int (*value)(const PoseFigures&)) {
    double sum = 0.0;
    int max = 0;
    for (const auto& p : poses) {
        sum += value(p);
        max = std::max(max, value(p));
    }
    return {{"mean", poses.empty() ? 0.0 : sum / static_cast<double>(poses.size())}, {"max", max}};
}

nlohmann::json mesh_quality_json(const std::vector<PoseFigures>& poses, const std::vector<std::string>& names) {
    const auto block = [](const std::vector<PoseFigures>& sel) {
        return nlohmann::json{
            {"folded", count_figure(sel, [](const PoseFigures& p) { return p.quality.folded; })},
            {"raw_folded", count_figure(sel, [](const PoseFigures& p) { return p.raw_quality.folded; })},
            {"truth_folded", count_figure(sel, [](const PoseFigures& p) { return p.truth_quality.folded; })},
            {"collapsed", count_figure(sel, [](const PoseFigures& p) { return p.quality.collapsed; })},
            {"raw_collapsed", count_figure(sel, [](const PoseFigures& p) { return p.raw_quality.collapsed; })},
            {"truth_collapsed", count_figure(sel, [](const PoseFigures& p) { return p.truth_quality.collapsed; })},
            {"worst_over_truth", count_figure(sel, [](const PoseFigures& p) { return p.quality.folded - p.truth_quality.folded; })["max"]}};
    };
    nlohmann::json j = block(poses);
    nlohmann::json per_pose = nlohmann::json::object();
    for (const auto& name : names) {
        std::vector<PoseFigures> sel;
        for (const auto& p : poses)
            if (p.pose == name) sel.push_back(p);
        per_pose[name] = block(sel);
    }
    nlohmann::json per_region = nlohmann::json::object();
    for (int r = 0; r < processing::kFaceRegionCount; ++r) {
        double stored = 0, raw = 0, truth = 0;
        for (const auto& p : poses) {
            stored += p.quality.per_region[static_cast<std::size_t>(r)].folded;
            raw += p.raw_quality.per_region[static_cast<std::size_t>(r)].folded;
            truth += p.truth_quality.per_region[static_cast<std::size_t>(r)].folded;
        }
        const double n = poses.empty() ? 1.0 : static_cast<double>(poses.size());
        per_region[std::string(processing::face_region_name(static_cast<processing::FaceRegion>(r)))] = {
            {"folded", stored / n}, {"raw_folded", raw / n}, {"truth_folded", truth / n}};
    }
    j["per_pose"] = per_pose;
    j["per_region"] = per_region;
    j["note"] = "triangles of 18,944 per pose turned over (> 90 deg) or collapsed (< 10 % area) against the neutral; truth: the true skin motion at the corresponded vertices";
    return j;
}

}  // namespace

AlignmentError alignment_error(const ScanTruthRecord& neutral, const ScanTruthRecord& expression, const Eigen::Isometry3d& alignment,
                               const Eigen::Vector3d& tip) {
    // The true rigid motion from the expression scan's frame to the neutral's, at mid-sweep.
    const Eigen::Isometry3d truth = neutral.camera.pose_at_row(0.5 * neutral.camera.height) *
                                    expression.camera.pose_at_row(0.5 * expression.camera.height).inverse();
    const Eigen::Isometry3d error = alignment * truth.inverse();
    return {processing::rotation_angle_deg(error), (error * tip - tip).norm()};
}

EnrolmentEvaluation evaluate_enrolment(const processing::FaceModel& model, const std::vector<SubjectEvalInput>& subjects) {
    EnrolmentEvaluation out;
    const int nose = *processing::base_face().index_of("nose_tip");
    for (const auto& s : subjects) {
        ++out.subjects;
        const Positions neutral_face = record_face_vertices(model, s.neutral_truth);
        for (Eigen::Index i = 0; i < s.neutral_landmarks.rows() && i < s.neutral_truth.landmarks.rows(); ++i)
            out.landmark_errors_mm.push_back((s.neutral_landmarks.row(i) - s.neutral_truth.landmarks.row(i)).norm());
        std::vector<Positions> faces;
        faces.reserve(s.poses.size());
        std::vector<PoseTruthInput> truth_inputs;
        for (const auto& p : s.poses) {
            if (p.corresponded.rows() != s.neutral_corresponded.rows() || p.displacement.rows() != s.neutral_corresponded.rows())
                throw_error(ErrorCode::kInvalidArgument, "evaluation: " + s.subject + " " + p.pose + ": meshes differ in vertex count");
            faces.push_back(record_face_vertices(model, p.truth));
        }
        for (std::size_t k = 0; k < s.poses.size(); ++k) truth_inputs.push_back({&s.poses[k].truth, &faces[k], &s.poses[k].corresponded});
        const auto truths = evaluate_subject_poses(model, s.neutral_truth, neutral_face, s.neutral_corresponded, truth_inputs);
        for (std::size_t k = 0; k < s.poses.size(); ++k) {
            const auto& p = s.poses[k];
            PoseFigures f;
            f.subject = s.subject;
            f.pose = p.pose;
            const auto& corr = truths[k].correspondence;
            f.correspondence = corr.overall;
            f.correspondence_per_region = corr.per_region;
            out.correspondence_errors_mm.insert(out.correspondence_errors_mm.end(), corr.error_mm.begin(), corr.error_mm.end());
            out.correspondence_regions.insert(out.correspondence_regions.end(), corr.region.begin(), corr.region.end());
            const Eigen::Vector3d tip = s.neutral_corresponded.row(nose).transpose();
            const AlignmentError stored = alignment_error(s.neutral_truth, p.truth, p.alignment, tip);
            f.rotation_deg = stored.rotation_deg;
            f.translation_mm = stored.translation_mm;
            const AlignmentError whole = alignment_error(s.neutral_truth, p.truth, p.whole_face_alignment, tip);
            f.whole_face_rotation_deg = whole.rotation_deg;
            f.whole_face_translation_mm = whole.translation_mm;
            const Positions& D = truths[k].true_displacement;
            f.matrix_rms_mm = std::sqrt((p.displacement - D).rowwise().squaredNorm().mean());
            const Positions naive = p.corresponded - s.neutral_corresponded;
            f.naive_matrix_rms_mm = std::sqrt((naive - D).rowwise().squaredNorm().mean());
            const Positions raw = processing::displacement_matrix(p.corresponded, s.neutral_corresponded, p.alignment);
            f.raw_matrix_rms_mm = std::sqrt((raw - D).rowwise().squaredNorm().mean());
            f.matrix_per_region = region_errors(p.displacement, D);
            f.raw_matrix_per_region = region_errors(raw, D);
            if (s.neutral_corresponded.rows() == processing::kTableOne[4].vertices) {
                const Triangles& F = processing::corresponded_triangles();
                const Positions& N = s.neutral_corresponded;
                f.quality = processing::measure_mesh_quality(N, N + p.displacement, F);
                f.raw_quality = processing::measure_mesh_quality(N, N + raw, F);
                f.truth_quality = processing::measure_mesh_quality(N, N + D, F);
            }
            for (Eigen::Index i = 0; i < p.landmarks.rows() && i < p.truth.landmarks.rows(); ++i)
                out.landmark_errors_mm.push_back((p.landmarks.row(i) - p.truth.landmarks.row(i)).norm());
            out.poses.push_back(std::move(f));
        }
    }
    return out;
}

nlohmann::json EnrolmentEvaluation::to_json() const {
    nlohmann::json j;
    j["subjects"] = subjects;
    j["poses_evaluated"] = poses.size();
    nlohmann::json corr = figure(summarise(correspondence_errors_mm));
    nlohmann::json per_pose = nlohmann::json::object(), per_region = nlohmann::json::object();
    std::vector<std::string> names;
    for (const auto& p : poses)
        if (std::find(names.begin(), names.end(), p.pose) == names.end()) names.push_back(p.pose);
    std::vector<std::vector<double>> by_region(face_regions().size());
    for (std::size_t i = 0; i < correspondence_errors_mm.size(); ++i)
        by_region[static_cast<std::size_t>(correspondence_regions[i])].push_back(correspondence_errors_mm[i]);
    for (std::size_t r = 0; r < face_regions().size(); ++r) per_region[face_regions()[r]] = figure(summarise(by_region[r]));
    nlohmann::json alignment_per_pose = nlohmann::json::object(), matrix_per_pose = nlohmann::json::object();
    for (const auto& name : names) {
        std::vector<PoseFigures> sel;
        for (const auto& p : poses)
            if (p.pose == name) sel.push_back(p);
        per_pose[name] = figure_of(sel, [](const PoseFigures& p) { return p.correspondence.mean; });
        alignment_per_pose[name] = {{"rotation_deg", figure_of(sel, [](const PoseFigures& p) { return p.rotation_deg; })},
                                    {"translation_mm", figure_of(sel, [](const PoseFigures& p) { return p.translation_mm; })}};
        matrix_per_pose[name] = figure_of(sel, [](const PoseFigures& p) { return p.matrix_rms_mm; });
    }
    nlohmann::json per_subject = nlohmann::json::object();
    std::vector<std::string> subject_names;
    for (const auto& p : poses)
        if (std::find(subject_names.begin(), subject_names.end(), p.subject) == subject_names.end()) subject_names.push_back(p.subject);
    for (const auto& name : subject_names) {
        std::vector<PoseFigures> sel;
        for (const auto& p : poses)
            if (p.subject == name) sel.push_back(p);
        per_subject[name] = {{"correspondence_mm", figure_of(sel, [](const PoseFigures& p) { return p.correspondence.mean; })},
                             {"rotation_deg", figure_of(sel, [](const PoseFigures& p) { return p.rotation_deg; })},
                             {"translation_mm", figure_of(sel, [](const PoseFigures& p) { return p.translation_mm; })},
                             {"matrix_rms_mm", figure_of(sel, [](const PoseFigures& p) { return p.matrix_rms_mm; })},
                             {"naive_matrix_rms_mm", figure_of(sel, [](const PoseFigures& p) { return p.naive_matrix_rms_mm; })}};
    }
    j["per_subject"] = per_subject;
    corr["per_pose"] = per_pose;
    corr["per_region"] = per_region;
    j["correspondence_mm"] = corr;
    j["alignment"] = {
        {"rotation_deg", figure_of(poses, [](const PoseFigures& p) { return p.rotation_deg; })},
        {"translation_mm", figure_of(poses, [](const PoseFigures& p) { return p.translation_mm; })},
        {"whole_face",
         {{"method", "the same robust point-to-plane ICP on all 9,648 vertices"},
          {"rotation_deg", figure_of(poses, [](const PoseFigures& p) { return p.whole_face_rotation_deg; })},
          {"translation_mm", figure_of(poses, [](const PoseFigures& p) { return p.whole_face_translation_mm; })}}},
        {"per_pose", alignment_per_pose}};
    nlohmann::json matrix = figure_of(poses, [](const PoseFigures& p) { return p.matrix_rms_mm; });
    matrix["naive"] = figure_of(poses, [](const PoseFigures& p) { return p.naive_matrix_rms_mm; });
    matrix["raw"] = figure_of(poses, [](const PoseFigures& p) { return p.raw_matrix_rms_mm; });
    matrix["per_pose"] = matrix_per_pose;
    j["matrix_rms_mm"] = matrix;
    j["matrix_error_mm"] = matrix_error_json(poses);
    j["mesh_quality"] = mesh_quality_json(poses, names);
    j["landmark_mm"] = figure(summarise(landmark_errors_mm));
    return j;
}

}  // namespace facestation::sim
