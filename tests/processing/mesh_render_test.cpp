// The offscreen renderer: framing, Lambert + specular shading on a plane of known orientation,
// per-vertex colours, occlusion of line segments, the colour map, PNG round trip, bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>

#include "export_face.h"
#include "facestation/core/error.h"
#include "facestation/core/image_io.h"
#include "facestation/processing/mesh_render.h"
#include "test_data.h"

using namespace facestation;
using namespace facestation::processing;

namespace {

// A w x h mm square in the plane z = z0, facing +z, as 2 triangles.
Mesh square(double w, double h, double z0 = 0.0) {
    Mesh m;
    m.V.resize(4, 3);
    m.V << -w / 2, -h / 2, z0, w / 2, -h / 2, z0, w / 2, h / 2, z0, -w / 2, h / 2, z0;
    m.F.resize(2, 3);
    m.F << 0, 1, 2, 0, 2, 3;
    return m;
}

std::array<int, 3> pixel(const ColourImage& img, int row, int col) {
    const std::size_t p = (static_cast<std::size_t>(row) * static_cast<std::size_t>(img.width) + static_cast<std::size_t>(col)) * 3;
    return {img.rgb[p], img.rgb[p + 1], img.rgb[p + 2]};
}

bool is_background(const ColourImage& img, int row, int col, const RenderOptions& o) {
    const auto p = pixel(img, row, col);
    return p[0] == o.background[0] && p[1] == o.background[1] && p[2] == o.background[2];
}

double coverage(const ColourImage& img, const RenderOptions& o) {
    int n = 0;
    for (int r = 0; r < img.height; ++r)
        for (int c = 0; c < img.width; ++c) n += !is_background(img, r, c, o);
    return static_cast<double>(n) / (img.width * img.height);
}

}  // namespace

TEST(MeshRender, FramesTheFaceInTheImage) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto face = facestation::testing::make_export_face(model);
    const RenderOptions o;
    const ColourImage img = render_mesh(face.neutral, o);
    ASSERT_EQ(img.width, 640);
    ASSERT_EQ(img.height, 480);
    EXPECT_TRUE(is_background(img, 0, 0, o));
    EXPECT_TRUE(is_background(img, 479, 639, o));
    EXPECT_FALSE(is_background(img, 240, 320, o));  // the nose is at the centre
    const double cov = coverage(img, o);
    EXPECT_GT(cov, 0.2);
    EXPECT_LT(cov, 0.9);
    // A framing box twice as large shows the same face smaller.
    RenderOptions far = o;
    Eigen::AlignedBox3d box;
    for (Eigen::Index i = 0; i < face.neutral.V.rows(); ++i) box.extend(face.neutral.V.row(i).transpose());
    const Eigen::Vector3d c = box.center(), h = box.sizes();
    far.framing = Eigen::AlignedBox3d(c - h, c + h);
    EXPECT_LT(coverage(render_mesh(face.neutral, far), far), 0.5 * cov);
}

TEST(MeshRender, ShadesAFrontalPlaneByLambertAndBlinnPhong) {
    RenderOptions o;
    o.width = 64;
    o.height = 48;
    o.margin = 0.5;
    const Mesh m = square(100, 100);
    const ColourImage img = render_mesh(m, o);
    // Centre pixel: n = +z, view ~ +z, so colour = base (ambient + diffuse n.l) + 255 specular (n.h)^s.
    const Eigen::Vector3d n(0, 0, 1), l = o.light_direction.normalized(), v(0, 0, 1);
    const double spec = 255.0 * o.specular * std::pow(n.dot((l + v).normalized()), o.shininess);
    const auto p = pixel(img, 24, 32);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(p[static_cast<std::size_t>(k)], o.base_colour[static_cast<std::size_t>(k)] * (o.ambient + o.diffuse * n.dot(l)) + spec, 3.0);
    // Tilting the plane away from the light darkens it.
    Mesh tilted = m;
    const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitY()).toRotationMatrix();  // normal turns to +x
    tilted.V = (m.V * R.transpose()).eval();
    const auto q = pixel(render_mesh(tilted, o), 24, 32);
    EXPECT_LT(q[0], p[0] - 20);
}

TEST(MeshRender, UsesPerVertexColours) {
    RenderOptions o;
    o.width = 40;
    o.height = 40;
    Mesh m = square(50, 50);
    m.colours = Colours::Zero(4, 3);
    m.colours.col(1).setConstant(255);  // pure green
    const auto p = pixel(render_mesh(m, o), 20, 20);
    EXPECT_GT(p[1], 120);
    EXPECT_LT(p[0], p[1] / 3 + 10);
    m.colours.resize(3, 3);
    EXPECT_THROW(render_mesh(m, o), Error);
}

TEST(MeshRender, DrawsOnlyVisibleSegments) {
    RenderOptions o;
    o.width = 80;
    o.height = 60;
    const Mesh m = square(100, 100);
    const ColourImage plain = render_mesh(m, o);
    LineSegments in_front;
    in_front.from = Positions(1, 3);
    in_front.from << -20, 0, 1;
    in_front.to = Positions(1, 3);
    in_front.to << 20, 0, 1;
    in_front.colour = {255, 0, 0};
    in_front.width_px = 3;
    const ColourImage drawn = render_mesh(m, o, in_front);
    EXPECT_NE(drawn.rgb, plain.rgb);
    const auto p = pixel(drawn, 30, 40);
    EXPECT_GT(p[0], 200);
    EXPECT_LT(p[1], 80);
    // The same segment behind the plane is hidden.
    LineSegments behind = in_front;
    behind.from.col(2).setConstant(-10);
    behind.to.col(2).setConstant(-10);
    EXPECT_EQ(render_mesh(m, o, behind).rgb, plain.rgb);
}

