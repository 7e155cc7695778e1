// The station with automatic landmarks, as `facestation enrol --sim` runs it on a one-pose
// plan: with a landmarks model of enough subjects in the catalogue the landmarks are the model's (source
// auto, its id, 48 confidences); without one, or with --auto-landmarks off, the simulated operator's; a
// required model that is missing stops the enrolment before anything is recorded; and an unsure fit (the
// review threshold at 1.0) goes through "landmarks need review": corrected by the operator (a reviewed
// simulated set after the automatic one), or at a kiosk kept flagged for the console; and a model one of
// whose training subjects was erased is stale and used no more.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "../cli_run.h"
#include "../landmark_test_catalogue.h"
#include "facestation/capture/landmark_models.h"

namespace facestation {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct Dir {
    fs::path path;
    Dir() : path(fs::temp_directory_path() / ("facestation-auto-station-" + std::to_string(::getpid()))) {
        fs::remove_all(path);
        fs::create_directories(path);
    }
    ~Dir() {
        std::error_code ec;
        fs::remove_all(path, ec);
    }
};

std::vector<json> json_lines(const std::string& out) {
    std::vector<json> v;
    std::istringstream in(out);
    for (std::string line; std::getline(in, line);)
        if (!line.empty() && line[0] == '{') v.push_back(json::parse(line));
    return v;
}

// The landmark sets of the newest enrolled subject's neutral capture, oldest first.
std::vector<storage::LandmarkSet> neutral_sets(const fs::path& data, std::int64_t subject) {
    storage::CatalogueOptions ro;
    ro.read_only = true;
    const storage::Catalogue c(data, ro);
    for (const auto& cap : c.records().subject_captures(storage::SubjectId(subject)))
        if (cap.pose == "neutral") return c.records().landmarks(cap.id);
    return {};
}

TEST(AutoLandmarksStation, UsesTheModelWhenThereFallsBackWithoutAndAsksForReviewWhenUnsure) {
    const auto& model = processing::default_face_model();
    Dir dir;
    const fs::path data = dir.path / "data";
    storage::ModelId model_id;
    {
        storage::CatalogueOptions create;
        create.create = true;
        storage::Catalogue c(data, create);
        for (std::uint64_t seed : {811u, 812u, 813u, 814u}) testing::store_landmark_training_person(c, model, seed, {Pose::kNeutral});
    }
    const std::string cli = std::string(facestation_test_cli_path()) + " ";
    const std::string enrol = cli + "enrol --sim --poses neutral --no-process --behaviour still --json --data " + data.string();

    // No model: a required one stops the enrolment before a session is opened; auto falls back.
    auto r = testing::run_shell(dir.path, enrol + " --subject-seed 21 --auto-landmarks on");
    EXPECT_EQ(r.status, 3) << r.err;
    EXPECT_NE(r.out.find("no landmarks model in the catalogue"), std::string::npos) << r.out << r.err;
    {
        storage::CatalogueOptions ro;
        ro.read_only = true;
        EXPECT_EQ(storage::Catalogue(data, ro).registry().subjects().size(), 4u);  // nobody registered for nothing
    }
    r = testing::run_shell(dir.path, enrol + " --subject-seed 21");
    ASSERT_EQ(r.status, 0) << r.err;
    json summary = json_lines(r.out).back();
    EXPECT_FALSE(summary.at("landmarks").at("auto").get<bool>()) << summary.dump();
    auto sets = neutral_sets(data, summary.at("subject_id").get<std::int64_t>());
    ASSERT_EQ(sets.size(), 1u);
    EXPECT_EQ(sets[0].source, storage::LandmarkSource::kSimulated);
    EXPECT_FALSE(sets[0].model.has_value());

    // A model of four subjects (the fallback subject above has an operator's landmarks but no mesh:
    // not processed, so not a training face).
    r = testing::run_shell(dir.path, cli + "model train --kind landmarks --all --name station4 --json --data " + data.string());
    ASSERT_EQ(r.status, 0) << r.err;
    model_id = storage::ModelId(json::parse(r.out).at("model").get<std::int64_t>());
    EXPECT_EQ(json::parse(r.out).at("subjects").get<int>(), 4);

    // Four subjects are below the default minimum (10): the operator still places them.
    r = testing::run_shell(dir.path, enrol + " --subject-seed 22");
    ASSERT_EQ(r.status, 0) << r.err;
    summary = json_lines(r.out).back();
    EXPECT_FALSE(summary.at("landmarks").at("auto").get<bool>()) << summary.dump();

    // With the minimum at 3: the model places them, with its id and confidences.
    r = testing::run_shell(dir.path, enrol + " --subject-seed 23 --auto-landmarks-min-subjects 3 --landmark-review-below 0");
    ASSERT_EQ(r.status, 0) << r.err;
    summary = json_lines(r.out).back();
    ASSERT_TRUE(summary.at("landmarks").at("auto").get<bool>()) << summary.dump();
    EXPECT_EQ(summary.at("landmarks").at("model").get<std::int64_t>(), model_id.value);
    EXPECT_EQ(summary.at("landmarks").at("auto_placed").get<int>() + summary.at("landmarks").at("fallbacks").get<int>(),
              summary.at("captures").get<int>());
    sets = neutral_sets(data, summary.at("subject_id").get<std::int64_t>());
    ASSERT_FALSE(sets.empty());
    // The fit is stored first in every case; a small model's fit may still ask for a review for
    // other reasons than the threshold (many unsure landmarks), and then the operator's set follows.
    const int reviewed = summary.at("landmarks").at("reviewed").get<int>();
    ASSERT_EQ(summary.at("landmarks").at("fallbacks").get<int>(), 0) << summary.dump();
    ASSERT_EQ(sets.size(), 1u + static_cast<std::size_t>(reviewed));
    EXPECT_EQ(sets[0].source, storage::LandmarkSource::kAuto);
    EXPECT_EQ(sets[0].model, model_id);
    EXPECT_EQ(sets[0].confidence.size(), 48u);
    EXPECT_TRUE(sets[0].overall_confidence.has_value());
    if (reviewed == 0) {
        EXPECT_EQ(sets[0].review, storage::LandmarkReview::kNone);
        EXPECT_FALSE(capture::trains_landmark_model(sets[0]));  // nobody looked at it
    }

    // Off: the operator, model or not.
    r = testing::run_shell(dir.path, enrol + " --subject-seed 24 --auto-landmarks off --auto-landmarks-min-subjects 3");
    ASSERT_EQ(r.status, 0) << r.err;
    summary = json_lines(r.out).back();
    EXPECT_FALSE(summary.at("landmarks").at("auto").get<bool>());
    EXPECT_EQ(neutral_sets(data, summary.at("subject_id").get<std::int64_t>()).back().source, storage::LandmarkSource::kSimulated);

    // Unsure (every fit is below 1.0), operator mode: the enrolment waits at landmark_review, the
    // simulated operator corrects, and the correction is the newest set, reviewed, after the fit.
    r = testing::run_shell(dir.path, enrol + " --subject-seed 25 --auto-landmarks on --auto-landmarks-min-subjects 3 --landmark-review-below 1.0");
    ASSERT_EQ(r.status, 0) << r.err;
    auto lines = json_lines(r.out);
    summary = lines.back();
    bool state_seen = false, review_seen = false;
    for (const auto& e : lines) {
        state_seen = state_seen || (e.value("event", "") == "state" && e.value("step", "") == "landmark_review");
        if (e.value("event", "") == "landmark_review" && !e.at("detail").value("fallback", false)) {
            review_seen = true;
            EXPECT_EQ(e.at("detail").at("reviewer"), "operator");
            EXPECT_FALSE(e.at("detail").at("portuguese").get<std::string>().empty());
            EXPECT_EQ(e.at("detail").at("confidence").size(), 48u);
        }
    }
    EXPECT_TRUE(state_seen) << r.out;
    EXPECT_TRUE(review_seen) << r.out;
    EXPECT_GE(summary.at("landmarks").at("reviewed").get<int>(), 1) << summary.dump();
    sets = neutral_sets(data, summary.at("subject_id").get<std::int64_t>());
    ASSERT_EQ(sets.size(), 2u);
    EXPECT_EQ(sets[0].source, storage::LandmarkSource::kAuto);
    EXPECT_EQ(sets[0].review, storage::LandmarkReview::kReviewed);
    EXPECT_EQ(sets[1].source, storage::LandmarkSource::kSimulated);
    EXPECT_EQ(sets[1].review, storage::LandmarkReview::kReviewed);
    EXPECT_TRUE(capture::trains_landmark_model(sets[1]));

    // The same at a kiosk: kept flagged, the enrolment goes on, the console's review list has it.
    r = testing::run_shell(dir.path, enrol + " --subject-seed 26 --kiosk --auto-landmarks on --auto-landmarks-min-subjects 3 --landmark-review-below 1.0");
    ASSERT_EQ(r.status, 0) << r.err;
    summary = json_lines(r.out).back();
    EXPECT_EQ(summary.at("step"), "processing_queued");
    EXPECT_GE(summary.at("landmarks").at("reviews_pending").get<int>(), 1) << summary.dump();
    sets = neutral_sets(data, summary.at("subject_id").get<std::int64_t>());
    ASSERT_EQ(sets.size(), 1u);
    EXPECT_EQ(sets[0].source, storage::LandmarkSource::kAuto);
    EXPECT_EQ(sets[0].review, storage::LandmarkReview::kNeeded);
    EXPECT_FALSE(sets[0].review_reasons.empty());
    {
        storage::CatalogueOptions ro;
        ro.read_only = true;
        const storage::Catalogue c(data, ro);
        const auto pending = c.records().captures_needing_landmark_review();
        ASSERT_EQ(pending.size(), 1u);
        EXPECT_EQ(pending[0], sets[0].capture);
        EXPECT_TRUE(c.maintenance().check().ok());
    }
    r = testing::run_shell(dir.path, cli + "landmarks show --capture " + std::to_string(sets[0].capture.value) + " --data " + data.string());
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("NEEDS REVIEW"), std::string::npos) << r.out;
    // The operator's correction (a file import here) is a reviewed manual set: the review list empties.
    r = testing::run_shell(dir.path, cli + "landmarks show --json --capture " + std::to_string(sets[0].capture.value) + " --data " + data.string());
    ASSERT_EQ(r.status, 0) << r.err;
    std::ofstream(dir.path / "lm.json") << r.out;
    r = testing::run_shell(dir.path, cli + "landmarks import --no-reprocess --capture " + std::to_string(sets[0].capture.value) + " --file " +
                                         (dir.path / "lm.json").string() + " --data " + data.string());
    ASSERT_EQ(r.status, 0) << r.err;
    sets = neutral_sets(data, summary.at("subject_id").get<std::int64_t>());
    ASSERT_EQ(sets.size(), 2u);
    EXPECT_EQ(sets[1].source, storage::LandmarkSource::kManual);
    EXPECT_EQ(sets[1].review, storage::LandmarkReview::kReviewed);
    storage::CatalogueOptions ro;
    ro.read_only = true;
    EXPECT_TRUE(storage::Catalogue(data, ro).records().captures_needing_landmark_review().empty());

    // Erasing a subject the model learned from makes it stale: it places nobody's landmarks any more
    // (auto falls back to the operator and says why; a required model stops the enrolment).
    {
        storage::Catalogue c(data);
        EXPECT_EQ(c.maintenance().erase_subject(c.registry().subjects().front().id).models_marked_stale, 1);
    }
    r = testing::run_shell(dir.path, enrol + " --subject-seed 27 --auto-landmarks-min-subjects 3");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_FALSE(json_lines(r.out).back().at("landmarks").at("auto").get<bool>()) << r.out;
    EXPECT_NE(r.out.find("is stale"), std::string::npos) << r.out;
    r = testing::run_shell(dir.path, enrol + " --subject-seed 28 --auto-landmarks on --auto-landmarks-min-subjects 3");
    EXPECT_NE(r.status, 0);
    EXPECT_NE((r.out + r.err).find("retrain it"), std::string::npos) << r.out << r.err;
}

}  // namespace
}  // namespace facestation
