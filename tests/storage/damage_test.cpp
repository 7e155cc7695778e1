// A catalogue that knows it was damaged, ids that are never given twice, jobs that belong to a live
// worker, and erasure that finishes: a lost or emptied catalogue.db beside a full file store is refused
// by every opener (init and check too), gc refuses while acknowledged captures are missing and moves
// what it removes to a quarantine, the erased person's ids go to nobody else, a job a live process runs
// is never requeued, and an erasure held back by a reader finishes when run again.
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include "test_support.h"

namespace facestation::storage {
namespace {

using namespace testing;

struct Filled {
    SubjectId subject;
    SessionId session;
    std::vector<CaptureId> captures;
};

Filled fill(Catalogue& cat, const std::string& pseudonym, int captures, std::uint64_t seed) {
    Filled f;
    f.subject = cat.registry().add_subject({pseudonym, {}});
    cat.registry().record_consent(f.subject, {"capture"}, "op");
    f.session = cat.records().open_session({f.subject, "station-1", "op", SessionMode::kOperator, {}});
    for (int k = 0; k < captures; ++k) f.captures.push_back(cat.records().add_capture(synthetic_capture(f.session, "pose" + std::to_string(k), 1, seed * 10 + k)));
    return f;
}

std::string message_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return std::string(error_code_name(e.code())) + ": " + e.what();
    }
    return "accepted";
}

TEST(CatalogueDamage, AnEmptiedOrMissingDatabaseBesideStoredFilesIsRefusedByEveryOpener) {
    TempDir dir;
    { Catalogue cat(dir.path(), create_options()); fill(cat, "S-EMPTY001", 3, 1); }
    const auto db = dir / "catalogue.db";
    std::filesystem::resize_file(db, 0);  // truncate -s 0 catalogue.db
    std::filesystem::remove(dir / "catalogue.db-wal");
    std::filesystem::remove(dir / "catalogue.db-shm");
    for (const bool create : {false, true}) {
        CatalogueOptions o;
        o.create = create;  // `catalogue init` opens with create
        const std::string m = message_of([&] { Catalogue c(dir.path(), o); });
        EXPECT_EQ(m.rfind("corrupt: ", 0), 0u) << m;
        EXPECT_NE(m.find("catalogue.db is empty (0 bytes) but the file store"), std::string::npos) << m;
        EXPECT_NE(m.find("holds 3 files"), std::string::npos) << m;
    }
    CatalogueOptions ro;
    ro.read_only = true;  // `catalogue check`
    EXPECT_ERROR_CODE(Catalogue(dir.path(), ro), ErrorCode::kCorrupt);
    EXPECT_EQ(std::filesystem::file_size(db), 0u);  // nobody migrated it into a new, empty catalogue
    std::filesystem::remove(db);
    const std::string m = message_of([&] { Catalogue c(dir.path(), create_options()); });
    EXPECT_NE(m.find("catalogue.db is missing but the file store"), std::string::npos) << m;
    EXPECT_FALSE(std::filesystem::exists(db));
    EXPECT_EQ(std::distance(std::filesystem::recursive_directory_iterator(dir / "files"), {}), 3 + 3);  // 3 files in 3 folders
}

TEST(CatalogueDamage, AnEmptyDatabaseWithAnEmptyStoreIsStillNotACatalogueUnlessInitMakesOne) {
    TempDir dir;
    std::ofstream(dir / "catalogue.db").flush();
    EXPECT_ERROR_CODE(Catalogue(dir.path()), ErrorCode::kCorrupt);
    Catalogue made(dir.path(), create_options());
    EXPECT_EQ(made.schema_version(), kSchemaVersion);
}

