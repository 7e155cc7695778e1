// Processing results: the catalogue write shared by local and pooled processing, and the results'
// blob form (processing_results.h).
#include "facestation/storage/processing_results.h"

#include <map>
#include <nlohmann/json.hpp>

#include "facestation/core/error.h"
#include "facestation/storage/blob_format.h"
#include "facestation/storage/sha256.h"

namespace facestation::storage {

void store_processing_results(Catalogue& catalogue, const ProcessingResults& results) {
    catalogue.write_batch([&] {
        for (const auto& m : results.meshes) catalogue.records().put_mesh(m.capture, m.level, m.mesh);
        for (const auto& d : results.displacements) catalogue.records().put_displacements(d);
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

SubjectInputs select_subject_inputs(SubjectId subject, std::vector<Capture> captures,
                                    const std::function<std::vector<LandmarkSet>(CaptureId)>& landmarks_of) {
    SubjectInputs in;
    in.subject = subject;
    std::map<std::string, Capture> chosen;
    for (auto& c : captures) {
        if (c.verdict != CaptureVerdict::kAccepted) continue;
        const auto it = chosen.find(c.pose);
        if (it == chosen.end() || it->second.id < c.id) chosen[c.pose] = std::move(c);
    }
    if (!chosen.count("neutral"))
        throw_error(ErrorCode::kNotFound, "subject " + std::to_string(subject.value) + " has no accepted neutral capture");
    auto add = [&](const Capture& c) {
        auto sets = landmarks_of(c.id);
        if (sets.empty())
            throw_error(ErrorCode::kNotFound, "capture " + std::to_string(c.id.value) + " (" + c.pose + ") has no landmarks: set them with `facestation landmarks set`");
        in.captures.push_back(c);
        in.landmarks.push_back(std::move(sets.back()));
    };
    add(chosen.at("neutral"));
    for (const auto& [pose, c] : chosen)
        if (pose != "neutral") add(c);
    return in;
}

SubjectInputs select_subject_inputs(const Catalogue& catalogue, SubjectId subject) {
    return select_subject_inputs(subject, catalogue.records().subject_captures(subject),
                                 [&](CaptureId c) { return catalogue.records().landmarks(c); });
}

std::string subject_inputs_digest(const SubjectInputs& inputs, const std::string& options_json) {
    nlohmann::json j{{"subject", inputs.subject.value}, {"options", options_json}};
    auto& caps = j["captures"] = nlohmann::json::array();
    for (std::size_t i = 0; i < inputs.captures.size(); ++i) {
        const auto& c = inputs.captures[i];
        nlohmann::json files = nlohmann::json::object();
        for (const auto& f : c.files) files[f.role] = f.sha256;
        caps.push_back({{"id", c.id.value}, {"pose", c.pose}, {"files", files}, {"landmarks", inputs.landmarks[i].id.value}});
    }
    return sha256_hex(j.dump());
}

}  // namespace facestation::storage
