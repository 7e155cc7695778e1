// Export of one subject to a folder and import of such a folder (see subject_archive.h). Only the
// public Catalogue API is used, so an import goes through the same checks as a live capture; the
// manifest is decoded by subject_archive_reader.cpp.
#include "facestation/storage/subject_archive.h"

#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"
#include "facestation/core/file_read.h"
#include "facestation/core/mesh_io.h"
#include "facestation/storage/sha256.h"
#include "subject_archive_manifest.h"

namespace facestation::storage {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string read_bytes(const fs::path& path) {
    return read_whole_file(path, "import: missing " + path.string());
}

// A relative path from the manifest, refused if it could leave the folder.
fs::path inside(const fs::path& folder, const std::string& rel) {
    const fs::path p(rel);
    if (p.is_absolute() || rel.find("..") != std::string::npos || rel.empty())
        throw_error(ErrorCode::kCorrupt, "import: manifest path \"" + rel + "\" leaves the folder");
    return folder / p;
}

// A file name made of letters, digits, '-' and '_' only, so poses and roles cannot form paths.
std::string safe_name(const std::string& s) {
    std::string out;
    for (char c : s) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_') ? c : '_';
    return out.empty() ? "_" : out;
}

struct Writer {
    fs::path folder;
    json files = json::array();
    ExportReport report;

    std::string put(const std::string& rel, std::string_view bytes) {
        const fs::path p = folder / rel;
        std::error_code ec;
        fs::create_directories(p.parent_path(), ec);
        if (ec) throw_error(ErrorCode::kIo, "export: cannot create " + p.parent_path().string() + ": " + ec.message());
        write_file_atomically(p, bytes);
        files.push_back({{"path", rel}, {"sha256", sha256_hex(bytes)}, {"size", bytes.size()}});
        ++report.files;
        report.bytes += static_cast<std::int64_t>(bytes.size());
        return rel;
    }
};

std::string landmark_text(const LandmarkSet& s) {
    json lms = json::array();
    for (std::size_t i = 0; i < s.names.size(); ++i) {
        const auto r = static_cast<Eigen::Index>(i);
        json l{{"name", s.names[i]}, {"position", {s.positions(r, 0), s.positions(r, 1), s.positions(r, 2)}}};
        if (!s.confidence.empty()) l["confidence"] = s.confidence[i];
        lms.push_back(std::move(l));
    }
    return json{{"units", "mm"}, {"landmarks", lms}}.dump(2);
}

}  // namespace

