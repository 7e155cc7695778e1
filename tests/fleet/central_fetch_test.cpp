// Transfer and animation with a base subject taken from the fleet's centre, through
// the built CLI against the fixture's PostgreSQL server and Ceph gateway: a subject stored at station A
// and synced is transferred onto a neutral at station B from the centre, and the result equals, bit for
// bit, the same transfer with the base in a local catalogue; the output's provenance names the origin
// (station, id, the centre's URL without its user); an unknown subject, one without matrices, a centre
// that does not answer and a blob damaged at the centre each give one line and a non-zero status.
#include <cmath>
#include <nlohmann/json.hpp>
#include <pqxx/pqxx>
#include <random>

#include "../cli_run.h"
#include "../storage/test_support.h"
#include "facestation/core/mesh_io.h"
#include "facestation/storage/catalogue.h"
#include "facestation/storage/provenance.h"
#include "fleet_support.h"

namespace facestation::fleet {
namespace {

using namespace facestation::storage;
namespace testing = facestation::storage::testing;

namespace fs = std::filesystem;
using facestation::testing::CliRun;
using facestation::testing::run_shell;

const std::string kCli = FACESTATION_CLI;
std::string q(const std::string& s) { return "'" + s + "'"; }

// A face-like surface with the corresponded mesh's vertex count (72 x 134 = 9,648, so the transfer's
// stable-region fit applies), a seeded bump and a per-face scale: two seeds are two people.
Mesh synthetic_face(std::uint64_t seed, double sx, double sy, double sz) {
    constexpr int kRows = 72, kCols = 134;
    Mesh m;
    m.V.resize(kRows * kCols, 3);
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> noise(0.0, 0.05);
    for (int i = 0; i < kRows; ++i)
        for (int j = 0; j < kCols; ++j) {
            const double x = (j - 66.5) * 1.2, y = (i - 35.5) * 1.8;
            const double z = 40.0 * std::exp(-(x * x + y * y) / 4000.0) + 8.0 * std::exp(-((x - 10) * (x - 10) + y * y) / 300.0);
            m.V.row(i * kCols + j) << sx * x + noise(rng), sy * y + noise(rng), sz * z + noise(rng);
        }
    m.F.resize(2 * (kRows - 1) * (kCols - 1), 3);
    int f = 0;
    for (int i = 0; i + 1 < kRows; ++i)
        for (int j = 0; j + 1 < kCols; ++j) {
            const int a = i * kCols + j, b = a + 1, c = a + kCols, d = c + 1;
            m.F.row(f++) << a, b, d;
            m.F.row(f++) << a, d, c;
        }
    return m;
}

// A subject with an accepted neutral and its corresponded mesh; with `poses`, a matrix per pose
// computed against that neutral (as processing stores them: provenance_detail names it).
SubjectId add_face(Catalogue& cat, const std::string& station, std::uint64_t seed, double scale,
                   const std::vector<std::string>& poses) {
    const auto s = cat.registry().add_subject({"", "Person " + std::to_string(seed)});
    cat.registry().record_consent(s, {"capture", "research"}, "op");
    const auto session = cat.records().open_session({s, station, "op", SessionMode::kOperator, std::nullopt});
    const auto neutral = cat.records().add_capture(testing::synthetic_capture(session, "neutral", 1, seed, 1024));
    cat.records().put_mesh(neutral, 4, synthetic_face(seed, scale, 1.0 / scale, 1.0 + 0.1 * scale));
    for (std::size_t k = 0; k < poses.size(); ++k) {
        NewDisplacements d;
        d.subject = s;
        d.pose = poses[k];
        d.capture = neutral;
        storage::MatrixProvenance provenance;
        provenance.neutral_capture = neutral;
        d.provenance_detail = storage::encode_provenance(provenance);
        d.D = testing::random_displacements(seed * 10 + k, 9648) * 0.3f;
        cat.records().put_displacements(d);
    }
    cat.records().set_session_state(session, SessionState::kCompleted);
    return s;
}

class CentralFetch : public ::testing::Test {
protected:
    void SetUp() override {
        std::tie(pg_env_, s3_env_, store_url_) = fleet_test::cluster_files();
        unsetenv("PGPASSFILE");  // the commands must take it from --secrets or fleet.json
    }
    CliRun run(const std::string& cmd) { return run_shell(tmp_.path(), "env -u PGPASSFILE " + cmd); }
    std::string join(const fs::path& dir, const std::string& station) {
        return kCli + " fleet join --data " + q(dir) + " --central " + q(db_.url()) + " --store " + q(store_url_) +
               " --bucket fleet-fetch --station " + station + " --secrets " + q(pg_env_) + " --secrets " + q(s3_env_);
    }
    std::string central_args() { return " --central " + q(db_.url()) + " --secrets " + q(pg_env_); }

