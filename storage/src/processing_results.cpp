// Processing results: the catalogue write shared by local and pooled processing, and the results'
// blob form (processing_results.h).
#include "facestation/storage/processing_results.h"

#include <nlohmann/json.hpp>

#include "facestation/core/error.h"
#include "facestation/storage/blob_format.h"

namespace facestation::storage {

void store_processing_results(Catalogue& catalogue, const ProcessingResults& results) {
    catalogue.write_batch([&] {
        for (const auto& m : results.meshes) catalogue.put_mesh(m.capture, m.level, m.mesh);
        for (const auto& d : results.displacements) catalogue.put_displacements(d);
    });
}

const char* result_kind_name(ResultBlob::Kind kind) { return kind == ResultBlob::Kind::kMesh ? "mesh" : "matrix"; }

std::vector<ResultBlob> encode_processing_results(const ProcessingResults& results) {
    std::vector<ResultBlob> out;
    for (const auto& m : results.meshes) {
        ResultBlob b;
        b.kind = ResultBlob::Kind::kMesh;
        b.capture = m.capture;
        b.level = m.level;
        b.blob = encode_vertices(m.mesh);
        b.topology = encode_topology(m.mesh.F);
        b.provenance_json = "{}";
        out.push_back(std::move(b));
    }
    for (const auto& d : results.displacements) {
        ResultBlob b;
        b.kind = ResultBlob::Kind::kMatrix;
        b.pose = d.pose;
        b.capture = d.capture;
        b.blob = encode_displacements(d.D);
        b.provenance_json = nlohmann::json{{"provenance", to_string(d.provenance)}, {"detail", d.provenance_detail}}.dump();
        out.push_back(std::move(b));
    }
    return out;
}

ProcessingResults decode_processing_results(SubjectId subject, const std::vector<ResultBlob>& blobs) {
    ProcessingResults r;
    r.subject = subject;
    for (const auto& b : blobs) {
        if (!b.capture)
            throw_error(ErrorCode::kInvalidArgument, std::string("a ") + result_kind_name(b.kind) + " result without its capture");
        const std::string what = "result of capture " + std::to_string(b.capture->value);
        if (b.kind == ResultBlob::Kind::kMesh) {
            MeshResult m;
            m.capture = *b.capture;
            m.level = b.level;
            decode_vertices(b.blob, what, m.mesh);
            m.mesh.F = decode_topology(b.topology, what);
            r.meshes.push_back(std::move(m));
            continue;
        }
        NewDisplacements d;
        d.subject = subject;
        d.pose = b.pose;
        d.capture = b.capture;
        d.D = decode_displacements(b.blob, what + " pose " + b.pose);
        const auto p = nlohmann::json::parse(b.provenance_json, nullptr, false);
        if (p.is_discarded() || !p.is_object()) throw_error(ErrorCode::kCorrupt, what + ": provenance is not a JSON object");
        const auto kind = p.value("provenance", "own");
        d.provenance = kind == "base" ? Provenance::kBase : kind == "transfer" ? Provenance::kTransfer : Provenance::kOwn;
        d.provenance_detail = p.value("detail", "");
        r.displacements.push_back(std::move(d));
    }
    return r;
}

}  // namespace facestation::storage
