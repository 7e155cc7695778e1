// Schema migrations: a catalogue of the first schema version, with data in it, is upgraded in
// place without losing anything, as is a version-3 one to the landmark fits of version 4; a catalogue
// from a newer build is refused.
#include <sqlite3.h>

#include "test_support.h"

namespace facestation::storage {
namespace {

using namespace testing;

// The one row the version-1 API cannot write any more (displacements gained provenance columns in
// version 2), inserted as a version-1 build did.
void insert_v1_displacements(const std::filesystem::path& dir, SubjectId s, CaptureId c, const Displacements& D) {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open((dir / "catalogue.db").c_str(), &db), SQLITE_OK);
    sqlite3_stmt* st = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(db,
                                 "INSERT INTO displacements(subject_id, pose, capture_id, rows, blob, created_ms) "
                                 "VALUES (?, 'neutral', ?, ?, ?, 1)",
                                 -1, &st, nullptr),
              SQLITE_OK)
        << sqlite3_errmsg(db);
    const std::string blob = encode_displacements(D);
    sqlite3_bind_int64(st, 1, s.value);
    sqlite3_bind_int64(st, 2, c.value);
    sqlite3_bind_int64(st, 3, D.rows());
    sqlite3_bind_blob(st, 4, blob.data(), static_cast<int>(blob.size()), SQLITE_TRANSIENT);
    EXPECT_EQ(sqlite3_step(st), SQLITE_DONE) << sqlite3_errmsg(db);
    sqlite3_finalize(st);
    sqlite3_close(db);
}

// Subjects gained kind and provenance columns in version 3: the version-1 subject, its consent and
// its session as a version-1 build wrote them.
void insert_v1_subject(const std::filesystem::path& dir) {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open((dir / "catalogue.db").c_str(), &db), SQLITE_OK);
    EXPECT_EQ(sqlite3_exec(db,
                           "INSERT INTO subjects(id, pseudonym, display_name, created_ms) "
                           "VALUES (1, 'S-OLD00001', 'Old Timer', 1);"
                           "INSERT INTO consents(subject_id, purposes, given_ms, operator) "
                           "VALUES (1, '[\"capture\"]', 1, 'op');"
                           "INSERT INTO sessions(id, subject_id, station, operator, mode, state, started_ms) "
                           "VALUES (1, 1, 'station-1', 'op', 'kiosk', 'open', 1);",
                           nullptr, nullptr, nullptr),
              SQLITE_OK)
        << sqlite3_errmsg(db);
    sqlite3_close(db);
}

void set_user_version(const std::filesystem::path& dir, int version) {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open((dir / "catalogue.db").c_str(), &db), SQLITE_OK);
    const std::string sql = "PRAGMA user_version = " + std::to_string(version);
    EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(db);
}

TEST(CatalogueMigration, UpgradesAVersion1CatalogueWithData) {
    TempDir dir;
    SubjectId s;
    CaptureId c;
    {
        CatalogueOptions v1 = create_options();
        v1.schema_version = 1;
        Catalogue old(dir.path(), v1);
        ASSERT_EQ(old.schema_version(), 1);
        insert_v1_subject(dir.path());
        s = SubjectId(1);
        const SessionId session(1);
        c = old.records().add_capture(synthetic_capture(session, "neutral", 1, 11));
        old.records().add_landmarks({{}, c, LandmarkSource::kSimulated, "sim", 0, landmark_names(), random_landmarks(3)});
        old.records().put_mesh(c, 4, grid_mesh(4));
    }
    insert_v1_displacements(dir.path(), s, c, random_displacements(12));

    Catalogue cat(dir.path());
    EXPECT_EQ(cat.schema_version(), kSchemaVersion);
    EXPECT_EQ(*cat.registry().subject(s).display_name, "Old Timer");
    EXPECT_EQ(cat.registry().subject(s).kind, SubjectKind::kScanned);  // every subject before version 3 was scanned
    EXPECT_EQ(cat.registry().subject(s).provenance_json, "{}");
    EXPECT_EQ(cat.registry().consents(s).size(), 1u);
    EXPECT_EQ(cat.records().captures(cat.records().sessions(s)[0].id)[0].files.size(), 1u);
    EXPECT_TRUE(cat.records().landmarks(c)[0].positions == random_landmarks(3));
    EXPECT_TRUE(cat.records().mesh(c, 4)->V == grid_mesh(4).V);
    const auto d = cat.records().displacements(s);
    ASSERT_EQ(d.size(), 1u);
    EXPECT_EQ(d[0].provenance, Provenance::kOwn);  // version-1 matrices were all computed from own captures
    EXPECT_TRUE(d[0].D == random_displacements(12));
    EXPECT_EQ(cat.audit().audit_log().back().action, "schema.migrate");
    // and the new tables work
    cat.job_queue().enqueue_job("correspond", s, c);
    EXPECT_EQ(cat.job_queue().jobs().size(), 1u);
    const auto report = cat.maintenance().check();
    EXPECT_TRUE(report.ok()) << (report.errors.empty() ? "" : report.errors[0]);
}