    fleet_test::ScratchDatabase db_;
    testing::TempDir tmp_;
    std::string pg_env_, s3_env_, store_url_;
};

nlohmann::json last_json(const std::string& out) {
    std::istringstream in(out);
    std::string line, last;
    while (std::getline(in, line))
        if (!line.empty()) last = line;
    return nlohmann::json::parse(last);
}

TEST_F(CentralFetch, TransferFromTheCentreEqualsTheLocalTransfer) {
    const std::vector<std::string> poses = {"joy", "surprise"};
    const auto a = tmp_.path() / "a", b = tmp_.path() / "b", local = tmp_.path() / "local";
    SubjectId base, empty;
    std::string base_pseudonym, target, local_base, local_target;
    {
        Catalogue cat(a, testing::create_options());
        base = add_face(cat, "st-a", 7, 1.0, poses);
        empty = add_face(cat, "st-a", 8, 1.0, {});  // a neutral, no matrices
        base_pseudonym = cat.registry().subject(base).pseudonym;
    }
    {
        Catalogue cat(b, testing::create_options());
        target = cat.registry().subject(add_face(cat, "st-b", 21, 1.15, {})).pseudonym;
    }
    {
        // The reference: the same two people in one local catalogue.
        Catalogue cat(local, testing::create_options());
        local_base = cat.registry().subject(add_face(cat, "st-a", 7, 1.0, poses)).pseudonym;
        local_target = cat.registry().subject(add_face(cat, "st-b", 21, 1.15, {})).pseudonym;
    }
    ASSERT_EQ(run(join(a, "st-a")).status, 0);
    const auto synced = run(kCli + " fleet sync --once --json --data " + q(a));
    ASSERT_EQ(synced.status, 0) << synced.err;

    const std::string key = "st-a/" + std::to_string(base.value);
    for (const auto& pose : poses) {
        const auto from_centre = tmp_.path() / ("centre-" + pose + ".ply"), from_local = tmp_.path() / ("local-" + pose + ".ply");
        auto r = run(kCli + " transfer --base " + key + " --to " + target + " --pose " + pose + " --out " + q(from_centre) +
                     " --json --data " + q(b) + central_args());
        ASSERT_EQ(r.status, 0) << r.err;
        const auto j = last_json(r.out);
        EXPECT_EQ(j["base"], base_pseudonym);
        EXPECT_EQ(j["fleet_origin"]["station"], "st-a");
        EXPECT_EQ(j["fleet_origin"]["id"], base.value);
        // The centre's URL without its user: postgresql://postgres@H:P/db -> postgresql://H:P/db.
        const std::string url = db_.url();
        EXPECT_EQ(j["fleet_origin"]["central"], url.substr(0, url.find("://") + 3) + url.substr(url.find('@') + 1));
        r = run(kCli + " transfer --base " + local_base + " --to " + local_target + " --pose " + pose + " --out " + q(from_local) +
                " --json --data " + q(local));
        ASSERT_EQ(r.status, 0) << r.err;
        EXPECT_FALSE(last_json(r.out).contains("fleet_origin"));
        const Mesh centre_mesh = read_mesh(from_centre), local_mesh = read_mesh(from_local);
        ASSERT_EQ(centre_mesh.V.rows(), 9648);
        ASSERT_EQ(local_mesh.V.rows(), centre_mesh.V.rows());
        EXPECT_EQ((centre_mesh.V - local_mesh.V).cwiseAbs().maxCoeff(), 0.0) << pose;  // bit for bit
        EXPECT_EQ(centre_mesh.F, local_mesh.F);
        // The transfer moved the target: the pose is there, not the neutral.
        const Mesh neutral_b = [&] {
            CatalogueOptions o;
            o.read_only = true;
            const Catalogue cat(b, o);
            const auto s = cat.registry().resolve_subject(target);
            return *cat.records().mesh(cat.records().subject_captures(s.id).front().id, 4);
        }();
        EXPECT_GT((centre_mesh.V - neutral_b.V.cast<float>().cast<double>()).cwiseAbs().maxCoeff(), 0.1) << pose;
    }

    // By pseudonym with --central, and by STATION/ID through the station's own fleet.json once B has joined.
    auto r = run(kCli + " transfer --base " + base_pseudonym + " --to " + target + " --pose joy --out " +
                 q(tmp_.path() / "by-pseudonym.ply") + " --json --data " + q(b) + central_args());
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(read_mesh(tmp_.path() / "by-pseudonym.ply").V, read_mesh(tmp_.path() / "centre-joy.ply").V);
    // Not joined and no --central: a STATION/ID says what is missing.
    r = run(kCli + " transfer --base " + key + " --to " + target + " --pose joy --out " + q(tmp_.path() / "x.ply") + " --data " + q(b));
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.last_err_line().find("has not joined a fleet: give --central"), std::string::npos) << r.err;
    ASSERT_EQ(run(join(b, "st-b")).status, 0);
    r = run(kCli + " transfer --base " + key + " --to " + target + " --pose joy --out " + q(tmp_.path() / "joined.ply") +
            " --json --data " + q(b));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(read_mesh(tmp_.path() / "joined.ply").V, read_mesh(tmp_.path() / "centre-joy.ply").V);

