// Export of a subject to a folder and import into another catalogue: everything comes back, the
// manifest's checksums are enforced, and importing a subject twice is refused.
#include "facestation/storage/subject_archive.h"

#include <nlohmann/json.hpp>

#include "../source_dir.h"
#include "archive_pack.h"
#include "facestation/core/mesh_io.h"
#include "facestation/storage/sha256.h"
#include "test_support.h"

namespace facestation::storage {
namespace {

using namespace testing;

struct Exported {
    SubjectId subject;
    CaptureId capture;
};

Exported fill(Catalogue& cat) {
    const SubjectId s = cat.registry().add_subject({"S-EXPORT01", std::string("Export Person")});
    const ConsentId consent = cat.registry().record_consent(s, {"capture", "research"}, "op-anna");
    cat.registry().record_consent(s, {"model_training"}, "op-anna");
    cat.registry().withdraw_consent(consent, "op-ben");
    const SessionId session = cat.records().open_session({s, "station-2", "op-anna", SessionMode::kKiosk, {}});
    NewCapture nc = synthetic_capture(session, "neutral", 1, 21);
    nc.files.push_back({"texture", "png", random_bytes(22, 3000)});
    const CaptureId c = cat.records().add_capture(nc);
    cat.records().add_capture(synthetic_capture(session, "smile", 2, 23));
    cat.records().add_landmarks({{}, c, LandmarkSource::kManual, "op-anna", 0, landmark_names(), random_landmarks(24)});
    cat.records().put_mesh(c, 4, grid_mesh(25));
    cat.records().put_displacements({s, "neutral", c, Provenance::kOwn, "", random_displacements(26)});
    cat.records().set_session_state(session, SessionState::kCompleted);
    return {s, c};
}

TEST(CatalogueSubjectArchive, ExportThenImportRestoresTheSubject) {
    TempDir dir;
    Catalogue source(dir / "a", create_options());
    const auto e = fill(source);
    const auto report = export_subject(source, e.subject, dir / "out");
    EXPECT_EQ(report.files, 6);  // scan, texture, landmarks, mesh; smile's scan; the matrix
    EXPECT_TRUE(std::filesystem::exists(dir / "out" / "manifest.json"));
    EXPECT_TRUE(std::filesystem::exists(dir / "out" / "captures" / "1" / "texture.png"));
    EXPECT_NO_THROW(read_mesh(dir / "out" / "captures" / "1" / "mesh_level4.ply"));

    Catalogue target(dir / "b", create_options());
    const SubjectId s = import_subject(target, dir / "out");
    const Subject subject = target.registry().subject(s);
    EXPECT_EQ(subject.pseudonym, "S-EXPORT01");
    EXPECT_EQ(*subject.display_name, "Export Person");
    const auto consents = target.registry().consents(s);
    ASSERT_EQ(consents.size(), 2u);
    EXPECT_TRUE(consents[0].withdrawn_ms);
    EXPECT_FALSE(target.registry().has_consent(s, "research"));
    EXPECT_TRUE(target.registry().has_consent(s, "model_training"));
    const auto sessions = target.records().sessions(s);
    ASSERT_EQ(sessions.size(), 1u);
    EXPECT_EQ(sessions[0].mode, SessionMode::kKiosk);
    EXPECT_EQ(sessions[0].state, SessionState::kCompleted);
    const auto captures = target.records().captures(sessions[0].id);
    ASSERT_EQ(captures.size(), 2u);
    const Capture original = source.records().capture(e.capture);
    EXPECT_EQ(captures[0].captured_ms, original.captured_ms);
    EXPECT_EQ(captures[0].device_serials, original.device_serials);
    ASSERT_EQ(captures[0].files.size(), 2u);
    for (std::size_t i = 0; i < 2; ++i) EXPECT_EQ(captures[0].files[i].sha256, original.files[i].sha256);
    EXPECT_TRUE(target.records().landmarks(captures[0].id)[0].positions == random_landmarks(24));
    const Mesh m = *target.records().mesh(captures[0].id, 4);
    EXPECT_LT((m.V - grid_mesh(25).V).cwiseAbs().maxCoeff(), 1e-4);  // PLY carries float32
    EXPECT_TRUE(m.F == grid_mesh(25).F);
    const auto d = target.records().displacements(s);
    ASSERT_EQ(d.size(), 1u);
    EXPECT_TRUE(d[0].D == random_displacements(26));
    EXPECT_EQ(*d[0].capture, captures[0].id);
    EXPECT_TRUE(target.maintenance().check().ok());

    EXPECT_ERROR_CODE(import_subject(target, dir / "out"), ErrorCode::kInvalidArgument);
}

// An automatic fit travels with its confidences and review state; its model id is the source
// catalogue's own and does not.
TEST(CatalogueSubjectArchive, AnAutomaticFitKeepsItsConfidencesAndReviewState) {
    TempDir dir;
    Catalogue source(dir / "a", create_options());
    const auto e = fill(source);
    LandmarkSet fit{{}, e.capture, LandmarkSource::kAuto, "landmarks model", 0, landmark_names(), random_landmarks(27)};
    fit.model = source.records().add_model(NewModel(ModelKind::kPca, "lm", "blob", {e.subject}, "landmarks", 1));
    for (int i = 0; i < 48; ++i) fit.confidence.push_back((i % 7) / 6.0);
    fit.overall_confidence = 0.42;
    fit.review = LandmarkReview::kNeeded;
    fit.review_reasons = "head turned 31 deg";
    source.records().add_landmarks(fit);
    export_subject(source, e.subject, dir / "out");
    Catalogue target(dir / "b", create_options());
    const SubjectId s = import_subject(target, dir / "out");
    const auto captures = target.records().subject_captures(s);
    std::vector<LandmarkSet> sets;
    for (const auto& c : captures)
        if (c.pose == "neutral") sets = target.records().landmarks(c.id);
    ASSERT_EQ(sets.size(), 2u);
    EXPECT_EQ(sets[0].review, LandmarkReview::kNone);
    EXPECT_TRUE(sets[0].confidence.empty());
    EXPECT_EQ(sets[1].source, LandmarkSource::kAuto);
    EXPECT_FALSE(sets[1].model.has_value());
    ASSERT_EQ(sets[1].confidence.size(), 48u);
    EXPECT_DOUBLE_EQ(sets[1].confidence[5], 5 / 6.0);
    EXPECT_DOUBLE_EQ(*sets[1].overall_confidence, 0.42);
    EXPECT_EQ(sets[1].review, LandmarkReview::kNeeded);
    EXPECT_EQ(sets[1].review_reasons, "head turned 31 deg");
    EXPECT_EQ(target.records().captures_needing_landmark_review().size(), 1u);
}

TEST(CatalogueSubjectArchive, ImportRefusesATamperedFileAndWritesNothing) {
    TempDir dir;
    Catalogue source(dir / "a", create_options());
    const auto e = fill(source);
    export_subject(source, e.subject, dir / "out");
    {
        std::ofstream f(dir / "out" / "captures" / "1" / "scan.ply", std::ios::binary | std::ios::app);
        f << "x";
    }
    Catalogue target(dir / "b", create_options());
    EXPECT_ERROR_CODE(import_subject(target, dir / "out"), ErrorCode::kCorrupt);
    EXPECT_TRUE(target.registry().subjects().empty());
    EXPECT_TRUE(target.files().list().empty());
}

TEST(CatalogueSubjectArchive, ImportOfAHostileMeshIsOneErrorAndLeavesNoOrphanFile) {
    TempDir dir;
    Catalogue source(dir / "a", create_options());
    const auto e = fill(source);
    export_subject(source, e.subject, dir / "out");
    // The 307-byte PLY whose vertex count wraps when tripled, in place of the exported mesh, its
    // checksum updated as an attacker would: once a heap corruption and orphan files in the store.
    auto manifest = nlohmann::json::parse(slurp(dir / "out" / "manifest.json"));
    std::string mesh_path;
    for (const auto& s : manifest["sessions"])
        for (const auto& c : s["captures"])
            for (const auto& m : c["meshes"]) mesh_path = m["path"];
    ASSERT_FALSE(mesh_path.empty());
    std::string ply = "ply\nformat binary_little_endian 1.0\nelement vertex 6148914691236517206\nproperty float x\nproperty float y\n"
                      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
    ply.resize(307, '\x01');
    std::ofstream(dir / "out" / mesh_path, std::ios::binary | std::ios::trunc) << ply;
    for (auto& f : manifest["files"])
        if (f["path"] == mesh_path) f["sha256"] = sha256_hex(ply), f["size"] = ply.size();
    std::ofstream(dir / "out" / "manifest.json", std::ios::trunc) << manifest.dump();
    Catalogue target(dir / "b", create_options());
    EXPECT_ERROR_CODE(import_subject(target, dir / "out"), ErrorCode::kInvalidArgument);
    EXPECT_TRUE(target.registry().subjects().empty());
    EXPECT_TRUE(target.files().list().empty());
}

TEST(CatalogueSubjectArchive, ImportRefusesANewerExportFormat) {
    TempDir dir;
    Catalogue source(dir / "a", create_options());
    const auto e = fill(source);
    export_subject(source, e.subject, dir / "out");
    auto manifest = nlohmann::json::parse(slurp(dir / "out" / "manifest.json"));
    manifest["version"] = kExportFormatVersion + 1;
    std::ofstream(dir / "out" / "manifest.json") << manifest.dump();
    Catalogue target(dir / "b", create_options());
    EXPECT_ERROR_CODE(import_subject(target, dir / "out"), ErrorCode::kUnsupported);
    EXPECT_TRUE(target.registry().subjects().empty());
}

TEST(CatalogueSubjectArchive, ExportRefusesANonEmptyFolder) {
    TempDir dir;
    Catalogue source(dir / "a", create_options());
    const auto e = fill(source);
    std::filesystem::create_directories(dir / "out");
    std::ofstream(dir / "out" / "something") << "x";
    EXPECT_ERROR_CODE(export_subject(source, e.subject, dir / "out"), ErrorCode::kInvalidArgument);
    EXPECT_ERROR_CODE(import_subject(source, dir / "nowhere"), ErrorCode::kNotFound);
}

// The manifest's sizes are checked against the files, and a file beyond the limits is refused from its
// size on disk, unread (a sparse file here: it takes no disk space).
TEST(CatalogueSubjectArchive, ImportChecksSizesBeforeReadingAFile) {
    TempDir dir;
    Catalogue source(dir / "a", create_options());
    const auto e = fill(source);
    export_subject(source, e.subject, dir / "out");
    auto manifest = nlohmann::json::parse(slurp(dir / "out" / "manifest.json"));
    const std::string texture = "captures/1/texture.png";
    for (auto& f : manifest["files"])
        if (f["path"] == texture) f["size"] = f["size"].get<std::int64_t>() + 1;
    std::ofstream(dir / "out" / "manifest.json", std::ios::trunc) << manifest.dump();
    Catalogue target(dir / "b", create_options());
    try {
        import_subject(target, dir / "out");
        ADD_FAILURE() << "accepted";
    } catch (const Error& err) {
        EXPECT_EQ(err.code(), ErrorCode::kCorrupt);
        EXPECT_NE(std::string(err.what()).find(texture + " holds 3000 bytes, the manifest says 3001"), std::string::npos) << err.what();
    }
    std::filesystem::resize_file(dir / "out" / texture, kMaxArchiveFileBytes + 1);
    try {
        import_subject(target, dir / "out");
        ADD_FAILURE() << "accepted";
    } catch (const Error& err) {
        EXPECT_EQ(err.code(), ErrorCode::kCorrupt);
        EXPECT_NE(std::string(err.what()).find("more than the limit of 1073741824"), std::string::npos) << err.what();
    }
    EXPECT_TRUE(target.registry().subjects().empty());
    EXPECT_TRUE(target.files().list().empty());
}

// The archive fuzzer's committed seeds are real exports (archive_pack.h) that decode in full: a seed
// the reader refused would leave the fuzzer exploring nothing but the manifest's first checks.
TEST(CatalogueSubjectArchive, TheFuzzerSeedsAreArchivesThatDecode) {
    const auto corpus = std::filesystem::path(facestation_test_source_dir()) / "storage/fuzz/corpus/archive";
    const std::string packed = slurp(corpus / "small_export");
    const auto [manifest, files] = fuzz::unpack_archive(packed);
    EXPECT_EQ(files.size(), 7u);  // two scans, a texture, two landmark sets, a mesh; the matrix
    const SubjectArchive a = decode_subject_archive(manifest, files);
    EXPECT_EQ(a.subject.pseudonym, "S-SEED01");
    ASSERT_EQ(a.consents.size(), 2u);
    EXPECT_TRUE(a.consents[0].withdrawn);
    ASSERT_EQ(a.sessions.size(), 1u);
    ASSERT_EQ(a.sessions[0].captures.size(), 2u);
    const ArchiveCapture& neutral = a.sessions[0].captures[0];
    EXPECT_EQ(neutral.capture.files.size(), 2u);
    ASSERT_EQ(neutral.landmarks.size(), 2u);
    EXPECT_EQ(neutral.landmarks[1].review, LandmarkReview::kNeeded);
    ASSERT_EQ(neutral.meshes.size(), 1u);
    EXPECT_EQ(neutral.meshes[0].second.V.rows(), 9);
    ASSERT_EQ(a.displacements.size(), 1u);
    EXPECT_EQ(a.displacements[0].displacements.D.rows(), 9);
    EXPECT_TRUE(a.displacements[0].capture_key.has_value());
    const std::string empty = slurp(corpus / "empty_subject");
    const auto [empty_manifest, no_files] = fuzz::unpack_archive(empty);
    EXPECT_EQ(decode_subject_archive(empty_manifest, no_files).subject.pseudonym, "S-EMPTY1");
    // Without the files the manifest names, the decode stops at the first with a one-line error.
    EXPECT_ERROR_CODE(decode_subject_archive(manifest, {}), ErrorCode::kCorrupt);
}

}  // namespace
}  // namespace facestation::storage
