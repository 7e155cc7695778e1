// Writes that fail: an injected I/O error in the file store, and a real full filesystem (a small
// tmpfs mounted by the test, which needs root). Each gives a clear error, and nothing acknowledged
// before is lost.
#include <sys/mount.h>

#include <atomic>
#include <cerrno>
#include <cstring>

#include "test_support.h"

namespace facestation::storage {
namespace {

using namespace testing;

void expect_intact(const Catalogue& cat, const std::vector<std::pair<CaptureId, std::uint64_t>>& acked,
                   std::size_t raw_bytes) {
    for (const auto& [id, seed] : acked) {
        const Capture c = cat.records().capture(id);
        ASSERT_EQ(c.files.size(), 1u);
        EXPECT_EQ(cat.records().read_raw_file(c.files[0]), random_bytes(seed, raw_bytes));
    }
}

TEST(CatalogueFailingWrite, InjectedFileErrorGivesAClearErrorAndLosesNothing) {
    TempDir dir;
    std::atomic<int> fail_with{0};
    CatalogueOptions options = create_options();
    options.file_store.fault = [&](FileStoreStep step, const std::filesystem::path&) {
        return step == FileStoreStep::kSync ? fail_with.load() : 0;
    };
    Catalogue cat(dir.path(), options);
    const SessionId session = cat.records().open_session({cat.registry().add_subject({}), "st", "op", SessionMode::kOperator, {}});
    std::vector<std::pair<CaptureId, std::uint64_t>> acked;
    for (std::uint64_t i = 0; i < 5; ++i)
        acked.emplace_back(cat.records().add_capture(synthetic_capture(session, "p" + std::to_string(i), 1, i)), i);

    for (int err : {EIO, ENOSPC}) {
        fail_with = err;
        try {
            cat.records().add_capture(synthetic_capture(session, "failing", 1, 100));
            FAIL() << "capture acknowledged despite the failed fsync";
        } catch (const Error& e) {
            EXPECT_EQ(e.code(), ErrorCode::kIo) << e.what();
            EXPECT_NE(std::string(e.what()).find("fsync"), std::string::npos) << e.what();
            RecordProperty(err == EIO ? "error_eio" : "error_enospc", e.what());
            if (err == ENOSPC) {
                EXPECT_NE(std::string(e.what()).find("disk full"), std::string::npos) << e.what();
            }
        }
    }
    EXPECT_EQ(cat.records().captures(session).size(), 5u);  // the failed capture's row was rolled back
    expect_intact(cat, acked, 4096);
    const auto report = cat.maintenance().check();
    EXPECT_TRUE(report.ok());
    EXPECT_TRUE(report.orphan_files.empty());
    EXPECT_TRUE(report.stray_files.empty());
    fail_with = 0;
    EXPECT_NO_THROW(cat.records().add_capture(synthetic_capture(session, "failing", 1, 100)));  // the retry works
}

// SQLite's own writes failing (fault-injecting VFS): on the WAL while a capture commits.
class CatalogueDatabaseFault : public ::testing::TestWithParam<std::pair<DatabaseStep, int>> {};

TEST_P(CatalogueDatabaseFault, FailedCommitGivesAClearErrorAndLosesNothing) {
    TempDir dir;
    const auto [failing_step, err] = GetParam();
    std::atomic<bool> armed{false};
    CatalogueOptions options = create_options();
    options.database_fault = [&, failing_step = failing_step, err = err](DatabaseStep step, const std::string& file) {
        const bool wal = file.size() > 4 && file.compare(file.size() - 4, 4, "-wal") == 0;
        return armed && wal && step == failing_step ? err : 0;
    };
    std::vector<std::pair<CaptureId, std::uint64_t>> acked;
    SessionId session;
    {
        Catalogue cat(dir.path(), options);
        session = cat.records().open_session({cat.registry().add_subject({}), "st", "op", SessionMode::kOperator, {}});
        for (std::uint64_t i = 0; i < 5; ++i)
            acked.emplace_back(cat.records().add_capture(synthetic_capture(session, "p" + std::to_string(i), 1, i)), i);
        armed = true;
        try {
            cat.records().add_capture(synthetic_capture(session, "failing", 1, 100));
            FAIL() << "capture acknowledged despite the failed database write";
        } catch (const Error& e) {
            EXPECT_EQ(e.code(), ErrorCode::kIo) << e.what();
            if (err == ENOSPC) {
                EXPECT_NE(std::string(e.what()).find("disk full"), std::string::npos) << e.what();
            }
            RecordProperty("error", e.what());
        }
        armed = false;
        expect_intact(cat, acked, 4096);  // the same handle goes on reading
        // ... and writing, once the disk is back
        acked.emplace_back(cat.records().add_capture(synthetic_capture(session, "after", 1, 200)), 200);
    }
    Catalogue cat(dir.path());
    expect_intact(cat, acked, 4096);
    const auto report = cat.maintenance().check();
    EXPECT_TRUE(report.ok()) << (report.errors.empty() ? "" : report.errors.front());
}

INSTANTIATE_TEST_SUITE_P(WalSteps, CatalogueDatabaseFault,
                         ::testing::Values(std::make_pair(DatabaseStep::kWrite, EIO),
                                           std::make_pair(DatabaseStep::kWrite, ENOSPC),
                                           std::make_pair(DatabaseStep::kSync, EIO)),
                         [](const auto& info) {
                             const char* step = info.param.first == DatabaseStep::kWrite ? "Write" : "Sync";
                             return std::string(step) + (info.param.second == ENOSPC ? "Enospc" : "Eio");
                         });

// Mounts a tmpfs of `bytes` at `path` for the test's duration.
class SmallFilesystem {
public:
    SmallFilesystem(const std::filesystem::path& path, std::size_t bytes) : path_(path) {
        std::filesystem::create_directories(path);
        const std::string options = "size=" + std::to_string(bytes);
        if (::mount("tmpfs", path.c_str(), "tmpfs", 0, options.c_str()) != 0)
            error_ = std::strerror(errno);
        else
            mounted_ = true;
    }
    ~SmallFilesystem() {
        if (mounted_ && ::umount(path_.c_str()) != 0) ::umount2(path_.c_str(), MNT_DETACH);
    }
    bool mounted() const { return mounted_; }
    const std::string& error() const { return error_; }

private:
    std::filesystem::path path_;
    bool mounted_ = false;
    std::string error_;
};

TEST(CatalogueFailingWrite, FullFilesystemGivesDiskFullAndKeepsAcknowledgedCaptures) {
    TempDir dir;
    const auto mnt = dir / "small";
    SmallFilesystem fs(mnt, 3 << 20);
    ASSERT_TRUE(fs.mounted()) << "cannot mount a 3 MB tmpfs at " << mnt
                              << " (this test needs root or CAP_SYS_ADMIN): " << fs.error();
    constexpr std::size_t kRaw = 60000;
    std::vector<std::pair<CaptureId, std::uint64_t>> acked;
    SubjectId subject;
    {
        Catalogue cat(mnt / "data", create_options());
        subject = cat.registry().add_subject({"S-FULL0001", {}});
        const SessionId session = cat.records().open_session({subject, "st", "op", SessionMode::kOperator, {}});
        bool full = false;
        for (std::uint64_t i = 0; i < 1000 && !full; ++i) {
            try {
                const std::string pose = "p" + std::to_string(i);
                CaptureId id;
                cat.write_batch([&] {
                    id = cat.records().add_capture(synthetic_capture(session, pose, 1, i, kRaw));
                    cat.records().put_displacements({subject, pose, id, Provenance::kOwn, "", random_displacements(i, 2000)});
                });
                acked.emplace_back(id, i);
            } catch (const Error& e) {
                full = true;
                RecordProperty("error", e.what());
                EXPECT_EQ(e.code(), ErrorCode::kIo) << e.what();
                EXPECT_NE(std::string(e.what()).find("disk full"), std::string::npos) << e.what();
            }
        }
        ASSERT_TRUE(full) << "the filesystem never filled up";
        ASSERT_GT(acked.size(), 3u);
        RecordProperty("acknowledged_before_full", static_cast<int>(acked.size()));
        // Still full: a further write fails the same way, and reads go on.
        EXPECT_ERROR_CODE(cat.records().add_capture(synthetic_capture(session, "again", 1, 9999, kRaw)), ErrorCode::kIo);
        expect_intact(cat, acked, kRaw);
    }
    Catalogue cat(mnt / "data");
    expect_intact(cat, acked, kRaw);
    EXPECT_EQ(cat.records().displacements(subject).size(), acked.size());
    const auto report = cat.maintenance().check();
    EXPECT_TRUE(report.ok()) << (report.errors.empty() ? "" : report.errors.front());
}

}  // namespace
}  // namespace facestation::storage
