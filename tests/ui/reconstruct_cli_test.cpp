// `facestation model train` and `facestation reconstruct` as users run them: a catalogue holding three
// simulated people (each scanned in three poses and corresponded directly with the pipeline, matrices
// included, instead of enrolled through the station: a tenth of the time), a model trained from it, a
// held-out person's simulated photo reconstructed and stored as a subject of kind "reconstructed",
// which `transfer` then animates; and bad input: a clear one-line error and nothing stored.
#include <gtest/gtest.h>

#include <cctype>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "../cli_run.h"
#include "facestation/core/image_io.h"
#include "facestation/core/mesh_io.h"
#include "facestation/core/range_image_io.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/face_regions.h"
#include "facestation/processing/face_model.h"
#include "facestation/processing/mesh_quality.h"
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

// Per stored pose, the folded triangles of the filled matrix and of the raw one, as the processing
// measured them (kept in the matrix's provenance record, as the station's processing job keeps them).
using StoredFolds = std::map<std::string, std::pair<int, int>>;

// Scans person `seed` in three poses and stores captures, landmarks, level-4 meshes and matrices.
std::string store_simulated_person(storage::Catalogue& c, const processing::FaceModel& model, std::uint64_t seed,
                                   StoredFolds* folds = nullptr) {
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
        provenance.record_json = json{{"mesh_quality", json::parse(processing::mesh_quality_json(rel.mesh_quality))},
                                      {"raw_mesh_quality", json::parse(processing::mesh_quality_json(rel.raw_mesh_quality))}}
                                     .dump();
        if (folds) (*folds)[ps.pose] = {rel.mesh_quality.folded, rel.raw_mesh_quality.folded};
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
    StoredFolds base_folds;
    {
        storage::CatalogueOptions create;
        create.create = true;
        storage::Catalogue c(data, create);
        for (std::uint64_t s : {701u, 702u, 703u}) base = store_simulated_person(c, model, s, &base_folds);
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
    // Reading the catalogue and training are timed apart, and the two make the whole.
    EXPECT_GT(trained.at("read_seconds").get<double>(), 0);
    EXPECT_GT(trained.at("train_seconds").get<double>(), 0);
    EXPECT_NEAR(trained.at("read_seconds").get<double>() + trained.at("train_seconds").get<double>(), trained.at("seconds").get<double>(), 1e-6);

    // `catalogue show` prints the folds the processing measured, filled then raw, with each matrix.
    r = run_shell(dir, cli + "catalogue show " + base + d);
    ASSERT_EQ(r.status, 0) << r.err;
    ASSERT_EQ(base_folds.size(), 2u);
    for (const auto& [pose, counts] : base_folds) {
        const auto line = r.out.find("displacements " + pose);
        ASSERT_NE(line, std::string::npos) << r.out;
        const std::string text = r.out.substr(line, r.out.find('\n', line) - line);
        // The number whole: "3" must not match "30".
        const auto has = [&](const std::string& words, int n) {
            const std::string want = words + std::to_string(n);
            const auto at = text.find(want);
            return at != std::string::npos && (at + want.size() == text.size() || !std::isdigit(static_cast<unsigned char>(text[at + want.size()])));
        };
        EXPECT_TRUE(has(", folded triangles ", counts.first)) << text;
        EXPECT_TRUE(has(", raw ", counts.second)) << text;
    }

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
    // The photo avatar's transferred poses fold no more than 10 triangles, from one person and from the
    // average of the others, by either method (the photo's face has slivers of its own at the lids).
    for (const std::string& from : {base, std::string("average")})
        for (const std::string method : {"box", "deformation"})
            for (const std::string pose : {"joy", "surprise"}) {
                const fs::path ply = dir / ("avatar-" + method + "-" + pose + ".ply");
                r = run_shell(dir, cli + "transfer --base " + from + " --to " + recon + " --pose " + pose + " --method " + method + " --out " +
                                       ply.string() + d);
                ASSERT_EQ(r.status, 0) << r.err;
                const Mesh posed = read_mesh(ply);
                ASSERT_EQ(posed.V.rows(), neutral.V.rows());
                const auto q = processing::measure_mesh_quality(neutral.V, posed.V, processing::corresponded_triangles());
                std::printf("photo avatar, %s from %s (%s): %d folded, %d collapsed of %d\n", pose.c_str(), from.c_str(), method.c_str(),
                            q.folded, q.collapsed, q.triangles);
                EXPECT_LE(q.folded, 10) << pose << " from " << from << " by " << method;
                EXPECT_GT((posed.V - neutral.V).rowwise().norm().maxCoeff(), 2.0) << pose << " from " << from;
            }
    // Exported and animated like a scanned subject: the poses come from the average base, and it says so.
    r = run_shell(dir, cli + "export --subject " + recon + " --json --out " + (dir / "recon-export").string() + d);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.err.find("has no poses of its own: using the average base"), std::string::npos) << r.err;
    EXPECT_FALSE(json::parse(r.out).at("morph_targets").empty());
    const Mesh recon_joy = read_mesh(dir / "recon-export" / "joy.ply");
    EXPECT_GT((recon_joy.V - neutral.V).rowwise().norm().maxCoeff(), 2.0);
    r = run_shell(dir, cli + "animate --subject " + recon + " --pose joy --out " + (dir / "recon-joy.png").string() + d);
    EXPECT_EQ(r.status, 0) << r.err;

    // A photo with two faces: the larger is reconstructed, and a warning says so and names it.
    {
        const auto small_face = sim::simulated_photo(model, 9902, 0, sim::photo_scanner_options(320));
        const auto large_face = sim::simulated_photo(model, 9903, 0, sim::photo_scanner_options(480));
        ColourImage group{small_face.photo.width + large_face.photo.width, std::max(small_face.photo.height, large_face.photo.height), {}};
        group.rgb.assign(static_cast<std::size_t>(group.width) * static_cast<std::size_t>(group.height) * 3, 0);
        const auto paste = [&](const ColourImage& from, int x0) {
            for (int y = 0; y < from.height; ++y)
                std::copy_n(from.rgb.begin() + static_cast<long>(y) * from.width * 3, from.width * 3,
                            group.rgb.begin() + (static_cast<long>(y) * group.width + x0) * 3);
        };
        paste(small_face.photo, 0);
        paste(large_face.photo, small_face.photo.width);
        write_png(dir / "two.png", group);
        r = run_shell(dir, cli + "reconstruct --photo " + (dir / "two.png").string() + " --landmarks auto --model small --out " +
                               (dir / "two").string() + " --json" + d);
        ASSERT_EQ(r.status, 0) << r.err;
        const json two = json::parse(r.out);
        EXPECT_EQ(two.at("faces_found").at("count").get<int>(), 2) << r.out;
        const int used_x = two.at("faces_found").at("used_centre_px").at(0).get<int>();
        EXPECT_GT(used_x, small_face.photo.width) << "the larger face is on the right";
        const auto warning = r.err.find("facestation: warning: ");
        ASSERT_NE(warning, std::string::npos) << r.err;
        const std::string said = r.err.substr(warning, r.err.find('\n', warning) - warning);
        EXPECT_NE(said.find("two.png shows 2 faces; reconstructing the largest"), std::string::npos) << said;
        EXPECT_NE(said.find("centred at x " + std::to_string(used_x)), std::string::npos) << said;
        // One face: no warning.
        r = run_shell(dir, cli + "reconstruct --photo " + (dir / "photo.png").string() + " --landmarks auto --model small --out " +
                               (dir / "one").string() + " --json" + d);
        ASSERT_EQ(r.status, 0) << r.err;
        EXPECT_EQ(json::parse(r.out).at("faces_found").at("count").get<int>(), 1);
        EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
    }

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
    // Retrained in words: the faces read, and the reading and the training timed apart.
    r = run_shell(dir, cli + "model train --all --name again" + d);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.err.find("facestation: read 6 faces of 2 subjects in "), std::string::npos) << r.err;
    EXPECT_NE(r.out.find("6 faces of 2 subjects"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find(" s (reading the catalogue "), std::string::npos) << r.out;
    EXPECT_NE(r.out.find(" s, training "), std::string::npos) << r.out;
    fs::remove_all(dir);
}

}  // namespace
}  // namespace facestation