ExportReport export_subject(const Catalogue& catalogue, SubjectId subject_id, const fs::path& folder) {
    const Subject subject = catalogue.registry().subject(subject_id);
    std::error_code ec;
    if (fs::exists(folder, ec) && !fs::is_empty(folder, ec))
        throw_error(ErrorCode::kInvalidArgument, "export: " + folder.string() + " is not empty");
    fs::create_directories(folder, ec);
    if (ec) throw_error(ErrorCode::kIo, "export: cannot create " + folder.string() + ": " + ec.message());
    Writer w{folder, json::array(), {}};

    json consents = json::array();
    for (const auto& c : catalogue.registry().consents(subject_id)) {
        json j{{"purposes", c.purposes}, {"given_ms", c.given_ms}, {"operator", c.operator_name}};
        j["withdrawn_ms"] = c.withdrawn_ms ? json(*c.withdrawn_ms) : json(nullptr);
        j["withdrawn_by"] = c.withdrawn_by ? json(*c.withdrawn_by) : json(nullptr);
        consents.push_back(j);
    }
    std::map<std::int64_t, json> capture_keys;  // capture id -> {session, pose, attempt}
    json sessions = json::array();
    int capture_number = 0;
    for (const auto& s : catalogue.records().sessions(subject_id)) {
        json captures = json::array();
        for (const auto& c : catalogue.records().captures(s.id)) {
            const std::string dir = "captures/" + std::to_string(++capture_number) + "/";
            json files = json::array(), landmarks = json::array(), meshes = json::array();
            for (const auto& f : c.files)
                files.push_back(
                    {{"role", f.role},
                     {"kind", f.kind},
                     {"path", w.put(dir + safe_name(f.role) + "." + safe_name(f.kind), catalogue.records().read_raw_file(f))}});
            int k = 0;
            for (const auto& l : catalogue.records().landmarks(c.id)) {
                json entry{{"source", to_string(l.source)},
                           {"author", l.author},
                           {"created_ms", l.created_ms},
                           {"path", w.put(dir + "landmarks_" + std::to_string(++k) + ".json", landmark_text(l))}};
                // The model id is this catalogue's own and does not travel; the fit's figures do.
                if (l.review != LandmarkReview::kNone) entry["review"] = to_string(l.review);
                if (!l.review_reasons.empty()) entry["review_reasons"] = l.review_reasons;
                if (l.overall_confidence) entry["overall_confidence"] = *l.overall_confidence;
                landmarks.push_back(std::move(entry));
            }
            for (int level : catalogue.records().mesh_levels(c.id)) {
                const Mesh m = *catalogue.records().mesh(c.id, level);
                const std::string rel = dir + "mesh_level" + std::to_string(level) + ".ply";
                fs::create_directories((folder / rel).parent_path(), ec);
                write_ply(folder / rel, m);
                const std::string bytes = read_bytes(folder / rel);
                w.files.push_back({{"path", rel}, {"sha256", sha256_hex(bytes)}, {"size", bytes.size()}});
                ++w.report.files;
                w.report.bytes += static_cast<std::int64_t>(bytes.size());
                meshes.push_back({{"level", level}, {"path", rel}});
            }
            json settings = json::parse(c.settings_json, nullptr, false);
            captures.push_back({{"pose", c.pose},
                                {"attempt", c.attempt},
                                {"device_serials", c.device_serials},
                                {"settings", settings},
                                {"captured_ms", c.captured_ms},
                                {"quality", c.quality},
                                {"verdict", to_string(c.verdict)},
                                {"verdict_reason", c.verdict_reason},
                                {"files", files},
                                {"landmarks", landmarks},
                                {"meshes", meshes}});
            capture_keys[c.id.value] = {{"session", sessions.size()}, {"pose", c.pose}, {"attempt", c.attempt}};
        }
        json sj{{"station", s.station},        {"operator", s.operator_name}, {"mode", to_string(s.mode)},
                {"state", to_string(s.state)}, {"started_ms", s.started_ms},  {"captures", captures}};
        sj["ended_ms"] = s.ended_ms ? json(*s.ended_ms) : json(nullptr);
        sessions.push_back(sj);
    }
    json displacements = json::array();
    for (const auto& d : catalogue.records().displacements(subject_id)) {
        json j{{"pose", d.pose},
               {"provenance", to_string(d.provenance)},
               {"provenance_detail", d.provenance_detail},
               {"rows", d.D.rows()},
               {"path", w.put("displacements/" + safe_name(d.pose) + ".fsdm", encode_displacements(d.D))}};
        j["capture"] =
            d.capture && capture_keys.count(d.capture->value) ? capture_keys[d.capture->value] : json(nullptr);
        displacements.push_back(j);
    }
    json subject_json{{"pseudonym", subject.pseudonym}, {"created_ms", subject.created_ms}};
    subject_json["display_name"] = subject.display_name ? json(*subject.display_name) : json(nullptr);
    const json manifest{
        {"format", kExportFormatName},    {"version", kExportFormatVersion}, {"subject", subject_json}, {"consents", consents},
        {"sessions", sessions}, {"displacements", displacements},  {"files", w.files}};
    // The manifest last: a folder with a manifest is a complete export.
    write_file_atomically(folder / "manifest.json", manifest.dump(2));
    return w.report;
}

