// Processing as catalogue jobs: a "process_subject" job takes a subject's accepted
// captures (the newest accepted attempt of each pose), their stored landmarks (the newest set), runs
// the pipeline (processing/pipeline.h) and stores the corresponded meshes (level 4, each in its scan's
// frame) and one displacement matrix per pose with its provenance and quality figures, all in one
// transaction: reprocessing after new landmarks replaces the results at once, and a job killed halfway
// leaves the previous results whole. Workers, one catalogue connection each, take jobs in parallel, so
// different subjects are processed on different cores.
//
// The work splits in three so that a fleet worker (fleet_worker.h) runs exactly the same middle: the
// inputs are chosen (select_subject_inputs) and their raw files read through a reader (the station's
// file store, or the fleet's object store), the pipeline runs and its results become the catalogue's
// records (compute_subject_results), and those are stored (storage::store_processing_results) or,
// for the pool, encoded as blobs (storage::encode_processing_results).
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "facestation/capture/events.h"
#include "facestation/core/error.h"
#include "facestation/processing/pipeline.h"
#include "facestation/storage/catalogue.h"
#include "facestation/storage/processing_results.h"

namespace facestation::capture {

inline constexpr const char* kProcessSubjectJob = "process_subject";

struct SubjectProcessing {
    storage::SubjectId subject;
    std::vector<std::string> poses;   // processed, neutral first
    processing::StageTimes times;
    double load_ms = 0.0, store_ms = 0.0;
    std::vector<std::pair<std::string, processing::PoseAlignment>> alignments;
};

// What a subject's processing reads, its selection and its digest live in storage (processing_results.h),
// where `fleet sync` checks a pooled job's inputs against the station's before storing its results.
using storage::select_subject_inputs;
using storage::subject_inputs_digest;
using storage::SubjectInputs;

// The pipeline options a job carries, as JSON ({"refine": "nicp"}), and back. Throws kInvalidArgument.
std::string pipeline_options_json(const processing::PipelineOptions& options);
processing::PipelineOptions pipeline_options_from_json(const std::string& json);


// Reads a raw file's verified bytes (kNotFound, kCorrupt).
using RawFileReader = std::function<std::string(const storage::RawFileRef&)>;

struct SubjectComputation {
    SubjectProcessing report;           // store_ms is 0 here
    storage::ProcessingResults results; // as the catalogue stores them
};
// Decodes the inputs' scans (and colour images when the refinement reads them), runs the pipeline and
// builds the meshes and matrices with their provenance. Throws what the reader and the pipeline throw.
SubjectComputation compute_subject_results(const SubjectInputs& inputs, const RawFileReader& read,
                                           const processing::PipelineOptions& options = {});

// The raw files compute_subject_results reads for these inputs and options, in the order it reads
// them (a reader that fetches them ahead, as the pool's worker does, asks for no more and no less).
std::vector<storage::RawFileRef> raw_files_read(const SubjectInputs& inputs, const processing::PipelineOptions& options = {});

// Processes one subject and stores the results (one transaction). Throws Error(kNotFound) when the
// subject has no accepted neutral or a capture has no landmarks, and what the pipeline throws.
SubjectProcessing process_subject_in_catalogue(storage::Catalogue& catalogue, storage::SubjectId subject,
                                               const processing::PipelineOptions& options = {});

struct JobRunOptions {
    int workers = 2;
    processing::PipelineOptions pipeline;
    const EventBus* events = nullptr;  // kProcessing events per job
};

struct JobOutcome {
    storage::JobId job;
    storage::SubjectId subject;
    bool succeeded = false;
    std::string error;                      // "<code>: <message>", as the job row keeps it
    ErrorCode code = ErrorCode::kInternal;  // of the failure (when !succeeded)
    int attempt = 0;                        // 1 for the first run of the job
    SubjectProcessing result;
};

// How often a failed job is run in all before it stays failed (a full disk clears; a corrupt scan does not).
inline constexpr int kMaxJobAttempts = 3;

// Requeues the jobs whose worker process is gone (never one a live process runs) and the failed jobs
// with attempts left, then runs queued jobs until none is left. A failing job is marked failed with its
// error and code; the others go on.
std::vector<JobOutcome> run_processing_jobs(const std::filesystem::path& data_dir, const JobRunOptions& options = {});

// Jobs other live processes are running (what a `process` run that found nothing to do waits for).
std::vector<storage::Job> jobs_running_elsewhere(const std::filesystem::path& data_dir);

}  // namespace facestation::capture
