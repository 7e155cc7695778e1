// One writer (capture) and two readers (processing, UI) on the same catalogue for a while: no busy
// error reaches any of them, and readers always see whole captures (a capture and its matrix).
#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>

#include "test_support.h"

namespace facestation::storage {
namespace {

using namespace testing;

TEST(CatalogueConcurrency, OneWriterAndTwoReadersNeverSeeBusy) {
    TempDir dir;
    SubjectId subject;
    {
        Catalogue cat(dir.path(), create_options());
        subject = cat.registry().add_subject({"S-CONCUR01", {}});
    }
    std::atomic<bool> stop{false};
    std::atomic<int> writes{0}, reads{0};
    std::vector<std::string> failures;
    std::mutex failures_mutex;  // guards failures
    auto record = [&](const std::string& who, const std::exception& e) {
        std::lock_guard lock(failures_mutex);
        failures.push_back(who + ": " + e.what());
    };

    std::thread writer([&] {
        try {
            Catalogue cat(dir.path());
            const SessionId session = cat.records().open_session({subject, "st", "op", SessionMode::kOperator, {}});
            for (int i = 0; !stop; ++i) {
                const std::string pose = "p" + std::to_string(i);
                cat.write_batch([&] {
                    const CaptureId c = cat.records().add_capture(synthetic_capture(session, pose, 1, i, 2000));
                    cat.records().put_displacements({subject, pose, c, Provenance::kOwn, "", random_displacements(i, 1000)});
                });
                ++writes;
            }
        } catch (const std::exception& e) {
            record("writer", e);
        }
    });
    auto reader = [&](const char* who, bool processing) {
        try {
            Catalogue cat(dir.path());
            while (!stop) {
                if (processing) {
                    // Every matrix read must belong to a capture that is there, whole.
                    for (const auto& d : cat.records().displacements(subject)) {
                        if (d.D.rows() != 1000) throw std::runtime_error("partial matrix");
                        if (!d.capture || cat.records().capture(*d.capture).pose != d.pose)
                            throw std::runtime_error("matrix without its capture");
                    }
                } else {
                    cat.registry().subjects();
                    cat.info();
                    cat.records().subject_captures(subject);
                }
                ++reads;
            }
        } catch (const std::exception& e) {
            record(who, e);
        }
    };
    std::thread processing(reader, "processing reader", true);
    std::thread ui(reader, "ui reader", false);
    std::this_thread::sleep_for(std::chrono::seconds(3));
    stop = true;
    writer.join();
    processing.join();
    ui.join();
    for (const auto& f : failures) ADD_FAILURE() << f;
    RecordProperty("writes", writes.load());
    RecordProperty("reads", reads.load());
    EXPECT_GT(writes.load(), 10);
    EXPECT_GT(reads.load(), 10);
    Catalogue cat(dir.path());
    EXPECT_TRUE(cat.maintenance().check().ok());
    EXPECT_EQ(static_cast<int>(cat.records().displacements(subject).size()), writes.load());
}

}  // namespace
}  // namespace facestation::storage