SubjectId import_subject(Catalogue& catalogue, const fs::path& folder) {
    const fs::path manifest_path = folder / "manifest.json";
    std::error_code ec;
    if (!fs::exists(manifest_path, ec)) throw_error(ErrorCode::kNotFound, "import: no manifest.json in " + folder.string());
    // Sizes on disk first, so that no file beyond the limits is read into memory.
    auto checked_size = [&](const fs::path& p, std::size_t limit, const std::string& rel) {
        const auto size = fs::file_size(p, ec);
        if (ec) throw_error(ErrorCode::kNotFound, "import: missing " + p.string());
        if (size > limit)
            throw_error(ErrorCode::kCorrupt, "import: " + rel + " holds " + std::to_string(size) +
                                                 " bytes, more than the limit of " + std::to_string(limit));
        return static_cast<std::size_t>(size);
    };
    checked_size(manifest_path, kMaxArchiveManifestBytes, "manifest.json");
    const std::string manifest_text = read_bytes(manifest_path);
    // Every file is read and verified against the manifest's size and checksum before anything is decoded.
    std::map<std::string, std::string> bytes;
    try {
        const json m = json::parse(manifest_text);
        check_manifest_format(m);  // before the files: a newer format may list them differently
        const json& listed = m.at("files");
        if (listed.size() > kMaxArchiveFiles)
            throw_error(ErrorCode::kCorrupt, "import: the manifest lists " + std::to_string(listed.size()) +
                                                 " files, more than the limit of " + std::to_string(kMaxArchiveFiles));
        std::size_t total = 0;
        for (const auto& f : listed) {
            const std::string rel = f.at("path");
            const fs::path p = inside(folder, rel);
            const std::size_t size = checked_size(p, kMaxArchiveFileBytes, rel);
            total += size;
            if (total > kMaxArchiveBytes)
                throw_error(ErrorCode::kCorrupt, "import: the files hold more than the limit of " +
                                                     std::to_string(kMaxArchiveBytes) + " bytes");
            if (f.contains("size") && f.at("size").get<std::uint64_t>() != size)
                throw_error(ErrorCode::kCorrupt, "import: " + rel + " holds " + std::to_string(size) +
                                                     " bytes, the manifest says " + f.at("size").dump());
            std::string b = read_bytes(p);
            if (sha256_hex(b) != f.at("sha256").get<std::string>())
                throw_error(ErrorCode::kCorrupt, "import: " + rel + " does not match its checksum in the manifest");
            bytes[rel] = std::move(b);
        }
    } catch (const json::exception& e) {
        throw_error(ErrorCode::kCorrupt, "import: malformed manifest.json: " + std::string(e.what()));
    }
    // Decoded in full before the transaction: a damaged or hostile file stops the import before any
    // file reaches the store (where it would stay as an orphan).
    const SubjectArchive a = decode_subject_archive(manifest_text, bytes);
    if (catalogue.registry().find_subject(a.subject.pseudonym))
        throw_error(ErrorCode::kInvalidArgument, "import: subject " + a.subject.pseudonym + " is already in the catalogue");

    SubjectId id;
    catalogue.write_batch([&] {
        id = catalogue.registry().add_subject(a.subject);
        for (const auto& c : a.consents) {
            const ConsentId cid = catalogue.registry().record_consent(id, c.purposes, c.operator_name, c.given_ms);
            if (c.withdrawn) catalogue.registry().withdraw_consent(cid, c.withdrawn_by);
        }
        std::vector<std::map<std::pair<std::string, int>, CaptureId>> captures_by_key;
        for (const auto& s : a.sessions) {
            NewSession ns = s.session;
            ns.subject = id;
            const SessionId sid = catalogue.records().open_session(ns);
            auto& keys = captures_by_key.emplace_back();
            for (const auto& c : s.captures) {
                NewCapture nc = c.capture;
                nc.session = sid;
                const CaptureId cid = catalogue.records().add_capture(nc);
                keys[{nc.pose, nc.attempt}] = cid;
                for (LandmarkSet set : c.landmarks) {
                    set.capture = cid;
                    catalogue.records().add_landmarks(set);
                }
                for (const auto& [level, mesh] : c.meshes) catalogue.records().put_mesh(cid, level, mesh);
            }
            if (s.state != SessionState::kOpen) catalogue.records().set_session_state(sid, s.state);
        }
        for (const auto& d : a.displacements) {
            NewDisplacements nd = d.displacements;
            nd.subject = id;
            if (d.capture_key) {
                const auto& [session, pose, attempt] = *d.capture_key;
                if (session < captures_by_key.size()) {
                    auto it = captures_by_key[session].find({pose, attempt});
                    if (it != captures_by_key[session].end()) nd.capture = it->second;
                }
            }
            catalogue.records().put_displacements(nd);
        }
    });
    return id;
}

}  // namespace facestation::storage
