// Eyes and an inner mouth (face_parts.h) on simulated people in the 9,648-vertex correspondence: an open
// mouth rendered offscreen shows no background inside the lips, the eyeballs sit behind the lids in every
// pose, the jaw's parts follow the chin, and the .glb carries the parts beside an unchanged face.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstring>
#include <set>

#include "../processing/animation_truth.h"
#include "faces_test_support.h"
#include "facestation/faces/face_export.h"
#include "facestation/faces/face_parts.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/face_regions.h"
#include "facestation/processing/surface_query.h"

namespace facestation::faces {
namespace {

const processing::FaceModel& model() { return processing::default_face_model(); }

Face sim_face(std::uint64_t seed) {
    const auto s = facestation::testing::make_subject(model(), seed);
    Face f;
    f.subject.pseudonym = "S-SIM" + std::to_string(seed);
    f.basis = s.basis;
    f.mesh.V = s.basis.neutral;
    f.mesh.F = processing::corresponded_triangles();
    return f;
}

Positions posed(const Face& f, const std::string& pose) {
    for (std::size_t k = 0; k < f.basis.names.size(); ++k)
        if (f.basis.names[k] == pose) return f.basis.neutral + f.basis.displacements[k];
    ADD_FAILURE() << "no pose " << pose;
    return f.basis.neutral;
}

// Pixels of the background enclosed by the face (not reachable from the image border through
// background): the mouth's hole in a render of the bare face.
std::vector<char> enclosed_background(const ColourImage& img, const processing::Rgb& bg) {
    const int w = img.width, h = img.height;
    auto is_bg = [&](int i) { return std::memcmp(&img.rgb[static_cast<std::size_t>(i) * 3], bg.data(), 3) == 0; };
    std::vector<char> outside(static_cast<std::size_t>(w * h), 0);
    std::vector<int> stack;
    for (int x = 0; x < w; ++x) stack.push_back(x), stack.push_back((h - 1) * w + x);
    for (int y = 0; y < h; ++y) stack.push_back(y * w), stack.push_back(y * w + w - 1);
    while (!stack.empty()) {
        const int i = stack.back();
        stack.pop_back();
        if (outside[static_cast<std::size_t>(i)] || !is_bg(i)) continue;
        outside[static_cast<std::size_t>(i)] = 1;
        const int x = i % w, y = i / w;
        if (x > 0) stack.push_back(i - 1);
        if (x + 1 < w) stack.push_back(i + 1);
        if (y > 0) stack.push_back(i - w);
        if (y + 1 < h) stack.push_back(i + w);
    }
    std::vector<char> enclosed(outside.size(), 0);
    for (int i = 0; i < w * h; ++i) enclosed[static_cast<std::size_t>(i)] = is_bg(i) && !outside[static_cast<std::size_t>(i)];
    return enclosed;
}

TEST(FaceParts, AnOpenMouthShowsNoBackgroundInsideTheLips) {
    const processing::Rgb bg = processing::RenderOptions{}.background;
    for (const std::uint64_t seed : {3u, 11u}) {
        Face face = sim_face(seed);
        const auto box = framing_box(face.basis);
        for (const char* pose : {"surprise", "joy", "fear"}) {
            const Positions V = posed(face, pose);
            Face bare = face;
            bare.eyes_and_mouth = false;
            const auto hole = enclosed_background(render_face(bare, V, {}, box), bg);
            const ColourImage with = render_face(face, V, {}, box);
            int hole_px = 0, background_px = 0;
            for (std::size_t i = 0; i < hole.size(); ++i)
                if (hole[i]) {
                    ++hole_px;
                    background_px += std::memcmp(&with.rgb[i * 3], bg.data(), 3) == 0;
                }
            // The bare face shows the background through its open mouth; with the inner mouth, none of it.
            if (std::string(pose) == "surprise") {
                EXPECT_GT(hole_px, 300) << "seed " << seed << " " << pose;
            }
            EXPECT_EQ(background_px, 0) << "seed " << seed << " " << pose << ": of " << hole_px << " hole pixels";
        }
    }
}

TEST(FaceParts, EyeballsSitBehindTheLidsInEveryPose) {
    for (const std::uint64_t seed : {3u, 11u}) {
        const Face face = sim_face(seed);
        const FaceParts parts = fit_face_parts(face, model());
        for (std::size_t k = 0; k <= face.basis.names.size(); ++k) {
            const Positions V = k == 0 ? face.basis.neutral : Positions(face.basis.neutral + face.basis.displacements[k - 1]);
            const std::string pose = k == 0 ? "neutral" : face.basis.names[k - 1];
            const processing::SurfaceQuery skin(V, face.mesh.F);  // every face triangle, eye openings included
            const auto at = part_positions(parts, V);
            for (int eye = 0; eye < 2; ++eye) {
                ASSERT_EQ(parts.parts[static_cast<std::size_t>(eye)].name.substr(0, 4), "eye_");
                int checked = 0;
                double worst = -1e9;
                const Positions& P = at[static_cast<std::size_t>(eye)];
                for (Eigen::Index i = 0; i < P.rows(); ++i) {
                    // The model frame's +z is out of the face: the skin must be in front (t >= 0) of each vertex.
                    const auto hit = skin.nearest_hit_on_line(P.row(i).transpose(), Eigen::Vector3d::UnitZ(), 12.0);
                    if (!hit) continue;
                    ++checked;
                    worst = std::max(worst, -hit->t);
                }
                EXPECT_GT(checked, 500) << pose;
                EXPECT_LT(worst, 0.5) << "seed " << seed << " " << pose << " eye " << eye << ": an eyeball vertex is in front of the skin by " << worst << " mm";
            }
        }
    }
}

TEST(FaceParts, TheEyeOpeningsShowTheEyeballs) {
    Face face = sim_face(3);
    const auto box = framing_box(face.basis);
    Face bare = face;
    bare.eyes_and_mouth = false;
    const ColourImage a = render_face(bare, face.basis.neutral, {}, box), b = render_face(face, face.basis.neutral, {}, box);
    // Dark pixels (iris and pupil) appear where the bare face is skin.
    int dark = 0;
    for (std::size_t i = 0; i < a.rgb.size(); i += 3) {
        const int la = a.rgb[i] + a.rgb[i + 1] + a.rgb[i + 2], lb = b.rgb[i] + b.rgb[i + 1] + b.rgb[i + 2];
        dark += lb < 150 && la > 300;
    }
    EXPECT_GT(dark, 100);
}

// A texture that is blue within 5 mm of each fitted iris's centre (seen from the front) and white
// elsewhere: the irises take the blue, the scleras the white; an all-skin texture gives plain colours.
TEST(FaceParts, IrisAndScleraComeFromTheFacesImageWhenItShowsThem) {
    Face face = sim_face(3);
    const Positions& N = face.mesh.V;
    const FaceParts untextured = fit_face_parts(face, model());
    Eigen::Vector2d centre[2];
    for (int eye = 0; eye < 2; ++eye) {
        const FacePart& part = untextured.parts[static_cast<std::size_t>(eye)];
        ASSERT_EQ(part.pieces[1].material.substr(0, 4), "iris");
        std::set<int> ids(part.pieces[1].F.data(), part.pieces[1].F.data() + part.pieces[1].F.size());
        Eigen::Vector2d c = Eigen::Vector2d::Zero();
        for (const int v : ids) c += part.V.row(v).head<2>().transpose();
        centre[eye] = c / static_cast<double>(ids.size());
    }
    face.texture = ColourImage{};
    face.texture->width = 2;
    face.texture->height = 1;
    face.texture->rgb = {40, 60, 160, 240, 240, 236};
    face.mesh.uv.resize(N.rows(), 2);
    for (Eigen::Index i = 0; i < N.rows(); ++i) {
        const bool iris = (N.row(i).head<2>().transpose() - centre[0]).norm() < 5.0 || (N.row(i).head<2>().transpose() - centre[1]).norm() < 5.0;
        face.mesh.uv.row(i) << (iris ? 0.25 : 0.75), 0.5;
    }
    const FaceParts parts = fit_face_parts(face, model());
    for (int eye = 0; eye < 2; ++eye) {
        const auto& pieces = parts.parts[static_cast<std::size_t>(eye)].pieces;
        EXPECT_EQ(pieces[1].colour, (processing::Rgb{40, 60, 160})) << eye;
        EXPECT_EQ(pieces[0].colour, (processing::Rgb{240, 240, 236})) << eye;
    }
    face.texture->rgb = {200, 150, 130, 200, 150, 130};  // skin everywhere: nothing to read
    const FaceParts plain = fit_face_parts(face, model());
    EXPECT_NE(plain.parts[0].pieces[1].colour, (processing::Rgb{200, 150, 130}));
    EXPECT_NE(plain.parts[0].pieces[0].colour, (processing::Rgb{200, 150, 130}));
}

TEST(FaceParts, AClosedEyeIsDrawnWithItsLidSkin) {
    const Face face = sim_face(3);
    const FaceParts parts = fit_face_parts(face, model());
    const auto open = eye_openness(parts, face.basis.neutral), closed = eye_openness(parts, posed(face, "eyes_closed"));
    const Eigen::Index skin = parts.face_triangles.rows(), openings = parts.openings[0].rows() + parts.openings[1].rows();
    ASSERT_EQ(skin + openings, face.mesh.F.rows());
    EXPECT_DOUBLE_EQ(open[0], 1.0);
    for (int eye = 0; eye < 2; ++eye) EXPECT_LT(closed[static_cast<std::size_t>(eye)], kClosedEyeOpenness) << eye;
    const Mesh a = mesh_with_parts(parts, face.basis.neutral, {}, {200, 160, 140});
    const Mesh b = mesh_with_parts(parts, posed(face, "eyes_closed"), {}, {200, 160, 140});
    EXPECT_EQ(b.F.rows() - a.F.rows(), openings);
    EXPECT_EQ(a.V.rows(), b.V.rows());
}

TEST(FaceParts, JawPartsFollowTheChinAndTheUpperTeethStay) {
    const Face face = sim_face(3);
    const FaceParts parts = fit_face_parts(face, model());
    const Positions V = posed(face, "surprise");
    const int chin = *processing::base_face().index_of("chin");
    const Eigen::RowVector3d chin_moved = V.row(chin) - face.basis.neutral.row(chin);
    ASSERT_GT(chin_moved.norm(), 3.0) << "surprise should open the jaw";
    const auto rest = part_positions(parts, face.basis.neutral), at = part_positions(parts, V);
    const FacePart& teeth = parts.parts[3];
    ASSERT_EQ(teeth.name, "teeth");
    Eigen::RowVector3d upper = Eigen::RowVector3d::Zero(), lower = Eigen::RowVector3d::Zero();
    int nu = 0, nl = 0;
    for (Eigen::Index i = 0; i < teeth.V.rows(); ++i) {
        const Eigen::RowVector3d d = at[3].row(i) - rest[3].row(i);
        if (teeth.jaw(i) > 0.5) lower += d, ++nl;
        else upper += d, ++nu;
    }
    ASSERT_GT(nu, 500);
    ASSERT_GT(nl, 500);
    EXPECT_LT((upper / nu).norm(), 1.0);
    EXPECT_LT((lower / nl - chin_moved).norm(), 1.5) << "lower teeth moved " << lower / nl << ", chin " << chin_moved;
    // The lower teeth sit below the upper ones, and the whole mouth is behind the lips.
    EXPECT_LT((lower / nl).y(), 0.0);
}

TEST(FaceParts, GlbCarriesThePartsBesideAnUnchangedFace) {
    Face face = sim_face(3);
    const Animation a = default_animation(face);
    auto json_of = [](const std::string& glb) {
        std::uint32_t len = 0;
        std::memcpy(&len, glb.data() + 12, 4);
        return nlohmann::json::parse(glb.substr(20, len));
    };
    const auto j = json_of(encode_face_glb(face, a));
    ASSERT_EQ(j["meshes"].size(), 5u);
    EXPECT_EQ(j["meshes"][0]["name"], "face");
    const auto& fp = j["meshes"][0]["primitives"][0];
    EXPECT_EQ(j["accessors"][fp["attributes"]["POSITION"].get<int>()]["count"], 9648);
    EXPECT_EQ(fp["targets"].size(), face.basis.names.size());
    std::set<std::string> names;
    for (std::size_t m = 1; m < 5; ++m) {
        const auto& mesh = j["meshes"][m];
        names.insert(mesh["name"].get<std::string>());
        EXPECT_EQ(mesh["extras"]["targetNames"], j["meshes"][0]["extras"]["targetNames"]);
        for (const auto& prim : mesh["primitives"]) EXPECT_EQ(prim["targets"].size(), face.basis.names.size());
    }
    EXPECT_EQ(names, (std::set<std::string>{"eye_l", "eye_r", "mouth", "teeth"}));
    EXPECT_EQ(j["scenes"][0]["nodes"].size(), 5u);
    EXPECT_EQ(j["animations"][0]["channels"].size(), 5u);  // the face and every part follow the same weights
    // The bare face: one mesh with every triangle.
    face.eyes_and_mouth = false;
    const auto bare = json_of(encode_face_glb(face, a));
    ASSERT_EQ(bare["meshes"].size(), 1u);
    EXPECT_EQ(bare["accessors"][bare["meshes"][0]["primitives"][0]["indices"].get<int>()]["count"], 3 * 18944);
}

TEST(FaceParts, AFaceOfAnotherTopologyHasNone) {
    EXPECT_EQ(face_parts(testing::grid_face()), nullptr);
    Face face = sim_face(3);
    face.eyes_and_mouth = false;
    EXPECT_EQ(face_parts(face), nullptr);
    EXPECT_FACES_ERROR(fit_face_parts(testing::grid_face(), model()), ErrorCode::kInvalidArgument, "9,648 vertices");
}

}  // namespace
}  // namespace facestation::faces
