// Shared helpers of the faces tests: a temporary folder per test and a small textured face (a grid
// of triangles in the xy plane with uv across it) that needs no face model.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <random>
#include <string>

#include "facestation/core/error.h"
#include "facestation/faces/face.h"

namespace facestation::faces::testing {

#define EXPECT_FACES_ERROR(statement, expected_code, fragment)                                                  \
    do {                                                                                                        \
        try {                                                                                                   \
            statement;                                                                                          \
            ADD_FAILURE() << #statement " did not throw";                                                       \
        } catch (const ::facestation::Error& e) {                                                               \
            EXPECT_EQ(::facestation::error_code_name(e.code()), ::facestation::error_code_name(expected_code)) \
                << e.what();                                                                                    \
            EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();                     \
        }                                                                                                       \
    } while (0)

class TempDir {
public:
    TempDir() {
        std::random_device rd;
        path_ = std::filesystem::temp_directory_path() / ("facestation-faces-test-" + std::to_string(::getpid()) + "-" + std::to_string(rd()));
        std::filesystem::create_directories(path_);
    }
    ~TempDir() {
        std::error_code ec;
        std::filesystem::remove_all(path_, ec);
    }
    const std::filesystem::path& path() const { return path_; }
    std::filesystem::path operator/(const std::string& s) const { return path_ / s; }

private:
    std::filesystem::path path_;
};

// An n x n vertex grid, 100 mm square, facing +z (the renderer's camera looks down -z), uv over [0,1]^2.
inline Mesh grid_mesh(int n = 12) {
    Mesh m;
    m.V.resize(n * n, 3);
    m.uv.resize(n * n, 2);
    for (int r = 0; r < n; ++r)
        for (int c = 0; c < n; ++c) {
            const int i = r * n + c;
            m.V.row(i) << -50.0 + 100.0 * c / (n - 1), -50.0 + 100.0 * r / (n - 1), 0.0;
            m.uv.row(i) << static_cast<double>(c) / (n - 1), static_cast<double>(r) / (n - 1);
        }
    m.F.resize(2 * (n - 1) * (n - 1), 3);
    int f = 0;
    for (int r = 0; r + 1 < n; ++r)
        for (int c = 0; c + 1 < n; ++c) {
            const int a = r * n + c, b = a + 1, d = a + n, e = d + 1;
            m.F.row(f++) << a, b, e;
            m.F.row(f++) << a, e, d;
        }
    return m;
}

// A colour image whose left half is red and right half blue.
inline ColourImage two_colour_image(int w = 64, int h = 48) {
    ColourImage img;
    img.width = w;
    img.height = h;
    img.rgb.resize(static_cast<std::size_t>(w * h * 3));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const std::size_t p = static_cast<std::size_t>((y * w + x) * 3);
            img.rgb[p] = x < w / 2 ? 220 : 20;
            img.rgb[p + 1] = 20;
            img.rgb[p + 2] = x < w / 2 ? 20 : 220;
        }
    return img;
}

// The grid with two poses: "joy" lifts every vertex 5 mm along z, "surprise" moves them 3 mm along y.
inline Face grid_face() {
    Face f;
    f.subject.pseudonym = "S-GRID";
    f.mesh = grid_mesh();
    f.basis.neutral = f.mesh.V;
    Positions joy = Positions::Zero(f.mesh.V.rows(), 3), surprise = Positions::Zero(f.mesh.V.rows(), 3);
    joy.col(2).setConstant(5.0);
    surprise.col(1).setConstant(3.0);
    f.basis.names = {"joy", "surprise"};
    f.basis.displacements = {joy, surprise};
    f.texture = two_colour_image();
    return f;
}

}  // namespace facestation::faces::testing
