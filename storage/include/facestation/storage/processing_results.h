// A subject's processing results as the catalogue keeps them (corresponded meshes and displacement
// matrices with their provenance), the one function that stores them, and their blob form for the
// processing pool. Local processing (capture/processing_jobs.h) and a fleet worker's results applied
// by `fleet sync` both go through store_processing_results, so a station's catalogue holds the same
// bytes whichever machine did the work; the blobs are the catalogue's own (blob_format.h), so the
// round trip encode -> object store -> decode -> store is exact.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "facestation/core/mesh.h"
#include "facestation/storage/catalogue.h"
#include "facestation/storage/records.h"

namespace facestation::storage {

struct MeshResult {
    CaptureId capture;
    int level = 4;
    Mesh mesh;  // in the capture's scanner frame, mm
};

struct ProcessingResults {
    SubjectId subject;
    std::vector<MeshResult> meshes;                 // neutral first
    std::vector<NewDisplacements> displacements;    // one per expression pose
};

// Stores every mesh and matrix in one transaction (replacing earlier results). Throws kNotFound for an
// unknown subject or capture (erased meanwhile), and what the catalogue throws.
void store_processing_results(Catalogue& catalogue, const ProcessingResults& results);

// What a subject's processing reads: the newest accepted capture of each pose (a redo in a later
// session supersedes the earlier one), neutral first, each with its newest landmark set.
struct SubjectInputs {
    SubjectId subject;
    std::vector<Capture> captures;       // neutral first, then by pose name
    std::vector<LandmarkSet> landmarks;  // one per capture, same order
};

// From all of a subject's captures and a lookup of a capture's landmark sets (oldest first). Throws
// Error(kNotFound) when there is no accepted neutral or a chosen capture has no landmarks.
SubjectInputs select_subject_inputs(SubjectId subject, std::vector<Capture> captures,
                                    const std::function<std::vector<LandmarkSet>(CaptureId)>& landmarks_of);
SubjectInputs select_subject_inputs(const Catalogue& catalogue, SubjectId subject);

// SHA-256 (hex) of what processing reads: each chosen capture's id, pose and file hashes, its landmark
// set's id, and the options' JSON. The same inputs give the same digest on a station and a worker.
std::string subject_inputs_digest(const SubjectInputs& inputs, const std::string& options_json);

// One result as a blob: a mesh's vertex blob (encode_vertices) with its topology blob, or a matrix's
// blob (encode_displacements) with its provenance.
struct ResultBlob {
    enum class Kind { kMesh, kMatrix } kind = Kind::kMesh;
    std::string pose;
    std::optional<CaptureId> capture;
    int level = 0;                   // meshes
    std::string blob;                // vertices or matrix
    std::string topology;            // meshes: encode_topology
    std::string provenance_json;     // matrices: {"provenance": "own", "detail": "..."}; meshes: {}
};
const char* result_kind_name(ResultBlob::Kind kind);  // "mesh", "matrix"

std::vector<ResultBlob> encode_processing_results(const ProcessingResults& results);
// Throws kCorrupt / kUnsupported for a malformed blob (blob_format.h), kInvalidArgument for a result
// without the capture it belongs to.
ProcessingResults decode_processing_results(SubjectId subject, const std::vector<ResultBlob>& blobs);

}  // namespace facestation::storage
