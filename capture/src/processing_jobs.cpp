// Processing jobs: catalogue in, pipeline, catalogue out (processing_jobs.h).
#include "facestation/capture/processing_jobs.h"

#include <chrono>
#include <map>
#include <mutex>
#include <thread>

#include <unistd.h>
#include <nlohmann/json.hpp>

#include "facestation/capture/station.h"
#include "facestation/core/error.h"
#include "facestation/core/image_io.h"
#include "facestation/core/range_image_io.h"
#include "facestation/storage/capture_files.h"
#include "facestation/storage/provenance.h"
#include "facestation/storage/sha256.h"

namespace facestation::capture {
namespace {

double ms_since(std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

nlohmann::json quality_json(const processing::QualityReport& q) {
    nlohmann::json j = nlohmann::json::object();
    for (const auto& c : q.checks) j[c.name] = {{"value", c.value}, {"limit", c.limit}, {"passed", c.passed}};
    return j;
}

nlohmann::json stats_json(const DistanceStats& s) { return {{"mean", s.mean}, {"p95", s.p95}, {"max", s.max}, {"count", s.count}}; }

}  // namespace

std::string pipeline_options_json(const processing::PipelineOptions& options) {
    return nlohmann::json{{"refine", processing::refine_method_name(options.refine)}}.dump();
}

processing::PipelineOptions pipeline_options_from_json(const std::string& text) {
    const auto j = nlohmann::json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.is_object()) throw_error(ErrorCode::kInvalidArgument, "job options are not a JSON object: " + text);
    processing::PipelineOptions options;
    const auto name = j.value("refine", std::string("none"));
    const auto refine = processing::parse_refine_method(name);
    if (!refine) throw_error(ErrorCode::kInvalidArgument, "job options: unknown refinement \"" + name + "\"");
    options.refine = *refine;
    return options;
}


std::vector<storage::RawFileRef> raw_files_read(const SubjectInputs& inputs, const processing::PipelineOptions& options) {
    // The photometric refinement needs the registered colour images; the other methods do without.
    const bool flow = processing::refine_method_uses_colour(options.refine);
    std::vector<storage::RawFileRef> files;
    for (const auto& c : inputs.captures) {
        files.push_back(storage::capture_file(c, FileRole::kRange));
        if (flow) files.push_back(storage::capture_file(c, FileRole::kColour));
    }
    return files;
}

SubjectComputation compute_subject_results(const SubjectInputs& inputs, const RawFileReader& read,
                                           const processing::PipelineOptions& options) {
    SubjectComputation computation;
    SubjectProcessing& out = computation.report;
    out.subject = inputs.subject;
    auto start = std::chrono::steady_clock::now();
    std::vector<processing::PoseScan> scans;
    std::vector<storage::CaptureId> capture_of;
    const bool flow = processing::refine_method_uses_colour(options.refine);  // as raw_files_read
    for (std::size_t i = 0; i < inputs.captures.size(); ++i) {
        const auto& c = inputs.captures[i];
        const std::string what = "capture " + std::to_string(c.id.value);
        scans.push_back({c.pose, decode_range_image(read(storage::capture_file(c, FileRole::kRange)), what),
                         flow ? std::optional<ColourImage>(decode_png(read(storage::capture_file(c, FileRole::kColour)), what)) : std::nullopt,
                         inputs.landmarks[i].positions});
        capture_of.push_back(c.id);
        out.poses.push_back(c.pose);
    }
    out.load_ms = ms_since(start);

    const processing::SubjectResult result = processing::process_subject(scans, options);
    out.times = result.times;

    auto& stored = computation.results;
    stored.subject = inputs.subject;
    stored.meshes.push_back({capture_of[0], 4, result.neutral.correspondence.mesh});
    for (std::size_t i = 0; i < result.poses.size(); ++i) {
        const auto& pose = result.poses[i];
        const storage::CaptureId capture = capture_of[i + 1];
        stored.meshes.push_back({capture, 4, result.scans[i].correspondence.mesh});
        const auto& scan = result.scans[i];
        const bool refined = scan.refinement || scan.photometric;
        nlohmann::json refinement{{"method", processing::refine_method_name(refined ? options.refine : processing::RefineMethod::kNone)}};
        if (scan.refinement) {
            const auto& r = *scan.refinement;
            const auto& n = options.nonrigid;
            refinement["parameters"] = {{"stiffness", n.stiffness},           {"iterations_per_level", n.iterations_per_level},
                                        {"gamma", n.gamma},                   {"landmark_weight", n.landmark_weight},
                                        {"landmark_decay", n.landmark_decay}, {"prior_weight", n.prior_weight},
                                        {"max_distance_mm", n.max_distance_mm}, {"max_normal_angle_deg", n.max_normal_angle_deg},
                                        {"robust_scale_mm", n.robust_scale_mm}, {"snap_to_scan", n.snap_to_scan}};
            refinement["residuals"] = {{"data_mm", stats_json(r.data_mm)},
                                       {"landmark_mm", stats_json(r.landmark_mm)},
                                       {"moved_mm", stats_json(r.moved_mm)},
                                       {"kept_vertices", r.kept_count},
                                       {"iterations", r.iterations}};
        }
        if (scan.photometric) {
            const auto& r = *scan.photometric;
            const auto& p = options.photometric;
            refinement["flow_parameters"] = {{"iterations", p.iterations},           {"patch_size", p.patch_size},
                                             {"patch_stride", p.patch_stride},       {"finest_scale", p.finest_scale},
                                             {"normalise_sigma_px", p.normalise_sigma_px}, {"contrast_floor", p.contrast_floor},
                                             {"chromaticity", p.chromaticity},       {"max_inconsistency_px", p.max_inconsistency_px},
                                             {"smoothing", p.smoothing},             {"bias", static_cast<int>(p.bias)},
                                             {"move_landmarks", p.move_landmarks}};
            refinement["flow_residuals"] = {{"flow_px", stats_json(r.flow_px)},
                                            {"inconsistency_px", stats_json(r.inconsistency_px)},
                                            {"consistent_share", r.consistent_share},
                                            {"bias_px", r.bias_px},
                                            {"moved_mm", stats_json(r.moved_mm)},
                                            {"kept_vertices", r.kept_count}};
        }
        if (refined) refinement["ms"] = scan.times.refinement_ms;
        // The measured record, for people and reports (the typed fields are set below).
        const nlohmann::json record{
            {"refinement", refinement},
            {"alignment",
             {{"mask", options.alignment.mask == processing::AlignmentMask::kStableRegions ? "stable_regions" : "whole_face"},
              {"landmark_fit_rms_mm", pose.alignment.landmark_fit_rms_mm},
              {"icp_rms_mm", pose.alignment.icp_rms_mm},
              {"converged", pose.alignment.converged}}},
            {"quality", quality_json(pose.quality)},
            // The stored matrix is the filled one; its folds and the raw matrix's (processing/README.md).
            {"mesh_quality", nlohmann::json::parse(processing::mesh_quality_json(pose.mesh_quality))},
            {"raw_mesh_quality", nlohmann::json::parse(processing::mesh_quality_json(pose.raw_mesh_quality))},
            {"fill", {{"enabled", options.fill}, {"filled_vertices", pose.filled},
                      {"untrusted", pose.reliability.untrusted}, {"partly_trusted", pose.reliability.partly}}}};
        storage::NewDisplacements d;
        d.subject = inputs.subject;
        d.pose = pose.pose;
        d.capture = capture;
        d.provenance = storage::Provenance::kOwn;
        storage::MatrixProvenance provenance;
        provenance.neutral_capture = capture_of[0];
        provenance.method = refined ? "base mesh + 2 linear + 2 Loop subdivisions with normal projection; " +
                                          std::string(processing::refine_method_name(options.refine)) + " refinement; stable-region ICP"
                                    : "base mesh + 2 linear + 2 Loop subdivisions with normal projection; stable-region ICP";
        provenance.expression_to_neutral = pose.alignment.expression_to_neutral.matrix();
        provenance.record_json = record.dump();
        d.provenance_detail = storage::encode_provenance(provenance);
        d.D = pose.displacement.cast<float>();
        stored.displacements.push_back(std::move(d));
        out.alignments.emplace_back(pose.pose, pose.alignment);
    }
    return computation;
}

SubjectProcessing process_subject_in_catalogue(storage::Catalogue& catalogue, storage::SubjectId subject,
                                               const processing::PipelineOptions& options) {
    const auto start = std::chrono::steady_clock::now();
    const auto inputs = select_subject_inputs(catalogue, subject);
    const double select_ms = ms_since(start);
    auto computation = compute_subject_results(inputs, [&](const storage::RawFileRef& f) { return catalogue.records().read_raw_file(f); }, options);
    computation.report.load_ms += select_ms;
    const auto store_start = std::chrono::steady_clock::now();
    storage::store_processing_results(catalogue, computation.results);
    computation.report.store_ms = ms_since(store_start);
    return computation.report;
}

std::vector<JobOutcome> run_processing_jobs(const std::filesystem::path& data_dir, const JobRunOptions& options) {
    {
        // Only jobs whose worker is gone: another live `process` or station keeps its own, and this
        // run takes the others. Failed jobs get another attempt, up to kMaxJobAttempts in all.
        storage::Catalogue catalogue(data_dir);
        catalogue.job_queue().requeue_orphaned_jobs();
        catalogue.job_queue().retry_failed_jobs(kMaxJobAttempts);
    }
    std::mutex mutex;
    std::vector<JobOutcome> outcomes;
    std::exception_ptr failure;
    auto worker = [&] {
        try {
            storage::Catalogue catalogue(data_dir);
            while (const auto job = catalogue.job_queue().claim_job()) {
                JobOutcome outcome;
                outcome.job = job->id;
                if (job->subject) outcome.subject = *job->subject;
                outcome.attempt = job->attempts;
                if (options.events) {
                    Event e{EventKind::kProcessing};
                    e.step = "started";
                    e.message = "processing subject " + std::to_string(outcome.subject.value);
                    e.detail = JobProgress{job->id.value, outcome.subject.value, std::nullopt};
                    options.events->emit(e);
                }
                try {
                    if (job->kind != kProcessSubjectJob) throw_error(ErrorCode::kUnsupported, "unknown job kind " + job->kind);
                    if (!job->subject) throw_error(ErrorCode::kInvalidArgument, "a process_subject job needs a subject");
                    outcome.result = process_subject_in_catalogue(catalogue, *job->subject, options.pipeline);
                    outcome.succeeded = true;
                    catalogue.job_queue().finish_job(job->id, true);
                } catch (const Error& ex) {
                    outcome.code = ex.code();
                    outcome.error = std::string(error_code_name(ex.code())) + ": " + ex.what();
                    catalogue.job_queue().finish_job(job->id, false, outcome.error);
                } catch (const std::bad_alloc&) {
                    outcome.code = ErrorCode::kInternal;
                    outcome.error = "internal: out of memory";
                    catalogue.job_queue().finish_job(job->id, false, outcome.error);
                } catch (const std::exception& ex) {
                    outcome.code = ErrorCode::kInternal;
                    outcome.error = std::string("internal: ") + ex.what();
                    catalogue.job_queue().finish_job(job->id, false, outcome.error);
                }
                if (options.events) {
                    Event e{EventKind::kProcessing};
                    e.step = outcome.succeeded ? "done" : "failed";
                    e.passed = outcome.succeeded;
                    e.message = "subject " + std::to_string(outcome.subject.value) +
                                (outcome.succeeded ? " processed" : " failed: " + outcome.error);
                    e.detail = JobProgress{job->id.value, outcome.subject.value, outcome.result.times.total_ms()};
                    options.events->emit(e);
                }
                std::lock_guard lock(mutex);
                outcomes.push_back(std::move(outcome));
            }
        } catch (...) {
            std::lock_guard lock(mutex);
            if (!failure) failure = std::current_exception();
        }
    };
    std::vector<std::thread> threads;
    for (int i = 0; i < std::max(1, options.workers); ++i) threads.emplace_back(worker);
    for (auto& t : threads) t.join();
    if (failure) std::rethrow_exception(failure);
    return outcomes;
}

std::vector<storage::Job> jobs_running_elsewhere(const std::filesystem::path& data_dir) {
    storage::CatalogueOptions o;
    o.read_only = true;
    const storage::Catalogue catalogue(data_dir, o);
    std::vector<storage::Job> out;
    for (auto& j : catalogue.job_queue().jobs())
        if (j.state == storage::JobState::kRunning && j.worker_pid && *j.worker_pid != ::getpid()) out.push_back(std::move(j));
    return out;
}

}  // namespace facestation::capture