// Version 4 (automatic landmarks): a version-3 catalogue's landmark sets come through unchanged (no
// model, no confidences, no review asked), the new columns then hold an automatic fit, its model is a
// foreign key that `check` verifies, and a version-3 handle refuses what it cannot store.
TEST(CatalogueMigration, UpgradesAVersion3CatalogueToLandmarkFits) {
    TempDir dir;
    CaptureId c;
    ModelId model;
    {
        CatalogueOptions v3 = create_options();
        v3.schema_version = 3;
        Catalogue old(dir.path(), v3);
        ASSERT_EQ(old.schema_version(), 3);
        const SubjectId s = old.registry().add_subject({});
        const SessionId session = old.records().open_session({s, "station-1", "op", SessionMode::kOperator, std::nullopt});
        c = old.records().add_capture(synthetic_capture(session, "neutral", 1, 21));
        old.records().add_landmarks({{}, c, LandmarkSource::kManual, "op-anna", 0, landmark_names(), random_landmarks(5)});
        model = old.records().add_model(NewModel(ModelKind::kPca, "lm", "blob", {s}, "landmarks", 1));
        LandmarkSet fit{{}, c, LandmarkSource::kAuto, "auto", 0, landmark_names(), random_landmarks(6)};
        fit.model = model;
        try {
            old.records().add_landmarks(fit);
            FAIL() << "a version-3 catalogue stored a model id";
        } catch (const Error& e) {
            EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument) << e.what();
        }
        EXPECT_TRUE(old.records().captures_needing_landmark_review().empty());
    }
    Catalogue cat(dir.path());
    EXPECT_EQ(cat.schema_version(), kSchemaVersion);  // through 4 (landmark fits) and on
    auto sets = cat.records().landmarks(c);
    ASSERT_EQ(sets.size(), 1u);
    EXPECT_EQ(sets[0].source, LandmarkSource::kManual);
    EXPECT_FALSE(sets[0].model.has_value());
    EXPECT_TRUE(sets[0].confidence.empty());
    EXPECT_FALSE(sets[0].overall_confidence.has_value());
    EXPECT_EQ(sets[0].review, LandmarkReview::kNone);
    EXPECT_TRUE(sets[0].positions == random_landmarks(5));
    EXPECT_TRUE(cat.records().captures_needing_landmark_review().empty());

    LandmarkSet fit{{}, c, LandmarkSource::kAuto, "landmarks model lm", 0, landmark_names(), random_landmarks(6)};
    fit.model = model;
    for (int i = 0; i < 48; ++i) fit.confidence.push_back(i / 47.0);
    fit.overall_confidence = 0.31;
    fit.review = LandmarkReview::kNeeded;
    fit.review_reasons = "left cheek missing";
    const LandmarkSetId fit_id = cat.records().add_landmarks(fit);
    sets = cat.records().landmarks(c);
    ASSERT_EQ(sets.size(), 2u);
    EXPECT_EQ(sets[1].model, model);
    ASSERT_EQ(sets[1].confidence.size(), 48u);
    EXPECT_DOUBLE_EQ(sets[1].confidence[47], 1.0);
    EXPECT_DOUBLE_EQ(sets[1].confidence[10], 10 / 47.0);
    EXPECT_DOUBLE_EQ(*sets[1].overall_confidence, 0.31);
    EXPECT_EQ(sets[1].review, LandmarkReview::kNeeded);
    EXPECT_EQ(sets[1].review_reasons, "left cheek missing");
    ASSERT_EQ(cat.records().captures_needing_landmark_review().size(), 1u);
    EXPECT_EQ(cat.records().captures_needing_landmark_review()[0], c);
    cat.records().set_landmark_review(fit_id, LandmarkReview::kReviewed);
    EXPECT_EQ(cat.records().landmarks(c)[1].review, LandmarkReview::kReviewed);
    EXPECT_TRUE(cat.records().captures_needing_landmark_review().empty());

    // Bad fits are refused: an unknown model, a confidence per landmark that is not, one outside [0, 1].
    LandmarkSet bad = fit;
    bad.model = ModelId(model.value + 100);
    EXPECT_THROW(cat.records().add_landmarks(bad), Error);
    bad = fit;
    bad.confidence.pop_back();
    EXPECT_THROW(cat.records().add_landmarks(bad), Error);
    bad = fit;
    bad.confidence[3] = 1.5;
    EXPECT_THROW(cat.records().add_landmarks(bad), Error);
    EXPECT_EQ(cat.records().landmarks(c).size(), 2u);
    EXPECT_EQ(cat.audit().audit_log().front().action, "landmarks.review");  // newest first
    const auto report = cat.maintenance().check();
    EXPECT_TRUE(report.ok()) << (report.errors.empty() ? "" : report.errors[0]);
}

TEST(CatalogueMigration, RefusesACatalogueFromANewerBuild) {
    TempDir dir;
    { Catalogue c(dir.path(), create_options()); }
    set_user_version(dir.path(), kSchemaVersion + 1);
    try {
        Catalogue c(dir.path());
        FAIL() << "newer schema accepted";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::kUnsupported) << e.what();
        EXPECT_NE(std::string(e.what()).find("newer than this build"), std::string::npos) << e.what();
    }
}

TEST(CatalogueMigration, StoredBlobWithUnknownVersionIsRefusedOnLoad) {
    TempDir dir;
    Catalogue cat(dir.path(), create_options());
    const SubjectId s = cat.registry().add_subject({});
    cat.records().put_displacements({s, "neutral", {}, Provenance::kOwn, "", random_displacements(1, 30)});
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open((dir / "catalogue.db").c_str(), &db), SQLITE_OK);
    // version field lives at bytes 4-5 of the blob header
    ASSERT_EQ(sqlite3_exec(db, "UPDATE displacements SET blob = substr(blob, 1, 4) || x'0900' || substr(blob, 7)",
                           nullptr, nullptr, nullptr),
              SQLITE_OK);
    sqlite3_close(db);
    try {
        cat.records().displacements(s);
        FAIL() << "blob version 9 accepted";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::kUnsupported) << e.what();
        EXPECT_NE(std::string(e.what()).find("version 9"), std::string::npos) << e.what();
    }
    const auto report = cat.maintenance().check();
    EXPECT_FALSE(report.ok());
}

}  // namespace
}  // namespace facestation::storage
