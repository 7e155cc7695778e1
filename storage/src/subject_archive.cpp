// Export of one subject to a folder and import of such a folder (see subject_archive.h). Only the
// public Catalogue API is used, so an import goes through the same checks as a live capture.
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

namespace facestation::storage {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kFormat = "facestation-subject-export";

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

template <typename E, std::size_t N>
E enum_from(const json& j, const E (&values)[N], const char* what) {
    const std::string text = j.get<std::string>();
    for (E v : values)
        if (to_string(v) == text) return v;
    throw_error(ErrorCode::kCorrupt, std::string("import: unknown ") + what + " \"" + text + "\"");
}

}  // namespace

ExportReport export_subject(const Catalogue& catalogue, SubjectId subject_id, const fs::path& folder) {
    const Subject subject = catalogue.subject(subject_id);
    std::error_code ec;
    if (fs::exists(folder, ec) && !fs::is_empty(folder, ec))
        throw_error(ErrorCode::kInvalidArgument, "export: " + folder.string() + " is not empty");
    fs::create_directories(folder, ec);
    if (ec) throw_error(ErrorCode::kIo, "export: cannot create " + folder.string() + ": " + ec.message());
    Writer w{folder, json::array(), {}};

    json consents = json::array();
    for (const auto& c : catalogue.consents(subject_id)) {
        json j{{"purposes", c.purposes}, {"given_ms", c.given_ms}, {"operator", c.operator_name}};
        j["withdrawn_ms"] = c.withdrawn_ms ? json(*c.withdrawn_ms) : json(nullptr);
        j["withdrawn_by"] = c.withdrawn_by ? json(*c.withdrawn_by) : json(nullptr);
        consents.push_back(j);
    }
    std::map<std::int64_t, json> capture_keys;  // capture id -> {session, pose, attempt}
    json sessions = json::array();
    int capture_number = 0;
    for (const auto& s : catalogue.sessions(subject_id)) {
        json captures = json::array();
        for (const auto& c : catalogue.captures(s.id)) {
            const std::string dir = "captures/" + std::to_string(++capture_number) + "/";
            json files = json::array(), landmarks = json::array(), meshes = json::array();
            for (const auto& f : c.files)
                files.push_back(
                    {{"role", f.role},
                     {"kind", f.kind},
                     {"path", w.put(dir + safe_name(f.role) + "." + safe_name(f.kind), catalogue.read_raw_file(f))}});
            int k = 0;
            for (const auto& l : catalogue.landmarks(c.id)) {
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
            for (int level : catalogue.mesh_levels(c.id)) {
                const Mesh m = *catalogue.mesh(c.id, level);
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
    for (const auto& d : catalogue.displacements(subject_id)) {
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
        {"format", kFormat},    {"version", kExportFormatVersion}, {"subject", subject_json}, {"consents", consents},
        {"sessions", sessions}, {"displacements", displacements},  {"files", w.files}};
    // The manifest last: a folder with a manifest is a complete export.
    write_file_atomically(folder / "manifest.json", manifest.dump(2));
    return w.report;
}

SubjectId import_subject(Catalogue& catalogue, const fs::path& folder) {
    if (!fs::exists(folder / "manifest.json"))
        throw_error(ErrorCode::kNotFound, "import: no manifest.json in " + folder.string());
    json m;
    try {
        m = json::parse(read_bytes(folder / "manifest.json"));
    } catch (const json::exception& e) {
        throw_error(ErrorCode::kCorrupt, "import: malformed manifest.json: " + std::string(e.what()));
    }
    try {
        if (m.at("format") != kFormat) throw_error(ErrorCode::kCorrupt, "import: not a FaceStation subject export");
        if (m.at("version").get<int>() > kExportFormatVersion)
            throw_error(ErrorCode::kUnsupported, "import: export format version " + m.at("version").dump() +
                                                     " is newer than this build (" +
                                                     std::to_string(kExportFormatVersion) + ")");
        // Every file is read and verified before anything is written.
        std::map<std::string, std::string> bytes;
        for (const auto& f : m.at("files")) {
            const std::string rel = f.at("path");
            std::string b = read_bytes(inside(folder, rel));
            if (sha256_hex(b) != f.at("sha256").get<std::string>())
                throw_error(ErrorCode::kCorrupt, "import: " + rel + " does not match its checksum in the manifest");
            bytes[rel] = std::move(b);
        }
        auto file = [&](const json& rel) -> const std::string& {
            auto it = bytes.find(rel.get<std::string>());
            if (it == bytes.end())
                throw_error(ErrorCode::kCorrupt,
                            "import: " + rel.get<std::string>() + " is not listed in the manifest");
            return it->second;
        };
        // Meshes and landmark files are decoded before the transaction too: a damaged or hostile one
        // stops the import before any file reaches the store (where it would stay as an orphan).
        std::map<std::string, Mesh> meshes;
        std::map<std::string, json> landmark_files;
        for (const auto& s : m.at("sessions"))
            for (const auto& c : s.at("captures")) {
                for (const auto& mj : c.at("meshes")) {
                    const std::string rel = mj.at("path");
                    MeshReadOptions options;
                    options.allow_non_manifold = true;
                    const auto format = rel.size() > 4 && rel.substr(rel.size() - 4) == ".obj" ? MeshFormat::kObj : MeshFormat::kPly;
                    meshes[rel] = decode_mesh(file(mj.at("path")), format, "import " + rel, options);
                }
                for (const auto& l : c.at("landmarks")) landmark_files[l.at("path").get<std::string>()] = json::parse(file(l.at("path")));
            }
        const json& sj = m.at("subject");
        const std::string pseudonym = sj.at("pseudonym");
        if (catalogue.find_subject(pseudonym))
            throw_error(ErrorCode::kInvalidArgument, "import: subject " + pseudonym + " is already in the catalogue");

        static constexpr SessionMode kModes[] = {SessionMode::kKiosk, SessionMode::kOperator};
        static constexpr SessionState kStates[] = {SessionState::kOpen, SessionState::kCompleted,
                                                   SessionState::kAborted};
        static constexpr CaptureVerdict kVerdicts[] = {CaptureVerdict::kPending, CaptureVerdict::kAccepted,
                                                       CaptureVerdict::kRejected};
        static constexpr LandmarkSource kSources[] = {LandmarkSource::kManual, LandmarkSource::kAuto,
                                                      LandmarkSource::kSimulated};
        static constexpr Provenance kProvenances[] = {Provenance::kOwn, Provenance::kBase, Provenance::kTransfer};

        SubjectId id;
        catalogue.write_batch([&] {
            NewSubject ns{pseudonym, {}};
            if (!sj.at("display_name").is_null()) ns.display_name = sj.at("display_name").get<std::string>();
            id = catalogue.add_subject(ns);
            for (const auto& c : m.at("consents")) {
                const ConsentId cid =
                    catalogue.record_consent(id, c.at("purposes"), c.at("operator"), c.at("given_ms").get<TimeMs>());
                if (!c.at("withdrawn_ms").is_null())
                    catalogue.withdraw_consent(
                        cid, c.at("withdrawn_by").is_null() ? "" : c.at("withdrawn_by").get<std::string>());
            }
            std::vector<std::map<std::pair<std::string, int>, CaptureId>> captures_by_key;
            for (const auto& s : m.at("sessions")) {
                NewSession ns2{id, s.at("station"), s.at("operator"), enum_from(s.at("mode"), kModes, "session mode"),
                               s.at("started_ms").get<TimeMs>()};
                const SessionId sid = catalogue.open_session(ns2);
                auto& keys = captures_by_key.emplace_back();
                for (const auto& c : s.at("captures")) {
                    NewCapture nc;
                    nc.session = sid;
                    nc.pose = c.at("pose");
                    nc.attempt = c.at("attempt");
                    nc.device_serials = c.at("device_serials").get<std::map<std::string, std::string>>();
                    nc.settings_json = c.at("settings").dump();
                    nc.quality = c.at("quality").get<std::map<std::string, double>>();
                    nc.captured_ms = c.at("captured_ms").get<TimeMs>();
                    nc.verdict = enum_from(c.at("verdict"), kVerdicts, "verdict");
                    nc.verdict_reason = c.at("verdict_reason");
                    for (const auto& f : c.at("files"))
                        nc.files.push_back({f.at("role"), f.at("kind"), file(f.at("path"))});
                    const CaptureId cid = catalogue.add_capture(nc);
                    keys[{nc.pose, nc.attempt}] = cid;
                    for (const auto& l : c.at("landmarks")) {
                        const json& lj = landmark_files.at(l.at("path").get<std::string>());
                        LandmarkSet set;
                        set.capture = cid;
                        set.source = enum_from(l.at("source"), kSources, "landmark source");
                        set.author = l.at("author");
                        set.created_ms = l.at("created_ms");
                        static constexpr LandmarkReview kReviews[] = {LandmarkReview::kNone, LandmarkReview::kNeeded,
                                                                      LandmarkReview::kReviewed};
                        if (l.contains("review")) set.review = enum_from(l.at("review"), kReviews, "landmark review");
                        set.review_reasons = l.value("review_reasons", std::string());
                        if (l.contains("overall_confidence")) set.overall_confidence = l.at("overall_confidence").get<double>();
                        const auto& rows = lj.at("landmarks");
                        set.positions.resize(static_cast<Eigen::Index>(rows.size()), 3);
                        for (std::size_t i = 0; i < rows.size(); ++i) {
                            set.names.push_back(rows[i].at("name"));
                            if (rows[i].contains("confidence")) set.confidence.push_back(rows[i].at("confidence").get<double>());
                            for (int k = 0; k < 3; ++k)
                                set.positions(static_cast<Eigen::Index>(i), k) =
                                    rows[i].at("position").at(static_cast<std::size_t>(k));
                        }
                        catalogue.add_landmarks(set);
                    }
                    for (const auto& mj : c.at("meshes")) catalogue.put_mesh(cid, mj.at("level"), meshes.at(mj.at("path").get<std::string>()));
                }
                const SessionState state = enum_from(s.at("state"), kStates, "session state");
                if (state != SessionState::kOpen) catalogue.set_session_state(sid, state);
            }
            for (const auto& d : m.at("displacements")) {
                NewDisplacements nd;
                nd.subject = id;
                nd.pose = d.at("pose");
                nd.provenance = enum_from(d.at("provenance"), kProvenances, "provenance");
                nd.provenance_detail = d.at("provenance_detail");
                nd.D = decode_displacements(file(d.at("path")), "import " + d.at("path").get<std::string>());
                if (const auto& key = d.at("capture"); !key.is_null()) {
                    const auto session = key.at("session").get<std::size_t>();
                    if (session < captures_by_key.size()) {
                        auto it = captures_by_key[session].find({key.at("pose"), key.at("attempt").get<int>()});
                        if (it != captures_by_key[session].end()) nd.capture = it->second;
                    }
                }
                catalogue.put_displacements(nd);
            }
        });
        return id;
    } catch (const json::exception& e) {
        throw_error(ErrorCode::kCorrupt, "import: malformed manifest.json: " + std::string(e.what()));
    }
}

}  // namespace facestation::storage
