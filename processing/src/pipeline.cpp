// process_subject() and its two halves: the stages of pipeline.h, timed.
#include "facestation/processing/pipeline.h"

#include "facestation/processing/texture_coordinates.h"

#include <chrono>

#include "facestation/core/error.h"
#include "facestation/core/pose.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/face_regions.h"

namespace facestation::processing {
namespace {

double ms_since(std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

StageTimes& StageTimes::operator+=(const StageTimes& o) {
    mesh_ms += o.mesh_ms;
    correspondence_ms += o.correspondence_ms;
    alignment_ms += o.alignment_ms;
    displacement_ms += o.displacement_ms;
    refinement_ms += o.refinement_ms;
    return *this;
}

CorrespondedScan correspond_scan(const PoseScan& scan, const PipelineOptions& options) {
    const auto start = std::chrono::steady_clock::now();
    ScanMesh raw = mesh_from_range_image(scan.range, scan.colour ? &*scan.colour : nullptr, options.mesh);
    const double mesh_ms = ms_since(start);
    CorrespondedScan out = correspond_scan(scan, std::move(raw), options);
    out.times.mesh_ms = mesh_ms;
    return out;
}

CorrespondedScan correspond_scan(const PoseScan& scan, ScanMesh raw, const PipelineOptions& options) {
    if (scan.landmarks.rows() != BaseFace::kLandmarkCount)
        throw_error(ErrorCode::kInvalidArgument, "pipeline: " + scan.pose + " has " + std::to_string(scan.landmarks.rows()) +
                                                     " landmarks, the base face needs 48");
    CorrespondedScan out;
    out.pose = scan.pose;
    out.raw = std::move(raw);
    // Only the photometric refinement reads it later; an image per capture is 0.9 MB held for nothing otherwise.
    if (refine_method_uses_colour(options.refine)) out.colour = scan.colour;
    const auto start = std::chrono::steady_clock::now();
    out.correspondence = correspond(out.raw.mesh, scan.landmarks, options.correspondence);
    // The uv that textures the corresponded mesh, stored with it: each vertex projected through the
    // scanner's camera (texture_coordinates.h).
    if (out.raw.mesh.uv.rows() == out.raw.mesh.V.rows() && out.raw.mesh.V.rows() > 0)
        out.correspondence.mesh.uv = texture_coordinates(scan_camera(scan.range), scan.range, out.raw.mesh, out.correspondence.mesh.V);
    out.times.correspondence_ms = ms_since(start);
    out.quality = check_scan(scan.range, out.raw, out.correspondence, options.quality);
    if (options.correspondence.levels == 4) {
        // Eyes closed is judged against the neutral (relate_to_neutral): open eyes differ between people.
        const QualityReport eyes = scan.pose == pose_name(Pose::kEyesClosed) ? QualityReport{} : check_eyes(scan.pose, out.correspondence.mesh.V, options.quality);
        out.quality.checks.insert(out.quality.checks.end(), eyes.checks.begin(), eyes.checks.end());
    }
    return out;
}

void refine_correspondence(CorrespondedScan& expression, const CorrespondedScan& neutral, const PipelineOptions& options) {
    if (options.refine == RefineMethod::kNone || is_neutral(expression.pose)) return;
    const bool nicp = options.refine == RefineMethod::kNicp || options.refine == RefineMethod::kBoth;
    const bool flow = refine_method_uses_colour(options.refine);
    if (flow) {
        validate_photometric_options(options.photometric);
        if (!expression.colour || !neutral.colour || expression.raw.mesh.uv.rows() != expression.raw.mesh.V.rows() ||
            neutral.raw.mesh.uv.rows() != neutral.raw.mesh.V.rows())
            throw_error(ErrorCode::kInvalidArgument, "refinement \"" + std::string(refine_method_name(options.refine)) +
                                                         "\" needs the colour images of " + expression.pose + " and the neutral");
    }
    const auto start = std::chrono::steady_clock::now();
    std::vector<char> kept(expression.correspondence.fallback.size(), 0);
    if (nicp) {
        const SurfaceQuery scan(expression.raw.mesh.V, expression.raw.mesh.F);
        NonrigidResult r = refine_nonrigid(neutral.correspondence.mesh.V, neutral.correspondence.mesh.F, expression.correspondence,
                                           scan, options.nonrigid);
        expression.correspondence.mesh.V = r.V;
        expression.correspondence.fallback = r.kept;
        kept = r.kept;
        expression.refinement = std::move(r);
    }
    if (flow) {
        PhotometricResult r = refine_photometric(neutral.correspondence.mesh.V, neutral.correspondence.mesh.F,
                                                 {&neutral.raw.mesh, &*neutral.colour}, expression.correspondence,
                                                 {&expression.raw.mesh, &*expression.colour}, options.photometric);
        expression.correspondence.mesh.V = r.V;
        // kBoth: a vertex NICP kept is still flagged if the flow then moved it (it was never fitted to the scan).
        for (std::size_t i = 0; i < kept.size(); ++i) kept[i] = static_cast<char>(kept[i] || r.kept[i]);
        expression.correspondence.fallback = kept;
        expression.photometric = std::move(r);
    }
    expression.times.refinement_ms = ms_since(start);
}

PoseResult relate_to_neutral(const CorrespondedScan& expression, const CorrespondedScan& neutral, const PipelineOptions& options) {
    PoseResult out;
    out.pose = expression.pose;
    auto start = std::chrono::steady_clock::now();
    PoseAlignmentOptions alignment = options.alignment;
    alignment.expression = parse_pose(expression.pose);  // the mask of the skin this expression moves least
    out.alignment = align_pose_to_neutral(expression.correspondence.mesh.V, neutral.correspondence.mesh.V, neutral.raw.mesh,
                                          alignment);
    out.times.alignment_ms = ms_since(start);
    start = std::chrono::steady_clock::now();
    const Positions& N = neutral.correspondence.mesh.V;
    const Triangles& F = neutral.correspondence.mesh.F;
    out.raw_displacement = displacement_matrix(expression.correspondence.mesh.V, N, out.alignment.expression_to_neutral);
    out.aligned = N + out.raw_displacement;
    out.raw_mesh_quality = measure_mesh_quality(N, out.aligned, F);
    if (options.fill) {
        const SurfaceQuery neutral_scan(neutral.raw.mesh.V, neutral.raw.mesh.F);
        const SurfaceQuery expression_scan(expression.raw.mesh.V, expression.raw.mesh.F);
        const VertexReliability reliability =
            vertex_reliability(F, out.raw_displacement, {&N, &neutral.correspondence.fallback, &neutral_scan},
                               {&expression.correspondence.mesh.V, &expression.correspondence.fallback, &expression_scan},
                               options.reliability);
        FilledDisplacements filled = fill_displacements(N, F, out.raw_displacement, reliability, options.fill_options);
        out.displacement = std::move(filled.D);
        out.reliability = std::move(filled.reliability);
        out.filled = filled.filled;
        out.mesh_quality = measure_mesh_quality(N, N + out.displacement, F);
    } else {
        out.displacement = out.raw_displacement;
        out.mesh_quality = out.raw_mesh_quality;
    }
    out.times.displacement_ms = ms_since(start);
    const Positions normals = vertex_normals(N, F);
    out.quality = check_against_neutral(expression.pose, out.raw_displacement, out.aligned, options.quality, &normals);
    return out;
}

SubjectResult process_subject(const std::vector<PoseScan>& scans, const PipelineOptions& options) {
    int neutrals = 0;
    for (const auto& s : scans) neutrals += is_neutral(s.pose) ? 1 : 0;
    if (neutrals != 1)
        throw_error(ErrorCode::kInvalidArgument, "pipeline: a subject needs exactly one neutral scan, got " + std::to_string(neutrals));
    SubjectResult out;
    for (const auto& s : scans)
        if (is_neutral(s.pose)) out.neutral = correspond_scan(s, options);
    out.times += out.neutral.times;
    for (const auto& s : scans) {
        if (is_neutral(s.pose)) continue;
        out.scans.push_back(correspond_scan(s, options));
        refine_correspondence(out.scans.back(), out.neutral, options);
        out.poses.push_back(relate_to_neutral(out.scans.back(), out.neutral, options));
        out.times += out.scans.back().times;
        out.times += out.poses.back().times;
    }
    return out;
}

}  // namespace facestation::processing
