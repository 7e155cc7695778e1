// Processing as catalogue jobs (issue 6, item 5): a "process_subject" job takes a subject's accepted
// captures (the newest accepted attempt of each pose), their stored landmarks (the newest set), runs
// the pipeline (processing/pipeline.h) and stores the corresponded meshes (level 4, each in its scan's
// frame) and one displacement matrix per pose with its provenance and quality figures, all in one
// transaction: reprocessing after new landmarks replaces the results at once, and a job killed halfway
// leaves the previous results whole. Workers, one catalogue connection each, take jobs in parallel, so
// different subjects are processed on different cores.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "facestation/capture/events.h"
#include "facestation/processing/pipeline.h"
#include "facestation/storage/catalogue.h"

namespace facestation::capture {

inline constexpr const char* kProcessSubjectJob = "process_subject";

struct SubjectProcessing {
    storage::SubjectId subject;
    std::vector<std::string> poses;   // processed, neutral first
    processing::StageTimes times;
    double load_ms = 0.0, store_ms = 0.0;
    std::vector<std::pair<std::string, processing::PoseAlignment>> alignments;
};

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
    std::string error;
    SubjectProcessing result;
};

// Requeues jobs a killed worker left running, then runs queued jobs until none is left. A failing
// job is marked failed with its error; the others go on.
std::vector<JobOutcome> run_processing_jobs(const std::filesystem::path& data_dir, const JobRunOptions& options = {});

}  // namespace facestation::capture