    // Animation from the centre: 100 % of a pose is the stored neutral + M, as for a local subject.
    r = run(kCli + " animate --subject " + key + " --pose surprise --out " + q(tmp_.path() / "anim-centre.ply") + " --json --data " + q(b));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(last_json(r.out)["fleet_origin"]["station"], "st-a");
    ASSERT_EQ(run(kCli + " animate --subject " + local_base + " --pose surprise --out " + q(tmp_.path() / "anim-local.ply") +
                  " --data " + q(local))
                  .status,
              0);
    EXPECT_EQ(read_mesh(tmp_.path() / "anim-centre.ply").V, read_mesh(tmp_.path() / "anim-local.ply").V);

    // Errors, one line each.
    const auto out = q(tmp_.path() / "err.ply");
    r = run(kCli + " transfer --base st-a/999 --to " + target + " --pose joy --out " + out + " --data " + q(b));
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.last_err_line().find("no subject st-a/999 at the centre"), std::string::npos) << r.err;
    r = run(kCli + " transfer --base st-a/" + std::to_string(empty.value) + " --to " + target + " --pose joy --out " + out +
            " --data " + q(b));
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.last_err_line().find("has no displacement matrices at the centre"), std::string::npos) << r.err;
    r = run(kCli + " transfer --base " + key + " --to " + target + " --pose joy --out " + out + " --data " + q(b) +
            " --central postgresql://facestation@127.0.0.1:1/fleet");
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.last_err_line().find("cannot connect to the central catalogue"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(tmp_.path() / "err.ply"));

    // A matrix damaged at the centre is refused by its checksum, not transferred.
    {
        setenv("PGPASSFILE", fleet_test::read_env_file(pg_env_).at("PGPASSFILE").c_str(), 1);
        pqxx::connection c(db_.url());
        pqxx::work tx(c);
        tx.exec_params("UPDATE displacements SET blob = set_byte(blob, 100, (get_byte(blob, 100) + 1) % 256) "
                       "WHERE station = 'st-a' AND subject_id = $1 AND pose = 'joy'",
                       base.value);
        tx.commit();
        unsetenv("PGPASSFILE");
    }
    r = run(kCli + " transfer --base " + key + " --to " + target + " --pose joy --out " + out + " --data " + q(b));
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.last_err_line().find("corrupt"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(tmp_.path() / "err.ply"));
}

}  // namespace
}  // namespace facestation::fleet
