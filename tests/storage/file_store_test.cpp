// The content-addressed file store: round trips, deduplication, verification on read, and writes
// that fail at each step (fault injection) leaving nothing under the content name.
#include "facestation/storage/file_store.h"

#include <cerrno>

#include "facestation/storage/sha256.h"
#include "test_support.h"

namespace facestation::storage {
namespace {

using testing::random_bytes;
using testing::TempDir;

TEST(FileStore, StoresUnderTheSha256AndReadsBack) {
    TempDir dir;
    FileStore store(dir / "files");
    const std::string bytes = random_bytes(1, 100000);
    const std::string name = store.put(bytes);
    EXPECT_EQ(name, sha256_hex(bytes));
    EXPECT_EQ(store.path_of(name), dir / "files" / name.substr(0, 2) / name);
    EXPECT_EQ(store.get(name), bytes);
    EXPECT_EQ(store.list(), std::vector<std::string>{name});
    EXPECT_TRUE(store.stray_files().empty());
}

TEST(FileStore, StoringTheSameBytesTwiceKeepsOneFile) {
    TempDir dir;
    FileStore store(dir / "files");
    EXPECT_EQ(store.put("abc"), store.put("abc"));
    EXPECT_EQ(store.list().size(), 1u);
}

TEST(FileStore, DetectsADamagedFileOnRead) {
    TempDir dir;
    FileStore store(dir / "files");
    const std::string name = store.put(random_bytes(2, 1000));
    std::filesystem::permissions(store.path_of(name), std::filesystem::perms::owner_write,
                                 std::filesystem::perm_options::add);
    {
        std::fstream f(store.path_of(name), std::ios::in | std::ios::out | std::ios::binary);
        f.seekp(500);
        f.put('X');
    }
    EXPECT_FALSE(store.verify(name));
    EXPECT_ERROR_CODE(store.get(name), ErrorCode::kCorrupt);
    // put of the true bytes repairs it rather than trusting the damaged copy
    store.put(random_bytes(2, 1000));
    EXPECT_TRUE(store.verify(name));
}

TEST(FileStore, MissingFileIsNotFound) {
    TempDir dir;
    FileStore store(dir / "files");
    EXPECT_ERROR_CODE(store.get(sha256_hex("nothing")), ErrorCode::kNotFound);
    EXPECT_ERROR_CODE(store.get("../etc/passwd"), ErrorCode::kInvalidArgument);
}

class FileStoreFault : public ::testing::TestWithParam<FileStoreStep> {};

TEST_P(FileStoreFault, FailedStepLeavesNoContentFileAndSaysWhy) {
    TempDir dir;
    FileStoreOptions options;
    const FileStoreStep failing = GetParam();
    options.fault = [failing](FileStoreStep step, const std::filesystem::path&) {
        return step == failing ? ENOSPC : 0;
    };
    FileStore store(dir / "files", options);
    const std::string bytes = random_bytes(3, 5000);
    try {
        store.put(bytes);
        FAIL() << "put succeeded despite the fault";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::kIo) << e.what();
        EXPECT_NE(std::string(e.what()).find("disk full"), std::string::npos) << e.what();
    }
    if (failing != FileStoreStep::kSyncDir) {
        // Before the rename nothing may be visible under the content name, nor a temporary.
        EXPECT_TRUE(store.list().empty());
        EXPECT_TRUE(store.stray_files().empty());
    }
}

std::string step_test_name(const ::testing::TestParamInfo<FileStoreStep>& info) {
    static const char* const kNames[] = {"Create", "Write", "Sync", "Rename", "SyncDir", "Remove"};
    return kNames[static_cast<int>(info.param)];
}

INSTANTIATE_TEST_SUITE_P(EachStep, FileStoreFault,
                         ::testing::Values(FileStoreStep::kCreate, FileStoreStep::kWrite, FileStoreStep::kSync,
                                           FileStoreStep::kRename, FileStoreStep::kSyncDir),
                         step_test_name);

}  // namespace
}  // namespace facestation::storage