TEST(CatalogueDamage, GcRefusesWhileAcknowledgedCapturesAreMissingAndQuarantinesWhatItRemoves) {
    TempDir dir;
    Catalogue cat(dir.path(), create_options());
    const Filled f = fill(cat, "S-GC000001", 2, 2);
    // A capture an enrolment's state file acknowledged, lost from the database (as a damaged WAL loses it).
    const std::vector<ExpectedCapture> expected{{f.captures[0], "enrolment-1.json (pose pose0)"}, {CaptureId(f.captures[1].value + 5), "enrolment-1.json (pose joy)"}};
    const std::string orphan = cat.files().put(random_bytes(9, 1000));
    const std::string m = message_of([&] { cat.maintenance().collect_garbage({expected}); });
    EXPECT_EQ(m.rfind("corrupt: gc refused: capture " + std::to_string(f.captures[1].value + 5) + " acknowledged in enrolment-1.json (pose joy)", 0), 0u) << m;
    EXPECT_TRUE(std::filesystem::exists(cat.files().path_of(orphan)));
    const auto report = cat.maintenance().check(false, expected);
    ASSERT_FALSE(report.ok());
    EXPECT_NE(report.errors.front().find("is missing from the catalogue"), std::string::npos);

    const GarbageReport r = cat.maintenance().collect_garbage({{expected[0]}});
    EXPECT_EQ(r.files_removed, 1);
    EXPECT_FALSE(std::filesystem::exists(cat.files().path_of(orphan)));
    ASSERT_FALSE(r.quarantine.empty());
    EXPECT_EQ(r.quarantine.parent_path(), dir / "quarantine");
    EXPECT_EQ(slurp(r.quarantine / orphan), random_bytes(9, 1000));  // can be moved back
    EXPECT_TRUE(cat.maintenance().check().ok());
}

