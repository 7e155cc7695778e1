// Integrity check, garbage collection and online backup.
#include <atomic>
#include <thread>

#include "test_support.h"

namespace facestation::storage {
namespace {

using namespace testing;

SessionId new_session(Catalogue& c) {
    return c.records().open_session({c.registry().add_subject({}), "st", "op", SessionMode::kOperator, {}});
}

TEST(CatalogueCheck, PassesOnASoundCatalogueAndVerifiesEveryFileAndBlob) {
    TempDir dir;
    Catalogue cat(dir.path(), create_options());
    const SessionId s = new_session(cat);
    const CaptureId c = cat.records().add_capture(synthetic_capture(s, "neutral", 1, 1));
    cat.records().put_mesh(c, 4, grid_mesh(1));
    cat.records().put_displacements({cat.records().capture(c).subject, "neutral", c, Provenance::kOwn, "", random_displacements(1)});
    const auto r = cat.maintenance().check();
    EXPECT_TRUE(r.ok());
    EXPECT_EQ(r.files_verified, 1);
    EXPECT_EQ(r.blobs_verified, 3);  // matrix, mesh vertices, topology
    EXPECT_TRUE(r.orphan_files.empty());
}

TEST(CatalogueCheck, ReportsADamagedOrMissingRawFile) {
    TempDir dir;
    Catalogue cat(dir.path(), create_options());
    const CaptureId c = cat.records().add_capture(synthetic_capture(new_session(cat), "neutral", 1, 1));
    const auto path = cat.files().path_of(cat.records().capture(c).files[0].sha256);
    std::filesystem::permissions(path, std::filesystem::perms::owner_write, std::filesystem::perm_options::add);
    {
        std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
        f.seekp(10);
        f.put('\x7f');
        f.put('\x01');
    }
    auto r = cat.maintenance().check();
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.errors[0].find("does not match"), std::string::npos) << r.errors[0];
    EXPECT_ERROR_CODE(cat.records().read_raw_file(cat.records().capture(c).files[0]), ErrorCode::kCorrupt);
    std::filesystem::remove(path);
    r = cat.maintenance().check();
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.errors[0].find("missing"), std::string::npos) << r.errors[0];
}

TEST(CatalogueGarbageCollection, RemovesOrphansAndStraysButNothingReferenced) {
    TempDir dir;
    Catalogue cat(dir.path(), create_options());
    const CaptureId c = cat.records().add_capture(synthetic_capture(new_session(cat), "neutral", 1, 1));
    const std::string orphan = cat.files().put("bytes no row refers to");
    std::ofstream(cat.files().root() / orphan.substr(0, 2) / ".tmp-left-by-a-crash") << "partial";
    auto r = cat.maintenance().check();
    EXPECT_TRUE(r.ok());
    EXPECT_EQ(r.orphan_files, std::vector<std::string>{orphan});
    EXPECT_EQ(r.stray_files.size(), 1u);
    const auto g = cat.maintenance().collect_garbage();
    EXPECT_EQ(g.files_removed, 2);
    r = cat.maintenance().check();
    EXPECT_TRUE(r.ok());
    EXPECT_TRUE(r.orphan_files.empty());
    EXPECT_TRUE(r.stray_files.empty());
    EXPECT_EQ(r.files_verified, 1);
    EXPECT_NO_THROW(cat.records().read_raw_file(cat.records().capture(c).files[0]));
}

TEST(CatalogueBackup, CopiesAConsistentCatalogueWhileAWriterRuns) {
    TempDir dir;
    {
        Catalogue cat(dir / "live", create_options());
        const SessionId s = new_session(cat);
        for (int i = 0; i < 20; ++i) cat.records().add_capture(synthetic_capture(s, "pose" + std::to_string(i), 1, i, 0));
    }
    std::atomic<bool> stop{false};
    std::thread writer([&] {
        Catalogue cat(dir / "live");
        const SessionId s = new_session(cat);
        for (int i = 0; !stop; ++i) cat.records().add_capture(synthetic_capture(s, "w" + std::to_string(i), 1, i, 0));
    });
    Catalogue reader(dir / "live");
    std::filesystem::create_directories(dir / "copy");
    reader.maintenance().backup(dir / "copy" / "catalogue.db");
    stop = true;
    writer.join();
    EXPECT_ERROR_CODE(reader.maintenance().backup(dir / "copy" / "catalogue.db"), ErrorCode::kInvalidArgument);
    Catalogue copy(dir / "copy");
    EXPECT_GE(copy.info().captures, 20);
    EXPECT_EQ(copy.schema_version(), kSchemaVersion);
    const auto r = copy.maintenance().check(false);
    EXPECT_TRUE(r.ok());
}

}  // namespace
}  // namespace facestation::storage
