// `facestation model train` and `facestation reconstruct` as users run them: a catalogue holding three
// simulated people (each scanned in three poses and corresponded directly with the pipeline, matrices
// included, instead of enrolled through the station: a tenth of the time), a model trained from it, a
// held-out person's simulated photo reconstructed and stored as a subject of kind "reconstructed",
// which `transfer` then animates; and bad input: a clear one-line error and nothing stored.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "../cli_run.h"
#include "facestation/core/image_io.h"
#include "facestation/core/mesh_io.h"
#include "facestation/core/range_image_io.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/face_model.h"
#include "facestation/processing/pipeline.h"
#include "facestation/processing/reconstruction.h"
#include "facestation/processing/rigid_alignment.h"
#include "facestation/sim/albedo.h"
#include "facestation/sim/person.h"
#include "facestation/sim/person_scan.h"
#include "facestation/sim/reconstruction_data.h"
#include "facestation/sim/simulated_operator.h"
#include "facestation/storage/catalogue.h"
#include "facestation/storage/provenance.h"

namespace facestation {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::run_shell;

// Scans person `seed` in three poses and stores captures, landmarks, level-4 meshes and matrices.
std::string store_simulated_person(storage::Catalogue& c, const processing::FaceModel& model, std::uint64_t seed) {
    const sim::Person person = sim::make_person(model, seed);
    sim::AlbedoOptions ao;
    ao.face_size = 512;
    ao.head_size = 256;
    const auto albedo = sim::paint_albedo(model, person, ao);
    const auto scanner = sim::photo_scanner_options(320);
    const auto subject = c.registry().add_subject(storage::NewSubject{});
    const auto session = c.records().open_session({subject, "test", "test", storage::SessionMode::kOperator, std::nullopt});
    std::optional<processing::CorrespondedScan> neutral;
    storage::CaptureId neutral_id;
    for (Pose pose : {Pose::kNeutral, Pose::kJoy, Pose::kSurprise}) {
        const auto scan = sim::scan_person(model, person, albedo, pose, 0, scanner);
        sim::OperatorOptions careful;
        careful.click_sigma_mm = 0;
        processing::PoseScan ps{std::string(pose_name(pose)), scan.scan.scan.range, scan.scan.scan.colour,
                                sim::place_landmarks(scan.scan.scan.raw, scan.truth.landmarks, careful).landmarks};
        const auto corresponded = processing::correspond_scan(ps);
        storage::NewCapture nc;
        nc.session = session;
        nc.pose = ps.pose;
        nc.verdict = storage::CaptureVerdict::kAccepted;
        nc.files = {{"range", "fsr", encode_range_image(ps.range)}, {"colour", "png", encode_png(*ps.colour)}};
        const auto id = c.records().add_capture(nc);
        storage::LandmarkSet set;
        set.capture = id;
        set.source = storage::LandmarkSource::kSimulated;
        set.author = "test";
        for (const auto& l : processing::base_face().landmarks) set.names.push_back(l.name);
        set.positions = ps.landmarks;
        c.records().add_landmarks(set);
        c.records().put_mesh(id, 4, corresponded.correspondence.mesh);
        if (pose == Pose::kNeutral) {
            neutral = corresponded;
            neutral_id = id;
            continue;
        }
        const auto rel = processing::relate_to_neutral(corresponded, *neutral);
        storage::NewDisplacements d;
        d.subject = subject;
        d.pose = ps.pose;
        d.capture = id;
        storage::MatrixProvenance provenance;
        provenance.neutral_capture = neutral_id;
        d.provenance_detail = storage::encode_provenance(provenance);
        d.D = rel.displacement.cast<float>();
        c.records().put_displacements(d);
    }
    return c.registry().subject(subject).pseudonym;
}

int subject_count(const fs::path& data) {
    storage::CatalogueOptions o;
    o.read_only = true;
    return static_cast<int>(storage::Catalogue(data, o).registry().subjects().size());
}

TEST(ReconstructCli, TrainsReconstructsStoresAndAnimatesAndRefusesBadInput) {
    const auto& model = processing::default_face_model();
    const fs::path dir = fs::temp_directory_path() / ("facestation-reconstruct-cli-" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    const fs::path data = dir / "data";
    std::string base;
    {
        storage::CatalogueOptions create;
        create.create = true;
        storage::Catalogue c(data, create);
        for (std::uint64_t s : {701u, 702u, 703u}) base = store_simulated_person(c, model, s);
    }
    const std::string cli = std::string(facestation_test_cli_path()) + " ";
    const std::string d = " --data " + data.string();

    // Train.
    auto r = run_shell(dir, cli + "model train --all --name small --json" + d);
    ASSERT_EQ(r.status, 0) << r.err;
    const json trained = json::parse(r.out);
    EXPECT_EQ(trained.at("faces").get<int>(), 9);
    EXPECT_EQ(trained.at("subjects").get<int>(), 3);
    EXPECT_EQ(trained.at("geometry_modes").get<int>(), 8);
    EXPECT_GT(trained.at("prior_weight").get<double>(), 0);

    // A held-out person's photo, the simulated operator's clicks (1 px) and the truth.
    const auto photo = sim::simulated_photo(model, 9901, 0, sim::photo_scanner_options(320));
    write_png(dir / "photo.png", photo.photo);
    std::ofstream(dir / "clicks.json") << processing::format_landmarks_2d(sim::operator_clicks_2d(photo.exact, 1.0, 3));
    {
        storage::CatalogueOptions o;
        o.read_only = true;
        const storage::Catalogue c(data, o);
        Mesh truth;
        truth.V = photo.truth;
        truth.F = processing::deserialise_model(c.records().model_blob(c.records().models().back().id)).F;
        write_ply(dir / "truth.ply", truth);
        const auto m = processing::deserialise_model(c.records().model_blob(c.records().models().back().id));
        const Eigen::Isometry3d T = processing::rigid_fit(m.mean_shape(), photo.truth);
        const double mean_face = ((m.mean_shape() * T.linear().transpose()).rowwise() + T.translation().transpose() - photo.truth).rowwise().norm().mean();
        std::ofstream(dir / "mean_face.txt") << mean_face;
    }
    const double mean_face = std::stod(testing::slurp(dir / "mean_face.txt"));
    const int before = subject_count(data);
    for (const std::string method : {"landmark-fit", "texture-pca"}) {
        r = run_shell(dir, cli + "reconstruct --photo " + (dir / "photo.png").string() + " --landmarks " + (dir / "clicks.json").string() +
                               " --method " + method + " --model small --truth " + (dir / "truth.ply").string() + " --out " + (dir / method).string() +
                               " --json" + d);
        ASSERT_EQ(r.status, 0) << r.err;
        const json out = json::parse(r.out);
        EXPECT_EQ(out.at("method"), method);
        EXPECT_EQ(out.at("coefficients").get<int>(), 8);
        EXPECT_GT(out.at("seconds").get<double>(), 0);
        EXPECT_LT(out.at("residual_px").get<double>(), 5.0);
        EXPECT_LT(out.at("error_mm").at("mean").get<double>(), mean_face) << method;
        EXPECT_TRUE(fs::exists(dir / method / "face.ply"));
        EXPECT_EQ(read_mesh(dir / method / "face.ply").V.rows(), 9648);
    }
    EXPECT_EQ(subject_count(data), before);  // no --new-subject: nothing stored

    // Stored as a reconstructed subject, then animated by transfer.
    r = run_shell(dir, cli + "reconstruct --photo " + (dir / "photo.png").string() + " --landmarks " + (dir / "clicks.json").string() +
                           " --new-subject --out " + (dir / "stored").string() + " --json" + d);
    ASSERT_EQ(r.status, 0) << r.err;
    const std::string recon = json::parse(r.out).at("subject");
    {
        storage::CatalogueOptions o;
        o.read_only = true;
        const storage::Catalogue c(data, o);
        const auto s = c.registry().resolve_subject(recon);
        EXPECT_EQ(s.kind, storage::SubjectKind::kReconstructed);
        const json prov = json::parse(s.provenance_json);
        EXPECT_EQ(prov.at("method"), "landmark-fit");
        EXPECT_EQ(prov.at("model"), "small");
        EXPECT_EQ(prov.at("photo_sha256").get<std::string>().size(), 64u);
    }
    r = run_shell(dir, cli + "transfer --base " + base + " --to " + recon + " --pose joy --out " + (dir / "joy.ply").string() + d);
    ASSERT_EQ(r.status, 0) << r.err;
    const Mesh neutral = read_mesh(dir / "stored" / "face.ply");
    const Mesh joy = read_mesh(dir / "joy.ply");
    ASSERT_EQ(joy.V.rows(), neutral.V.rows());
    EXPECT_GT((joy.V - neutral.V).rowwise().norm().maxCoeff(), 2.0);  // the smile moved the mouth
    r = run_shell(dir, cli + "transfer --base " + base + " --to " + recon + " --out " + (dir / "row.png").string() + d);
    EXPECT_EQ(r.status, 0) << r.err;
    // Exported and animated like a scanned subject: the poses come from the average base, and it says so.
    r = run_shell(dir, cli + "export --subject " + recon + " --json --out " + (dir / "recon-export").string() + d);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.err.find("has no poses of its own: using the average base"), std::string::npos) << r.err;
    EXPECT_FALSE(json::parse(r.out).at("morph_targets").empty());
    const Mesh recon_joy = read_mesh(dir / "recon-export" / "joy.ply");
    EXPECT_GT((recon_joy.V - neutral.V).rowwise().norm().maxCoeff(), 2.0);
    r = run_shell(dir, cli + "animate --subject " + recon + " --pose joy --out " + (dir / "recon-joy.png").string() + d);
    EXPECT_EQ(r.status, 0) << r.err;

    // Bad input: a one-line error, a non-zero status, nothing stored.
    const int stored = subject_count(data);
    std::ofstream(dir / "junk.png") << "not a png";
    std::ofstream(dir / "outside.json") << R"({"image":{"width":320,"height":240},"landmarks":[{"name":"nose_tip","x":400,"y":10}]})";
    std::ofstream(dir / "few.json") << R"({"image":{"width":320,"height":240},"landmarks":[{"name":"nose_tip","x":100,"y":10}]})";
    ColourImage tiny{20, 20, std::vector<std::uint8_t>(20 * 20 * 3, 90)};
    write_png(dir / "tiny.png", tiny);
    const std::string P = " --photo " + (dir / "photo.png").string(), L = " --landmarks " + (dir / "clicks.json").string();
    const std::vector<std::pair<std::string, std::string>> bad{
        {"reconstruct --photo " + (dir / "junk.png").string() + L, "junk.png"},
        {"reconstruct --photo " + (dir / "tiny.png").string() + " --landmarks " + (dir / "clicks.json").string(), "at least 32 x 32"},
        {"reconstruct" + P + " --landmarks " + (dir / "missing.json").string(), "missing.json"},
        {"reconstruct" + P + " --landmarks " + (dir / "outside.json").string(), "outside"},
        {"reconstruct" + P + " --landmarks " + (dir / "few.json").string(), "at least 6"},
        {"reconstruct" + P + L + " --model nosuch", "nosuch"},
        {"model train --all --name big --modes 20", "at most 8 modes"},
    };
    for (const auto& [args, expect] : bad) {
        r = run_shell(dir, cli + args + (args.rfind("model", 0) == 0 ? "" : " --new-subject --out " + (dir / "bad").string()) + d);
        EXPECT_NE(r.status, 0) << args;
        EXPECT_NE(r.last_err_line().find(expect), std::string::npos) << args << ": " << r.err;
    }
    EXPECT_EQ(subject_count(data), stored);
    storage::CatalogueOptions o;
    o.read_only = true;
    EXPECT_EQ(storage::Catalogue(data, o).records().models().size(), 1u);

    // Erasing a training subject makes the model stale: it reconstructs nobody until retrained.
    {
        storage::Catalogue c(data);
        EXPECT_EQ(c.maintenance().erase_subject(c.registry().resolve_subject(base).id).models_marked_stale, 1);
    }
    r = run_shell(dir, cli + "reconstruct" + P + L + " --model small --out " + (dir / "after-erasure").string() + d);
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.last_err_line().find("is stale"), std::string::npos) << r.err;
    fs::remove_all(dir);
}

}  // namespace
}  // namespace facestation
