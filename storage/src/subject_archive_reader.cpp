// The reading half of a subject's import (subject_archive.h): a manifest's text and the archive's
// verified files to typed records, decoded meshes, landmark sets and matrices. No SQLite and no file
// access, so that the fuzzer drives it on arbitrary bytes as import_subject does on a folder.
#include <nlohmann/json.hpp>

#include "facestation/core/error.h"
#include "facestation/core/mesh_io.h"
#include "facestation/storage/subject_archive.h"
#include "subject_archive_manifest.h"

namespace facestation::storage {

using nlohmann::json;

void check_manifest_format(const json& m) {
    if (!m.is_object() || m.value("format", json()) != kExportFormatName)
        throw_error(ErrorCode::kCorrupt, "import: not a FaceStation subject export");
    if (m.at("version").get<int>() > kExportFormatVersion)
        throw_error(ErrorCode::kUnsupported, "import: export format version " + m.at("version").dump() +
                                                 " is newer than this build (" + std::to_string(kExportFormatVersion) +
                                                 ")");
}

namespace {

template <typename E, std::size_t N>
E enum_from(const json& j, const E (&values)[N], const char* what) {
    const std::string text = j.get<std::string>();
    for (E v : values)
        if (to_string(v) == text) return v;
    throw_error(ErrorCode::kCorrupt, std::string("import: unknown ") + what + " \"" + text + "\"");
}

LandmarkSet decode_landmark_entry(const json& l, const std::string& text) {
    static constexpr LandmarkSource kSources[] = {LandmarkSource::kManual, LandmarkSource::kAuto,
                                                  LandmarkSource::kSimulated};
    static constexpr LandmarkReview kReviews[] = {LandmarkReview::kNone, LandmarkReview::kNeeded,
                                                  LandmarkReview::kReviewed};
    const json lj = json::parse(text);
    LandmarkSet set;
    set.source = enum_from(l.at("source"), kSources, "landmark source");
    set.author = l.at("author");
    set.created_ms = l.at("created_ms");
    if (l.contains("review")) set.review = enum_from(l.at("review"), kReviews, "landmark review");
    set.review_reasons = l.value("review_reasons", std::string());
    if (l.contains("overall_confidence")) set.overall_confidence = l.at("overall_confidence").get<double>();
    const auto& rows = lj.at("landmarks");
    set.positions.resize(static_cast<Eigen::Index>(rows.size()), 3);
    for (std::size_t i = 0; i < rows.size(); ++i) {
        set.names.push_back(rows[i].at("name"));
        if (rows[i].contains("confidence")) set.confidence.push_back(rows[i].at("confidence").get<double>());
        for (int k = 0; k < 3; ++k)
            set.positions(static_cast<Eigen::Index>(i), k) = rows[i].at("position").at(static_cast<std::size_t>(k));
    }
    return set;
}

}  // namespace

SubjectArchive decode_subject_archive(std::string_view manifest_text, const std::map<std::string, std::string>& files) {
    static constexpr SessionMode kModes[] = {SessionMode::kKiosk, SessionMode::kOperator};
    static constexpr SessionState kStates[] = {SessionState::kOpen, SessionState::kCompleted, SessionState::kAborted};
    static constexpr CaptureVerdict kVerdicts[] = {CaptureVerdict::kPending, CaptureVerdict::kAccepted,
                                                   CaptureVerdict::kRejected};
    static constexpr Provenance kProvenances[] = {Provenance::kOwn, Provenance::kBase, Provenance::kTransfer};
    if (manifest_text.size() > kMaxArchiveManifestBytes)
        throw_error(ErrorCode::kCorrupt, "import: manifest.json holds " + std::to_string(manifest_text.size()) +
                                             " bytes, more than the limit of " + std::to_string(kMaxArchiveManifestBytes));
    // Every JSON failure below (a missing key, a wrong type, a landmark file that does not parse) is
    // the archive's damage, one kCorrupt; facestation::Errors pass as they are.
    try {
        const json m = json::parse(manifest_text);
        check_manifest_format(m);
        auto file = [&](const json& rel) -> const std::string& {
            auto it = files.find(rel.get<std::string>());
            if (it == files.end())
                throw_error(ErrorCode::kCorrupt, "import: " + rel.get<std::string>() + " is not listed in the manifest");
            return it->second;
        };
        SubjectArchive a;
        const json& sj = m.at("subject");
        a.subject.pseudonym = sj.at("pseudonym");
        if (a.subject.pseudonym.empty()) throw_error(ErrorCode::kCorrupt, "import: the subject has no pseudonym");
        if (!sj.at("display_name").is_null()) a.subject.display_name = sj.at("display_name").get<std::string>();
        for (const auto& c : m.at("consents")) {
            ArchiveConsent ac{c.at("purposes"), c.at("operator"), c.at("given_ms").get<TimeMs>(), false, {}};
            if (!c.at("withdrawn_ms").is_null()) {
                ac.withdrawn = true;
                if (!c.at("withdrawn_by").is_null()) ac.withdrawn_by = c.at("withdrawn_by").get<std::string>();
            }
            a.consents.push_back(std::move(ac));
        }
        for (const auto& s : m.at("sessions")) {
            ArchiveSession as;
            as.session = NewSession{{}, s.at("station"), s.at("operator"), enum_from(s.at("mode"), kModes, "session mode"),
                                    s.at("started_ms").get<TimeMs>()};
            as.state = enum_from(s.at("state"), kStates, "session state");
            for (const auto& c : s.at("captures")) {
                ArchiveCapture ac;
                NewCapture& nc = ac.capture;
                nc.pose = c.at("pose");
                nc.attempt = c.at("attempt");
                nc.device_serials = c.at("device_serials").get<std::map<std::string, std::string>>();
                nc.settings_json = c.at("settings").dump();
                nc.quality = c.at("quality").get<std::map<std::string, double>>();
                nc.captured_ms = c.at("captured_ms").get<TimeMs>();
                nc.verdict = enum_from(c.at("verdict"), kVerdicts, "verdict");
                nc.verdict_reason = c.at("verdict_reason");
                for (const auto& f : c.at("files")) nc.files.push_back({f.at("role"), f.at("kind"), file(f.at("path"))});
                for (const auto& l : c.at("landmarks")) ac.landmarks.push_back(decode_landmark_entry(l, file(l.at("path"))));
                for (const auto& mj : c.at("meshes")) {
                    const std::string rel = mj.at("path");
                    MeshReadOptions options;
                    options.allow_non_manifold = true;
                    const auto format =
                        rel.size() > 4 && rel.substr(rel.size() - 4) == ".obj" ? MeshFormat::kObj : MeshFormat::kPly;
                    ac.meshes.emplace_back(mj.at("level").get<int>(), decode_mesh(file(mj.at("path")), format, "import " + rel, options));
                }
                as.captures.push_back(std::move(ac));
            }
            a.sessions.push_back(std::move(as));
        }
        for (const auto& d : m.at("displacements")) {
            ArchiveDisplacements ad;
            NewDisplacements& nd = ad.displacements;
            nd.pose = d.at("pose");
            nd.provenance = enum_from(d.at("provenance"), kProvenances, "provenance");
            nd.provenance_detail = d.at("provenance_detail");
            nd.D = decode_displacements(file(d.at("path")), "import " + d.at("path").get<std::string>());
            if (const auto& key = d.at("capture"); !key.is_null())
                ad.capture_key.emplace(key.at("session").get<std::size_t>(), key.at("pose").get<std::string>(),
                                       key.at("attempt").get<int>());
            a.displacements.push_back(std::move(ad));
        }
        return a;
    } catch (const json::exception& e) {
        throw_error(ErrorCode::kCorrupt, "import: malformed manifest.json: " + std::string(e.what()));
    }
}

}  // namespace facestation::storage
