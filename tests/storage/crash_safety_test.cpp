// Crash safety: a child process writes captures (raw file, landmarks and matrix in one batch) and
// reports each acknowledged one through a pipe; the parent kills it with SIGKILL at a random moment,
// 50 times over. After every kill `check` must pass and every acknowledged capture must be present
// and intact. A write interrupted by the kill may be absent; it may never be half there.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <map>
#include <thread>

#include "test_support.h"

namespace facestation::storage {
namespace {

using namespace testing;

constexpr int kTrials = 50;
constexpr Eigen::Index kMatrixRows = 2000;
constexpr std::size_t kRawBytes = 20000;

struct Ack {
    std::int64_t capture;
    std::int64_t seed;
};

[[noreturn]] void child_writer(const std::filesystem::path& dir, SubjectId subject, std::int64_t first_seed, int fd) {
    try {
        Catalogue cat(dir);
        const SessionId session = cat.records().open_session({subject, "station-crash", "op", SessionMode::kKiosk, {}});
        for (std::int64_t seed = first_seed;; ++seed) {
            CaptureId id;
            const std::string pose = "pose-" + std::to_string(seed);
            cat.write_batch([&] {
                id = cat.records().add_capture(synthetic_capture(session, pose, 1, static_cast<std::uint64_t>(seed), kRawBytes));
                cat.records().add_landmarks({{},
                                   id,
                                   LandmarkSource::kSimulated,
                                   "sim",
                                   0,
                                   landmark_names(),
                                   random_landmarks(static_cast<std::uint64_t>(seed))});
                cat.records().put_displacements({subject, pose, id, Provenance::kOwn, "",
                                       random_displacements(static_cast<std::uint64_t>(seed), kMatrixRows)});
            });
            // Acknowledged: the batch returned, so it is on disk (synchronous=FULL).
            const Ack ack{id.value, seed};
            if (::write(fd, &ack, sizeof ack) != sizeof ack) ::_exit(3);
        }
    } catch (const std::exception& e) {
        std::fprintf(stderr, "crash-test child: %s\n", e.what());
        ::_exit(2);
    }
}

TEST(CatalogueCrashSafety, AcknowledgedCapturesSurviveSigkillAtRandomMoments) {
    TempDir dir;
    SubjectId subject;
    {
        Catalogue cat(dir.path(), create_options());
        subject = cat.registry().add_subject({"S-CRASH001", {}});
    }
    std::mt19937 rng(20261213);
    std::uniform_int_distribution<int> delay_ms(5, 200);
    std::vector<Ack> acked;
    int killed_mid_run = 0;
    for (int trial = 0; trial < kTrials; ++trial) {
        int fds[2];
        ASSERT_EQ(::pipe(fds), 0);
        const pid_t pid = ::fork();
        ASSERT_GE(pid, 0);
        if (pid == 0) {
            ::close(fds[0]);
            child_writer(dir.path(), subject, (trial + 1) * 1000000LL, fds[1]);
        }
        ::close(fds[1]);
        std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms(rng)));
        ::kill(pid, SIGKILL);
        int status = 0;
        ::waitpid(pid, &status, 0);
        if (WIFSIGNALED(status))
            ++killed_mid_run;
        else
            ADD_FAILURE() << "child exited by itself with status " << WEXITSTATUS(status);
        Ack ack;
        while (::read(fds[0], &ack, sizeof ack) == static_cast<ssize_t>(sizeof ack)) acked.push_back(ack);
        ::close(fds[0]);

        Catalogue cat(dir.path());
        const CheckReport report = cat.maintenance().check();
        ASSERT_TRUE(report.ok()) << "trial " << trial << ": " << report.errors.front();
        const auto matrices = cat.records().displacements(subject);
        std::map<std::string, const StoredDisplacements*> by_pose;
        for (const auto& d : matrices) by_pose[d.pose] = &d;
        for (const Ack& a : acked) {
            const std::string pose = "pose-" + std::to_string(a.seed);
            const Capture c = cat.records().capture(CaptureId(a.capture));
            ASSERT_EQ(c.pose, pose) << "trial " << trial;
            ASSERT_EQ(c.files.size(), 1u);
            ASSERT_EQ(cat.records().read_raw_file(c.files[0]), random_bytes(static_cast<std::uint64_t>(a.seed), kRawBytes));
            const auto sets = cat.records().landmarks(c.id);
            ASSERT_EQ(sets.size(), 1u);
            ASSERT_TRUE(sets[0].positions == random_landmarks(static_cast<std::uint64_t>(a.seed)));
            ASSERT_TRUE(by_pose.count(pose)) << "acknowledged matrix " << pose << " lost in trial " << trial;
            ASSERT_TRUE(by_pose[pose]->D == random_displacements(static_cast<std::uint64_t>(a.seed), kMatrixRows));
        }
    }
    EXPECT_EQ(killed_mid_run, kTrials);
    // Kills land before, during and after acknowledgements; enough of them must have been acknowledged
    // for the survival check to mean something (the count varies with the machine's fsync latency).
    EXPECT_GE(acked.size(), static_cast<std::size_t>(kTrials / 2)) << "too few acknowledged captures to test";
    RecordProperty("acknowledged_captures", static_cast<int>(acked.size()));
}

}  // namespace
}  // namespace facestation::storage
