// The repository API: each kind of record goes in and comes back, and the typed errors (unknown
// subject, duplicate capture, ...) are the ones catalogue.h promises.
#include "facestation/storage/catalogue.h"

#include "test_support.h"

namespace facestation::storage {
namespace {

using namespace testing;

class CatalogueTest : public ::testing::Test {
protected:
    TempDir dir_;
    Catalogue cat_{dir_.path(), create_options()};

    SessionId session_for(SubjectId s) {
        return cat_.records().open_session({s, "station-1", "op-anna", SessionMode::kOperator, {}});
    }
};

TEST(CatalogueOpen, MissingCatalogueIsNotFoundUnlessCreated) {
    TempDir dir;
    EXPECT_ERROR_CODE(Catalogue(dir / "none"), ErrorCode::kNotFound);
    Catalogue c(dir / "new", create_options());
    EXPECT_EQ(c.schema_version(), kSchemaVersion);
    EXPECT_TRUE(std::filesystem::exists(dir / "new" / "catalogue.db"));
    Catalogue again(dir / "new");
    EXPECT_EQ(again.info().subjects, 0);
}

TEST_F(CatalogueTest, SubjectsGetUniquePseudonymsAndAreSearchable) {
    const SubjectId a = cat_.registry().add_subject({"", std::string("Alice Example")});
    const SubjectId b = cat_.registry().add_subject({"S-FIXED001", {}});
    EXPECT_NE(cat_.registry().subject(a).pseudonym, cat_.registry().subject(b).pseudonym);
    EXPECT_EQ(cat_.registry().subject(a).pseudonym.rfind("S-", 0), 0u);
    EXPECT_EQ(*cat_.registry().subject(a).display_name, "Alice Example");
    EXPECT_FALSE(cat_.registry().subject(b).display_name);
    EXPECT_EQ(cat_.registry().find_subject(std::string("S-FIXED001"))->id, b);
    EXPECT_EQ(cat_.registry().resolve_subject(std::to_string(a.value)).id, a);
    EXPECT_EQ(cat_.registry().subjects().size(), 2u);
    EXPECT_EQ(cat_.registry().subjects({"alice", -1, 0}).size(), 1u);
    EXPECT_EQ(cat_.registry().subjects({"fixed", -1, 0}).front().id, b);
    EXPECT_EQ(cat_.registry().subjects({"", 1, 1}).front().id, b);
    EXPECT_ERROR_CODE(cat_.registry().add_subject({"S-FIXED001", {}}), ErrorCode::kInvalidArgument);
    EXPECT_ERROR_CODE(cat_.registry().subject(SubjectId(999)), ErrorCode::kNotFound);
    EXPECT_ERROR_CODE(cat_.registry().resolve_subject("nobody"), ErrorCode::kNotFound);
}

TEST_F(CatalogueTest, SubjectsKeepTheirKindAndProvenance) {
    const SubjectId scanned = cat_.registry().add_subject({});
    const SubjectId photo = cat_.registry().add_subject(
        {"", {}, SubjectKind::kReconstructed, R"({"photo_sha256":"ab12","method":"landmark-fit"})"});
    EXPECT_EQ(cat_.registry().subject(scanned).kind, SubjectKind::kScanned);
    EXPECT_EQ(cat_.registry().subject(scanned).provenance_json, "{}");
    EXPECT_EQ(cat_.registry().subject(photo).kind, SubjectKind::kReconstructed);
    EXPECT_EQ(cat_.registry().subject(photo).provenance_json, R"({"photo_sha256":"ab12","method":"landmark-fit"})");
    EXPECT_EQ(cat_.registry().subjects()[1].kind, SubjectKind::kReconstructed);
    EXPECT_ERROR_CODE(cat_.registry().add_subject({"", {}, SubjectKind::kArtificial, "[1,2]"}), ErrorCode::kInvalidArgument);
    EXPECT_ERROR_CODE(cat_.registry().add_subject({"", {}, SubjectKind::kArtificial, "{oops"}), ErrorCode::kInvalidArgument);
    EXPECT_EQ(cat_.registry().subjects().size(), 2u);  // nothing stored by the refused ones
}

TEST_F(CatalogueTest, ConsentIsRecordedAndWithdrawn) {
    const SubjectId s = cat_.registry().add_subject({});
    const ConsentId c = cat_.registry().record_consent(s, {"capture", "research"}, "op-anna");
    EXPECT_TRUE(cat_.registry().has_consent(s, "research"));
    EXPECT_FALSE(cat_.registry().has_consent(s, "model_training"));
    cat_.registry().withdraw_consent(c, "op-ben");
    EXPECT_FALSE(cat_.registry().has_consent(s, "research"));
    const auto records = cat_.registry().consents(s);
    ASSERT_EQ(records.size(), 1u);
    EXPECT_EQ(*records[0].withdrawn_by, "op-ben");
    EXPECT_ERROR_CODE(cat_.registry().withdraw_consent(c, "op-ben"), ErrorCode::kNotFound);
    EXPECT_ERROR_CODE(cat_.registry().record_consent(SubjectId(77), {"capture"}, "op"), ErrorCode::kNotFound);
}

TEST_F(CatalogueTest, CapturesKeepEveryFieldAndTheirFiles) {
    const SubjectId s = cat_.registry().add_subject({});
    const SessionId session = session_for(s);
    NewCapture nc = synthetic_capture(session, "neutral", 1, 42);
    nc.files.push_back({"texture", "png", random_bytes(43, 2000)});
    nc.verdict = CaptureVerdict::kRejected;
    nc.verdict_reason = "eyes closed";
    const CaptureId id = cat_.records().add_capture(nc);
    const Capture c = cat_.records().capture(id);
    EXPECT_EQ(c.subject, s);
    EXPECT_EQ(c.session, session);
    EXPECT_EQ(c.pose, "neutral");
    EXPECT_EQ(c.device_serials, nc.device_serials);
    EXPECT_EQ(c.quality, nc.quality);
    EXPECT_EQ(c.settings_json, nc.settings_json);
    EXPECT_EQ(c.verdict, CaptureVerdict::kRejected);
    EXPECT_EQ(c.verdict_reason, "eyes closed");
    ASSERT_EQ(c.files.size(), 2u);
    EXPECT_EQ(c.files[0].role, "scan");
    EXPECT_EQ(cat_.records().read_raw_file(c.files[0]), nc.files[0].bytes);
    EXPECT_EQ(cat_.records().read_raw_file(c.files[1]), nc.files[1].bytes);
    cat_.records().set_capture_verdict(id, CaptureVerdict::kAccepted, "");
    EXPECT_EQ(cat_.records().capture(id).verdict, CaptureVerdict::kAccepted);
    EXPECT_EQ(cat_.records().captures(session).size(), 1u);
    EXPECT_EQ(cat_.records().subject_captures(s).size(), 1u);
}

TEST_F(CatalogueTest, DuplicateCaptureIsRefusedAndUnknownSessionIsNotFound) {
    const SessionId session = session_for(cat_.registry().add_subject({}));
    cat_.records().add_capture(synthetic_capture(session, "smile", 1, 1));
    try {
        cat_.records().add_capture(synthetic_capture(session, "smile", 1, 2));
        FAIL() << "duplicate accepted";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
        EXPECT_NE(std::string(e.what()).find("duplicate capture"), std::string::npos) << e.what();
    }
    cat_.records().add_capture(synthetic_capture(session, "smile", 2, 3));  // a second attempt is fine
    EXPECT_ERROR_CODE(cat_.records().add_capture(synthetic_capture(SessionId(99), "smile", 1, 4)), ErrorCode::kNotFound);
    EXPECT_EQ(cat_.records().captures(session).size(), 2u);
}

TEST_F(CatalogueTest, LandmarkSetsKeepSourceAuthorAndPositions) {
    const CaptureId c = cat_.records().add_capture(synthetic_capture(session_for(cat_.registry().add_subject({})), "neutral", 1, 5));
    LandmarkSet set{{}, c, LandmarkSource::kManual, "op-anna", 0, landmark_names(), random_landmarks(7)};
    cat_.records().add_landmarks(set);
    set.source = LandmarkSource::kAuto;
    set.author = "detector-v2";
    set.positions = random_landmarks(8);
    cat_.records().add_landmarks(set);
    const auto sets = cat_.records().landmarks(c);
    ASSERT_EQ(sets.size(), 2u);
    EXPECT_EQ(sets[0].source, LandmarkSource::kManual);
    EXPECT_EQ(sets[0].author, "op-anna");
    EXPECT_TRUE(sets[0].positions == random_landmarks(7));
    EXPECT_TRUE(sets[1].positions == random_landmarks(8));
    EXPECT_EQ(sets[1].names, landmark_names());
    set.names.pop_back();
    EXPECT_ERROR_CODE(cat_.records().add_landmarks(set), ErrorCode::kInvalidArgument);
}

TEST_F(CatalogueTest, MeshesPerLevelShareTopologyAndRoundTrip) {
    const SessionId session = session_for(cat_.registry().add_subject({}));
    const CaptureId a = cat_.records().add_capture(synthetic_capture(session, "neutral", 1, 5));
    const CaptureId b = cat_.records().add_capture(synthetic_capture(session, "smile", 1, 6));
    cat_.records().put_mesh(a, 4, grid_mesh(1));
    cat_.records().put_mesh(b, 4, grid_mesh(2));
    cat_.records().put_mesh(a, 2, grid_mesh(3, 5));
    EXPECT_EQ(cat_.records().mesh_levels(a), (std::vector<int>{2, 4}));
    const Mesh m = *cat_.records().mesh(a, 4);
    EXPECT_TRUE(m.V == grid_mesh(1).V);
    EXPECT_TRUE(m.F == grid_mesh(1).F);
    EXPECT_FALSE(cat_.records().mesh(a, 3));
    cat_.records().put_mesh(a, 4, grid_mesh(9));  // replaces
    EXPECT_TRUE(cat_.records().mesh(a, 4)->V == grid_mesh(9).V);
    EXPECT_EQ(cat_.info().meshes, 3);
}

TEST_F(CatalogueTest, DisplacementsPerPoseWithProvenance) {
    const SubjectId s = cat_.registry().add_subject({});
    const CaptureId c = cat_.records().add_capture(synthetic_capture(session_for(s), "neutral", 1, 5));
    cat_.records().put_displacements({s, "neutral", c, Provenance::kOwn, "", random_displacements(1)});
    cat_.records().put_displacements({s, "smile", {}, Provenance::kTransfer, "model 3 from subject 1", random_displacements(2)});
    auto all = cat_.records().displacements(s);
    ASSERT_EQ(all.size(), 2u);
    EXPECT_EQ(all[0].pose, "neutral");
    EXPECT_EQ(*all[0].capture, c);
    EXPECT_TRUE(all[0].D == random_displacements(1));
    EXPECT_EQ(all[1].provenance, Provenance::kTransfer);
    EXPECT_EQ(all[1].provenance_detail, "model 3 from subject 1");
    cat_.records().put_displacements({s, "smile", {}, Provenance::kBase, "base face", random_displacements(3)});
    all = cat_.records().displacements(s);
    ASSERT_EQ(all.size(), 2u);
    EXPECT_TRUE(all[1].D == random_displacements(3));
    EXPECT_ERROR_CODE(
        cat_.records().put_displacements({SubjectId(50), "x", {}, Provenance::kOwn, "", random_displacements(1, 3)}),
        ErrorCode::kNotFound);
}

TEST_F(CatalogueTest, ModelsRememberTheirTrainingSet) {
    const SubjectId a = cat_.registry().add_subject({}), b = cat_.registry().add_subject({});
    const ModelId m = cat_.records().add_model({ModelKind::kPca, "pca-2026", "model-bytes", {a, b}});
    const auto models = cat_.records().models();
    ASSERT_EQ(models.size(), 1u);
    EXPECT_EQ(models[0].training_set, (std::vector<SubjectId>{a, b}));
    EXPECT_FALSE(models[0].stale);
    EXPECT_EQ(cat_.records().model_blob(m), "model-bytes");
    EXPECT_EQ(models[0].purpose, "");
    EXPECT_EQ(models[0].format_version, 1);
    cat_.records().add_model({ModelKind::kPca, "recon", "v2-bytes", {a}, "reconstruction", 2});
    EXPECT_EQ(cat_.records().models()[1].purpose, "reconstruction");
    EXPECT_EQ(cat_.records().models()[1].format_version, 2);
}

TEST_F(CatalogueTest, JobQueueClaimsOldestFirstAndCountsAttempts) {
    const SubjectId s = cat_.registry().add_subject({});
    const JobId first = cat_.job_queue().enqueue_job("correspond", s, {});
    const JobId second = cat_.job_queue().enqueue_job("displacements", s, {});
    auto job = cat_.job_queue().claim_job();
    ASSERT_TRUE(job);
    EXPECT_EQ(job->id, first);
    EXPECT_EQ(job->state, JobState::kRunning);
    EXPECT_EQ(job->attempts, 1);
    cat_.job_queue().finish_job(first, false, "projection failed");
    EXPECT_EQ(cat_.job_queue().claim_job()->id, second);
    EXPECT_FALSE(cat_.job_queue().claim_job());
    EXPECT_EQ(cat_.job_queue().jobs()[0].last_error, "projection failed");
    EXPECT_EQ(cat_.job_queue().jobs()[0].state, JobState::kFailed);
}

TEST_F(CatalogueTest, WriteBatchCommitsTogetherOrNotAtAll) {
    EXPECT_THROW(cat_.write_batch([&] {
        cat_.registry().add_subject({"S-BATCH1", {}});
        cat_.registry().add_subject({"S-BATCH1", {}});  // duplicate: the whole batch rolls back
    }),
                 Error);
    EXPECT_TRUE(cat_.registry().subjects().empty());
    cat_.write_batch([&] {
        cat_.registry().add_subject({"S-BATCH1", {}});
        cat_.registry().add_subject({"S-BATCH2", {}});
    });
    EXPECT_EQ(cat_.registry().subjects().size(), 2u);
}

TEST_F(CatalogueTest, AuditLogNamesActorAndActionWithoutPersonalData) {
    const SubjectId s = cat_.registry().add_subject({"S-AUDIT01", std::string("Private Name")});
    cat_.registry().record_consent(s, {"capture"}, "op-anna");
    const auto log = cat_.audit().audit_log();
    ASSERT_GE(log.size(), 2u);
    EXPECT_EQ(log[0].action, "consent.record");
    EXPECT_EQ(log[1].action, "subject.create");
    EXPECT_EQ(log[1].actor, "test");
    EXPECT_EQ(log[1].target_id, s.value);
    for (const auto& e : log) {
        EXPECT_EQ(e.detail_json.find("Private"), std::string::npos);
        EXPECT_EQ(e.detail_json.find("S-AUDIT01"), std::string::npos);
    }
}

TEST(CatalogueReadOnly, RefusesWrites) {
    TempDir dir;
    { Catalogue c(dir.path(), create_options()); }
    CatalogueOptions ro;
    ro.read_only = true;
    Catalogue c(dir.path(), ro);
    EXPECT_ERROR_CODE(c.registry().add_subject({}), ErrorCode::kInvalidArgument);
    EXPECT_TRUE(c.registry().subjects().empty());
}

}  // namespace
}  // namespace facestation::storage
