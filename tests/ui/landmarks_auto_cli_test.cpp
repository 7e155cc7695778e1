// `facestation model train --kind landmarks` and `facestation landmarks auto` as users run them: a
// catalogue of five simulated people (corresponded the fast way), one of whom has automatic landmarks
// nobody reviewed and so must not train the model; the model trained and stored; a held-out person's
// raw scan placed by it; and bad input: no model, a model with too few subjects, a corrupt scan, a scan
// with no face: a clear one-line error, nothing written.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "../cli_run.h"
#include "../landmark_test_catalogue.h"
#include "facestation/core/image_io.h"
#include "facestation/core/mesh_io.h"
#include "facestation/processing/landmark_file.h"
#include "facestation/sim/albedo.h"
#include "facestation/sim/person.h"
#include "facestation/sim/person_scan.h"

namespace facestation {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::run_shell;

struct Dir {
    fs::path path;
    Dir() : path(fs::temp_directory_path() / ("facestation-landmarks-auto-" + std::to_string(::getpid()))) {
        fs::remove_all(path);
        fs::create_directories(path);
    }
    ~Dir() {
        std::error_code ec;
        fs::remove_all(path, ec);
    }
};

TEST(LandmarksAutoCli, TrainsOnReviewedLandmarksOnlyPlacesAHeldOutScanAndRefusesBadInput) {
    const auto& model = processing::default_face_model();
    Dir dir;
    const fs::path data = dir.path / "data", empty = dir.path / "empty";
    std::string unreviewed;
    {
        storage::CatalogueOptions create;
        create.create = true;
        storage::Catalogue c(data, create);
        for (std::uint64_t seed : {801u, 802u, 803u})
            testing::store_landmark_training_person(c, model, seed, {Pose::kNeutral, Pose::kJoy});
        // An automatic fit an operator confirmed trains; one nobody looked at does not.
        testing::store_landmark_training_person(c, model, 804, {Pose::kNeutral}, storage::LandmarkSource::kAuto,
                                                storage::LandmarkReview::kReviewed);
        const auto s = testing::store_landmark_training_person(c, model, 805, {Pose::kNeutral}, storage::LandmarkSource::kAuto);
        unreviewed = c.registry().subject(s).pseudonym;
        storage::Catalogue(empty, create);
    }
    const std::string cli = std::string(facestation_test_cli_path()) + " ";
    const std::string d = " --data " + data.string();

    // A held-out person's raw scan, its colour image and the truth.
    const sim::Person person = sim::make_person(model, 9811);
    sim::AlbedoOptions ao;
    ao.face_size = 512;
    ao.head_size = 256;
    const auto scan = sim::scan_person(model, person, sim::paint_albedo(model, person, ao), Pose::kNeutral, 0, testing::landmark_test_scanner());
    const fs::path raw = dir.path / "raw.ply", colour = dir.path / "colour.png", out = dir.path / "lm.json";
    write_ply(raw, scan.scan.scan.raw);
    write_png(colour, scan.scan.scan.colour);
    const std::string place = cli + "landmarks auto --scan " + raw.string() + " --color " + colour.string() + " --out " + out.string();

    // No model yet.
    auto r = run_shell(dir.path, place + " --data " + empty.string());
    EXPECT_EQ(r.status, 3) << r.err;
    EXPECT_NE(r.last_err_line().find("no landmarks model in the catalogue: run `facestation model train --kind landmarks`"), std::string::npos)
        << r.err;
    EXPECT_FALSE(fs::exists(out));

    // Train: four subjects (seven faces), the unreviewed one left out and named.
    r = run_shell(dir.path, cli + "model train --kind landmarks --all --name tiny --json" + d);
    ASSERT_EQ(r.status, 0) << r.err;
    const json trained = json::parse(r.out);
    EXPECT_EQ(trained.at("subjects").get<int>(), 4);
    EXPECT_EQ(trained.at("faces").get<int>(), 7);
    EXPECT_EQ(trained.at("neutral_faces").get<int>(), 4);
    EXPECT_EQ(trained.at("kind"), "landmarks");
    ASSERT_EQ(trained.at("skipped").size(), 1u) << trained.dump();
    EXPECT_NE(trained.at("skipped")[0].get<std::string>().find(unreviewed), std::string::npos) << trained.dump();
    EXPECT_NE(trained.at("skipped")[0].get<std::string>().find("not reviewed"), std::string::npos) << trained.dump();
    {
        storage::CatalogueOptions ro;
        ro.read_only = true;
        const storage::Catalogue c(data, ro);
        const auto models = c.records().models();
        ASSERT_EQ(models.size(), 1u);
        EXPECT_EQ(models[0].purpose, "landmarks");
        EXPECT_EQ(models[0].training_set.size(), 4u);
    }
    r = run_shell(dir.path, cli + "model list --json" + d);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(json::parse(r.out).at("models")[0].at("purpose"), "landmarks");

    // Too few subjects for the default minimum of 10.
    r = run_shell(dir.path, place + d);
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.last_err_line().find("has 4 subjects, needs >= 10"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
    // A name that is not there.
    r = run_shell(dir.path, place + " --model nonesuch --min-subjects 3" + d);
    EXPECT_EQ(r.status, 3) << r.err;
    EXPECT_NE(r.last_err_line().find("no landmarks model named \"nonesuch\""), std::string::npos) << r.err;

    // A corrupt scan.
    std::ofstream(dir.path / "corrupt.ply") << "ply\nformat ascii 1.0\nelement vertex 3\nend_header\n1 2\n";
    r = run_shell(dir.path, cli + "landmarks auto --scan " + (dir.path / "corrupt.ply").string() + " --out " + out.string() +
                                " --min-subjects 3" + d);
    EXPECT_EQ(r.status, 4) << r.err;
    EXPECT_NE(r.last_err_line().find("corrupt.ply"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));

    // No face: a flat board where the head should be.
    {
        Mesh board;
        const int n = 60;
        board.V.resize(n * n, 3);
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j) board.V.row(i * n + j) << (i - n / 2) * 4.0, (j - n / 2) * 4.0, -1200.0;
        board.F.resize(2 * (n - 1) * (n - 1), 3);
        int f = 0;
        for (int i = 0; i + 1 < n; ++i)
            for (int j = 0; j + 1 < n; ++j) {
                const int a = i * n + j;
                board.F.row(f++) << a, a + n, a + 1;
                board.F.row(f++) << a + 1, a + n, a + n + 1;
            }
        write_ply(dir.path / "board.ply", board);
    }
    r = run_shell(dir.path, cli + "landmarks auto --scan " + (dir.path / "board.ply").string() + " --out " + out.string() +
                                " --min-subjects 3" + d);
    EXPECT_EQ(r.status, 3) << r.err;
    EXPECT_NE(r.last_err_line().find("no face"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));

    // The held-out scan, placed by the tiny model.
    r = run_shell(dir.path, place + " --min-subjects 3 --json" + d);
    ASSERT_EQ(r.status, 0) << r.err;
    const json placed = json::parse(r.out);
    ASSERT_EQ(placed.at("landmarks").size(), 48u);
    for (const auto& l : placed.at("landmarks")) {
        EXPECT_GE(l.at("confidence").get<double>(), 0.0);
        EXPECT_LE(l.at("confidence").get<double>(), 1.0);
    }
    EXPECT_TRUE(placed.at("needs_review").is_boolean());
    EXPECT_EQ(placed.at("subjects").get<int>(), 4);
    // The file is the `correspond` format (the strict reader takes it) with the confidences beside.
    const Positions lm = processing::read_landmarks(out);
    const json file = json::parse(testing::slurp(out));
    EXPECT_EQ(file.at("source"), "auto");
    EXPECT_TRUE(file.at("landmarks")[0].contains("confidence"));
    const double error = (lm - scan.truth.landmarks).rowwise().norm().mean();
    EXPECT_LT(error, 10.0) << "mean landmark error " << error << " mm";
    std::printf("held-out scan, tiny model (4 subjects): mean landmark error %.2f mm, overall confidence %.2f\n", error,
                placed.at("overall_confidence").get<double>());

    // Human output: one line per landmark and the verdict.
    r = run_shell(dir.path, place + " --min-subjects 3" + d);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("nose_tip"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("overall confidence"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace facestation