TEST(CatalogueDamage, GcRefusesWhenTheAuditLogRecordsMoreCapturesThanTheRows) {
    TempDir dir;
    {
        Catalogue cat(dir.path(), create_options());
        fill(cat, "S-AUDIT001", 3, 3);
    }
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open((dir / "catalogue.db").c_str(), &db), SQLITE_OK);
    // Rows gone without an erasure (a damaged table), their audit entries kept.
    ASSERT_EQ(sqlite3_exec(db, "PRAGMA foreign_keys = ON; DELETE FROM captures WHERE pose <> 'pose0'", nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(db);
    Catalogue cat(dir.path());
    const std::string m = message_of([&] { cat.maintenance().collect_garbage(); });
    EXPECT_NE(m.find("records 3 captures added and 0 erased, but 1 are in the catalogue"), std::string::npos) << m;
    EXPECT_EQ(cat.files().list().size(), 3u);
    EXPECT_FALSE(cat.maintenance().check(false).ok());
}

TEST(CatalogueDamage, GcDeletesQuarantineFoldersOlderThanTheStatedTime) {
    TempDir dir;
    Catalogue cat(dir.path(), create_options());
    const auto old_ms = now_ms() - (kQuarantineDays + 1) * 24 * 3600 * 1000;
    const auto recent_ms = now_ms() - 3600 * 1000;
    std::filesystem::create_directories(dir / "quarantine" / ("gc-" + std::to_string(old_ms)));
    std::filesystem::create_directories(dir / "quarantine" / ("gc-" + std::to_string(recent_ms)));
    EXPECT_EQ(cat.maintenance().collect_garbage().quarantine_purged, 1);
    EXPECT_FALSE(std::filesystem::exists(dir / "quarantine" / ("gc-" + std::to_string(old_ms))));
    EXPECT_TRUE(std::filesystem::exists(dir / "quarantine" / ("gc-" + std::to_string(recent_ms))));
}

TEST(CatalogueIds, NoIdAnErasedSubjectHadIsGivenAgain) {
    TempDir dir;
    Catalogue cat(dir.path(), create_options());
    fill(cat, "S-IDS00001", 1, 4);
    const Filled gone = fill(cat, "S-IDS00002", 3, 5);
    const JobId job = cat.job_queue().enqueue_job("process_subject", gone.subject, std::nullopt);
    const auto set = cat.records().add_landmarks({{}, gone.captures[0], LandmarkSource::kManual, "op", 0, landmark_names(), random_landmarks(1)});
    cat.maintenance().erase_subject(gone.subject);
    const Filled next = fill(cat, "S-IDS00003", 3, 6);
    EXPECT_GT(next.subject.value, gone.subject.value);
    EXPECT_GT(next.session.value, gone.session.value);
    EXPECT_GT(next.captures.front().value, gone.captures.back().value);
    EXPECT_GT(cat.job_queue().enqueue_job("process_subject", next.subject, std::nullopt).value, job.value);
    EXPECT_GT(cat.records().add_landmarks({{}, next.captures[0], LandmarkSource::kManual, "op", 0, landmark_names(), random_landmarks(2)}).value, set.value);
    // The next person's audit trail names none of the erased person's captures.
    for (const auto& e : cat.audit().audit_log(1000))
        if (e.action == "capture.add" && e.target_id >= next.captures.front().value) {
            EXPECT_GT(e.target_id, gone.captures.back().value);
        }
}

TEST(CatalogueIds, MigrationToVersion6KeepsEveryRowAndLearnsTheHighestIdFromTheAuditLog) {
    TempDir dir;
    Filled a, b;
    {
        CatalogueOptions o = create_options();
        o.schema_version = 5;
        Catalogue cat(dir.path(), o);
        a = fill(cat, "S-MIG00001", 2, 7);
        b = fill(cat, "S-MIG00002", 3, 8);
        cat.records().put_mesh(a.captures[0], 4, grid_mesh(1));
        cat.job_queue().enqueue_job("process_subject", a.subject, std::nullopt);
        // An erasure under schema 5 (no AUTOINCREMENT): its highest ids are known only to the audit log.
        cat.maintenance().erase_subject(b.subject);
    }
    Catalogue cat(dir.path());
    EXPECT_EQ(cat.schema_version(), 6);
    EXPECT_EQ(cat.records().subject_captures(a.subject).size(), 2u);
    EXPECT_TRUE(cat.records().mesh(a.captures[0], 4));
    EXPECT_EQ(cat.job_queue().jobs().size(), 1u);
    EXPECT_TRUE(cat.maintenance().check().ok());
    const Filled c = fill(cat, "S-MIG00003", 1, 9);
    EXPECT_GT(c.captures[0].value, b.captures.back().value);
    EXPECT_GT(c.session.value, b.session.value);
    // Foreign keys still hold after the rebuild: erasing a cascades to its captures and mesh.
    cat.maintenance().erase_subject(a.subject);
    EXPECT_EQ(cat.info().captures, 1);
    EXPECT_EQ(cat.info().meshes, 0);
}

TEST(CatalogueJobs, AJobALiveWorkerRunsIsNeverRequeuedAndAJobOfADeadOneIs) {
    TempDir dir;
    { Catalogue cat(dir.path(), create_options()); cat.job_queue().enqueue_job("process_subject", std::nullopt, std::nullopt); }
    int ready[2];
    ASSERT_EQ(::pipe(ready), 0);
    const pid_t child = ::fork();
    if (child == 0) {
        Catalogue cat(dir.path());
        const auto job = cat.job_queue().claim_job();
        const char c = job ? 'y' : 'n';
        (void)!::write(ready[1], &c, 1);
        ::pause();  // a worker busy on its job
        ::_exit(0);
    }
    char c = 0;
    ASSERT_EQ(::read(ready[0], &c, 1), 1);
    ASSERT_EQ(c, 'y');
    Catalogue cat(dir.path());
    EXPECT_EQ(cat.job_queue().requeue_orphaned_jobs(), 0);  // however old: its worker lives
    EXPECT_EQ(cat.job_queue().jobs()[0].state, JobState::kRunning);
    EXPECT_EQ(cat.job_queue().jobs()[0].worker_pid, child);
    EXPECT_FALSE(cat.job_queue().claim_job());
    ::kill(child, SIGKILL);
    ::waitpid(child, nullptr, 0);
    EXPECT_EQ(cat.job_queue().requeue_orphaned_jobs(), 1);
    const auto again = cat.job_queue().claim_job();
    ASSERT_TRUE(again);
    EXPECT_EQ(again->attempts, 2);
    EXPECT_EQ(again->worker_pid, ::getpid());
    EXPECT_EQ(cat.job_queue().requeue_orphaned_jobs(), 0);  // this process runs it now
    cat.job_queue().finish_job(again->id, false, "io: disk full");
    EXPECT_EQ(cat.job_queue().retry_failed_jobs(3), 1);
    EXPECT_EQ(cat.job_queue().claim_job()->attempts, 3);
    cat.job_queue().finish_job(again->id, false, "io: disk full");
    EXPECT_EQ(cat.job_queue().retry_failed_jobs(3), 0);  // three attempts: it stays failed, with its error
    EXPECT_EQ(cat.job_queue().jobs()[0].last_error, "io: disk full");
    ::close(ready[0]);
    ::close(ready[1]);
}

TEST(CatalogueErasure, AnErasureHeldBackByAReaderReportsBusyAndFinishesWhenRunAgain) {
    TempDir dir;
    CatalogueOptions o = create_options();
    o.busy_timeout_ms = 300;
    Catalogue cat(dir.path(), o);
    const Filled gone = fill(cat, "S-BUSYERAS", 2, 10);
    fill(cat, "S-STAYS001", 1, 11);
    // A reader inside a read transaction (as a console page holds one) keeps the checkpoint back.
    sqlite3* reader = nullptr;
    ASSERT_EQ(sqlite3_open((dir / "catalogue.db").c_str(), &reader), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(reader, "BEGIN; SELECT count(*) FROM subjects;", nullptr, nullptr, nullptr), SQLITE_OK);
    const std::string m = message_of([&] { cat.maintenance().erase_subject(gone.subject); });
    EXPECT_EQ(m.rfind("busy: subject " + std::to_string(gone.subject.value) + " is erased from the catalogue and the file store", 0), 0u) << m;
    EXPECT_NE(m.find("run the erasure again"), std::string::npos);
    EXPECT_FALSE(files_containing(dir.path(), "S-BUSYERAS").empty());  // old pages still there
    EXPECT_ERROR_CODE(cat.maintenance().finish_erasure(), ErrorCode::kBusy);
    sqlite3_exec(reader, "COMMIT", nullptr, nullptr, nullptr);
    sqlite3_close(reader);
    EXPECT_TRUE(cat.maintenance().finish_erasure());
    EXPECT_TRUE(files_containing(dir.path(), "S-BUSYERAS").empty());
    EXPECT_FALSE(cat.maintenance().finish_erasure());  // nothing left to finish
    EXPECT_TRUE(cat.maintenance().check().ok());
}

TEST(CatalogueCheck, ReportsStrandedSubjectsOpenSessionsAndTemporaryStateFiles) {
    TempDir dir;
    Catalogue cat(dir.path(), create_options());
    const SubjectId stranded = cat.registry().add_subject({});
    const Filled open = fill(cat, "S-OPEN0001", 0, 12);
    std::ofstream(dir / ".enrolment-1.json.tmp12345") << "{";
    const auto r = cat.maintenance().check(false);
    EXPECT_TRUE(r.ok());
    EXPECT_EQ(r.stranded_subjects, std::vector<SubjectId>{stranded});
    EXPECT_EQ(r.open_sessions, std::vector<SessionId>{open.session});
    ASSERT_EQ(r.temporary_files.size(), 1u);
    EXPECT_NE(r.temporary_files[0].find(".enrolment-1.json.tmp12345"), std::string::npos);
}

}  // namespace
}  // namespace facestation::storage
