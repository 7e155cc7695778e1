// Erasure of a subject: afterwards no byte sequence of the subject's names or blobs is left in the
// database file, its WAL (and shared-memory index) or the file store; the other subject is untouched
// and the audit log records the erasure without personal data.
#include <atomic>
#include <bit>
#include <cerrno>
#include <cstring>

#include "test_support.h"

namespace facestation::storage {
namespace {

using namespace testing;

// SQLite stores a REAL as 8 bytes, big-endian.
std::string be_double(double v) {
    std::uint64_t bits;
    std::memcpy(&bits, &v, 8);
    std::string out(8, '\0');
    for (int i = 0; i < 8; ++i) out[static_cast<std::size_t>(i)] = static_cast<char>((bits >> (56 - 8 * i)) & 0xff);
    return out;
}

struct Planted {
    SubjectId id;
    std::vector<std::string> needles;  // byte sequences only this subject's data contains
};

Planted plant(Catalogue& cat, const std::string& pseudonym, const std::string& name, std::uint64_t seed) {
    Planted p;
    p.id = cat.registry().add_subject({pseudonym, name});
    p.needles = {pseudonym, name};
    cat.registry().record_consent(p.id, {"capture"}, "op-anna");
    const SessionId session = cat.records().open_session({p.id, "station-1", "op-anna", SessionMode::kOperator, {}});
    for (std::uint64_t k = 0; k < 3; ++k) {
        const std::uint64_t s = seed * 100 + k;
        NewCapture nc = synthetic_capture(session, "pose" + std::to_string(k), 1, s, 30000);
        nc.files.push_back({"texture", "png", random_bytes(s + 50, 20000)});
        const CaptureId c = cat.records().add_capture(nc);
        for (const auto& f : nc.files) p.needles.push_back(f.bytes.substr(1000, 64));
        const Positions L = random_landmarks(s);
        cat.records().add_landmarks({{}, c, LandmarkSource::kManual, "op-anna", 0, landmark_names(), L});
        p.needles.push_back(be_double(L(5, 0)) + be_double(L(5, 1)) + be_double(L(5, 2)));
        const Mesh m = grid_mesh(s);
        cat.records().put_mesh(c, 4, m);
        p.needles.push_back(std::string(reinterpret_cast<const char*>(m.V.data()) + 800, 48));
        const Displacements D = random_displacements(s);
        cat.records().put_displacements({p.id, "pose" + std::to_string(k), c, Provenance::kOwn, "", D});
        p.needles.push_back(std::string(reinterpret_cast<const char*>(D.data()) + 4000, 64));
    }
    return p;
}

std::vector<std::string> found(const std::filesystem::path& root, const std::vector<std::string>& needles) {
    std::vector<std::string> where;
    for (std::size_t i = 0; i < needles.size(); ++i)
        for (const auto& f : files_containing(root, needles[i]))
            where.push_back("needle " + std::to_string(i) + " in " + f);
    return where;
}

TEST(CatalogueErasure, LeavesNoByteOfTheSubjectInDatabaseWalOrFileStore) {
    TempDir dir;
    Catalogue cat(dir.path(), create_options());
    const Planted gone = plant(cat, "S-ERASEME1", "Zebedee Quartermaine-Vasquez", 1);
    const Planted kept = plant(cat, "S-KEEPME01", "Ottoline Fairweather-Brisk", 2);
    cat.records().add_model({ModelKind::kPca, "pca", "model", {gone.id, kept.id}});
    cat.job_queue().enqueue_job("correspond", gone.id, {});
    // Every needle is findable before: the scan itself works.
    for (std::size_t i = 0; i < gone.needles.size(); ++i)
        ASSERT_FALSE(files_containing(dir.path(), gone.needles[i]).empty()) << "needle " << i << " not planted";

    Catalogue reader(dir.path());  // another connection, idle, as the UI would hold one
    EXPECT_EQ(reader.registry().subjects().size(), 2u);
    const ErasureReport r = cat.maintenance().erase_subject(gone.id);
    EXPECT_EQ(r.captures, 3);
    EXPECT_EQ(r.files, 6);
    EXPECT_EQ(r.displacements, 3);
    EXPECT_EQ(r.models_marked_stale, 1);

    const auto left = found(dir.path(), gone.needles);
    EXPECT_TRUE(left.empty()) << left.size() << " traces left, first: " << left.front();
    EXPECT_TRUE(found(dir.path(), {kept.needles[0], kept.needles[1], kept.needles[2]}).size() >= 3);

    EXPECT_FALSE(cat.registry().find_subject(gone.id));
    EXPECT_FALSE(reader.registry().find_subject(std::string("S-ERASEME1")));
    EXPECT_EQ(cat.records().displacements(kept.id).size(), 3u);
    EXPECT_TRUE(cat.records().models()[0].stale);
    EXPECT_EQ(cat.records().models()[0].training_set, std::vector<SubjectId>{kept.id});
    EXPECT_TRUE(cat.job_queue().jobs().empty());
    const auto log = cat.audit().audit_log();
    EXPECT_EQ(log[0].action, "subject.erase");
    EXPECT_EQ(log[0].target_id, gone.id.value);
    const auto report = cat.maintenance().check();
    EXPECT_TRUE(report.ok());
    EXPECT_TRUE(report.orphan_files.empty());
    EXPECT_ERROR_CODE(cat.maintenance().erase_subject(gone.id), ErrorCode::kNotFound);
}

TEST(CatalogueErasure, AnErasureInterruptedAfterItsRowsIsCompletedByGc) {
    TempDir dir;
    std::atomic<bool> fail_removal{true};
    CatalogueOptions options = create_options();
    options.file_store.fault = [&](FileStoreStep step, const std::filesystem::path&) {
        return step == FileStoreStep::kRemove && fail_removal ? EIO : 0;
    };
    Catalogue cat(dir.path(), options);
    const Planted gone = plant(cat, "S-ERASEME2", "Interrupted Person", 3);
    plant(cat, "S-KEEPME02", "Kept Person", 4);
    EXPECT_ERROR_CODE(cat.maintenance().erase_subject(gone.id), ErrorCode::kIo);  // as if the station died here
    EXPECT_FALSE(cat.registry().find_subject(gone.id));
    EXPECT_FALSE(found(dir.path(), gone.needles).empty());  // files and WAL still hold traces
    EXPECT_EQ(cat.maintenance().check().orphan_files.size(), 6u);
    fail_removal = false;
    cat.maintenance().collect_garbage();
    const auto left = found(dir.path(), gone.needles);
    EXPECT_TRUE(left.empty()) << left.size() << " traces left, first: " << left.front();
    EXPECT_TRUE(cat.maintenance().check().ok());
}

TEST(CatalogueErasure, ErasedIdIsNeverReused) {
    TempDir dir;
    Catalogue cat(dir.path(), create_options());
    cat.registry().add_subject({});
    const SubjectId last = cat.registry().add_subject({});
    cat.maintenance().erase_subject(last);
    EXPECT_GT(cat.registry().add_subject({}).value, last.value);  // audit entries keep pointing at one subject
}

}  // namespace
}  // namespace facestation::storage