// An arrowhead is drawn at the `to` end only: red pixels off the shaft's row near the tip, none near
// the tail.
TEST(MeshRender, ArrowheadsMarkTheEndOfEachVector) {
    RenderOptions o;
    o.width = 80;
    o.height = 60;
    const Mesh m = square(100, 100);
    LineSegments shaft;
    shaft.from = Positions(1, 3);
    shaft.from << -20, 0, 1;
    shaft.to = Positions(1, 3);
    shaft.to << 20, 0, 1;
    shaft.colour = {255, 0, 0};
    LineSegments arrow = shaft;
    arrow.head_px = 8.0;
    const ColourImage a = render_mesh(m, o, arrow), b = render_mesh(m, o, shaft);
    const auto red_off_axis = [&](const ColourImage& im, int x0, int x1) {
        int n = 0;
        for (int y = 0; y < im.height; ++y)
            for (int x = x0; x < x1; ++x) {
                const auto p = pixel(im, y, x);
                n += p[0] > 180 && p[1] < 120 && std::abs(y - 30) >= 2;
            }
        return n;
    };
    std::printf("red pixels off the shaft, tip half: arrow %d, plain %d; tail half: arrow %d\n", red_off_axis(a, 40, 80),
                red_off_axis(b, 40, 80), red_off_axis(a, 0, 40));
    EXPECT_GE(red_off_axis(a, 40, 80), 6);
    EXPECT_EQ(red_off_axis(b, 40, 80), 0);
    EXPECT_EQ(red_off_axis(a, 0, 40), 0);
}

TEST(MeshRender, DisplacementVectorsAndHeatMapChangeTheRender) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto face = facestation::testing::make_export_face(model);
    const auto& [name, D] = face.poses[0];  // jawOpen
    RenderOptions o;
    o.width = 160;
    o.height = 120;
    Mesh heat = face.neutral;
    heat.colours = displacement_colours(D);
    const ColourImage plain = render_mesh(face.neutral, o), hot = render_mesh(heat, o);
    EXPECT_NE(plain.rgb, hot.rgb);
    // The chin moves most in jawOpen: redder than the forehead.
    const Eigen::VectorXd mag = D.rowwise().norm();
    Eigen::Index most, least;
    mag.maxCoeff(&most);
    mag.minCoeff(&least);
    EXPECT_GT(heat.colours(most, 0), heat.colours(least, 0));
    EXPECT_GT(heat.colours(least, 2), heat.colours(most, 2));
    LineSegments arrows;
    arrows.from = face.neutral.V;
    arrows.to = face.neutral.V + D;
    EXPECT_NE(render_mesh(face.neutral, o, arrows).rgb, plain.rgb) << name;
}

TEST(MeshRender, ColourMapRunsFromBlueToRedAndClamps) {
    Eigen::VectorXd v(5);
    v << -1.0, 0.0, 0.5, 1.0, 2.0;
    const Colours c = colour_map(v, 0.0, 1.0);
    EXPECT_EQ(c.row(0), c.row(1));  // clamped below
    EXPECT_EQ(c.row(3), c.row(4));  // clamped above
    EXPECT_GT(c(1, 2), c(1, 0));    // low: blue
    EXPECT_GT(c(3, 0), c(3, 2));    // high: red
    EXPECT_NE(c.row(2), c.row(1));
    EXPECT_THROW(colour_map(v, 1.0, 1.0), Error);
}

TEST(MeshRender, PngRoundTrips) {
    RenderOptions o;
    o.width = 33;
    o.height = 21;
    const ColourImage img = render_mesh(square(10, 10), o);
    const auto path = std::filesystem::temp_directory_path() / ("facestation-render-" + std::to_string(std::random_device{}()) + ".png");
    write_png(path, img);
    const ColourImage back = read_png(path);
    std::filesystem::remove(path);
    EXPECT_EQ(back.width, img.width);
    EXPECT_EQ(back.height, img.height);
    EXPECT_EQ(back.rgb, img.rgb);
}

TEST(MeshRender, RejectsBadInput) {
    RenderOptions o;
    EXPECT_THROW(render_mesh(Mesh{}, o), Error);
    Mesh m = square(10, 10);
    m.F(0, 2) = 9;
    EXPECT_THROW(render_mesh(m, o), Error);
    RenderOptions tiny = o;
    tiny.width = 0;
    EXPECT_THROW(render_mesh(square(10, 10), tiny), Error);
    LineSegments bad;
    bad.from = Positions::Zero(2, 3);
    bad.to = Positions::Zero(1, 3);
    EXPECT_THROW(render_mesh(square(10, 10), o, bad), Error);
    try {
        RenderOptions flat = o;
        flat.framing = Eigen::AlignedBox3d(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
        render_mesh(square(10, 10), flat);
        ADD_FAILURE() << "degenerate framing accepted";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
    }
}
