// Eyes and an inner mouth fitted to a corresponded face from the face model's generic parts (face_parts.h).
#include "facestation/faces/face_parts.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <list>
#include <mutex>
#include <numeric>
#include <optional>
#include <utility>

#include "facestation/core/error.h"
#include "facestation/faces/face_export.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/correspondence.h"

namespace facestation::faces {

namespace {

using processing::FaceModel;
using processing::IndexRange;
using processing::Rgb;

// The model's parts (its README's ranges; end one past the last).
constexpr IndexRange kSocketVertices{11248, 13294}, kSocketPolygons{11144, 13226};
constexpr IndexRange kGumsPolygons{14034, 17006};  // gums and tongue
constexpr IndexRange kTeethPolygons{17006, 21496};
// Eyeballs: each 770 sclera vertices, then 800 iris vertices.
constexpr IndexRange kEyeballVertices[2] = {{21451, 23021}, {23021, 24591}};
constexpr IndexRange kEyeballPolygons[2] = {{21496, 23094}, {23094, 24692}};
constexpr int kScleraCount = 770;

// Base-face landmark -> Multi-PIE point the model's landmark vertices mark (the same pairs as the 2D
// detector's table): eyes, brows, nose, inner and outer lips, chin.
constexpr std::pair<const char*, int> kFitLandmarks[] = {
    {"eye_outer_corner_r", 36}, {"eye_upper_lid_r", 37},   {"eye_inner_corner_r", 39},  {"eye_lower_lid_r", 41},
    {"eye_inner_corner_l", 42}, {"eye_upper_lid_l", 44},   {"eye_outer_corner_l", 45},  {"eye_lower_lid_l", 46},
    {"brow_outer_r", 17},       {"brow_middle_r", 19},     {"brow_inner_r", 21},        {"brow_inner_l", 22},
    {"brow_middle_l", 24},      {"brow_outer_l", 26},      {"nose_bridge", 27},         {"nose_tip", 30},
    {"nose_ala_r", 31},         {"subnasale", 33},         {"nose_ala_l", 35},          {"lip_inner_corner_r", 60},
    {"lip_inner_upper_r", 61},  {"lip_inner_upper_mid", 62}, {"lip_inner_upper_l", 63}, {"lip_inner_corner_l", 64},
    {"lip_inner_lower_l", 65},  {"lip_inner_lower_mid", 66}, {"lip_inner_lower_r", 67}, {"lip_outer_upper_r", 49},
    {"lip_outer_upper_l", 53},  {"lip_outer_lower_l", 55},  {"lip_outer_lower_r", 59},  {"lip_outer_lower_mid", 57},
    {"chin", 8}};
// What expressions barely move: the head's motion at a pose is measured on these.
// (The forehead rises with the brows in surprise, so it is not among them.)
constexpr const char* kStableLandmarks[] = {"temple_l",   "temple_r",           "nose_bridge",        "nose_tip",
                                            "subnasale",  "nose_ala_l",         "nose_ala_r",         "eye_inner_corner_r",
                                            "eye_inner_corner_l", "eye_outer_corner_r", "eye_outer_corner_l"};
constexpr const char* kEyeCorners[2][2] = {{"eye_outer_corner_r", "eye_inner_corner_r"}, {"eye_inner_corner_l", "eye_outer_corner_l"}};
constexpr int kEyeCornerMp[2][2] = {{36, 39}, {42, 45}};
constexpr const char* kEyeOpening[2][4] = {{"eye_outer_corner_r", "eye_upper_lid_r", "eye_inner_corner_r", "eye_lower_lid_r"},
                                           {"eye_inner_corner_l", "eye_upper_lid_l", "eye_outer_corner_l", "eye_lower_lid_l"}};
constexpr int kInnerLipMp[8] = {60, 61, 62, 63, 64, 65, 66, 67};
constexpr const char* kInnerLip[8] = {"lip_inner_corner_r", "lip_inner_upper_r", "lip_inner_upper_mid", "lip_inner_upper_l",
                                      "lip_inner_corner_l", "lip_inner_lower_l", "lip_inner_lower_mid", "lip_inner_lower_r"};

// Eyeballs sit this far behind the surface spanning the eye opening at their frontmost point.
constexpr double kEyeClearanceMm = 0.3;
// Within the iris, the pupil (the sim's radius), and the cornea's cap of the sclera ball, which would hide
// the iris (a scanner and a camera see through it).
constexpr double kPupilRadiusMm = 2.0, kCorneaRadiusMm = 6.0;
// The socket's blend from the head (above the bite) to the jaw (below), over this height.
constexpr double kSocketBlendMm = 6.0;

constexpr Rgb kDefaultSclera{232, 226, 216}, kDefaultIris{78, 56, 40}, kPupil{12, 10, 10};
constexpr Rgb kCavity{52, 16, 18}, kGums{150, 70, 72}, kTeeth{232, 224, 204};

int landmark(const char* name) {
    const auto i = processing::base_face().index_of(name);
    if (!i) throw_error(ErrorCode::kInternal, std::string("face parts: no base landmark ") + name);
    return *i;
}

Eigen::Vector3d row(const Positions& P, int i) { return P.row(i).transpose(); }

Positions transformed(const Eigen::Affine3d& T, const Positions& P) {
    Positions out(P.rows(), 3);
    for (Eigen::Index i = 0; i < P.rows(); ++i) out.row(i) = (T * row(P, static_cast<int>(i))).transpose();
    return out;
}

// Similarity (rotation, uniform scale, translation) mapping src rows onto dst rows, least squares.
Eigen::Affine3d similarity(const Positions& src, const Positions& dst) {
    const Eigen::Matrix3Xd a = src.transpose(), b = dst.transpose();
    return Eigen::Affine3d(Eigen::umeyama(a, b, true));
}

// The vertices the triangles use, re-indexed: V (of the used ids, in id order) and the triangles over them.
struct Compact {
    Positions V;
    std::vector<Triangles> F;
    std::vector<int> source;  // model vertex of each V row
};
Compact compact(const Positions& model_V, const std::vector<Triangles>& model_F) {
    std::vector<int> map(static_cast<std::size_t>(model_V.rows()), -1);
    Compact out;
    for (const auto& F : model_F)
        for (Eigen::Index i = 0; i < F.size(); ++i) map[static_cast<std::size_t>(F.data()[i])] = 0;
    for (std::size_t v = 0; v < map.size(); ++v)
        if (map[v] == 0) {
            map[v] = static_cast<int>(out.source.size());
            out.source.push_back(static_cast<int>(v));
        }
    out.V.resize(static_cast<Eigen::Index>(out.source.size()), 3);
    for (std::size_t i = 0; i < out.source.size(); ++i) out.V.row(static_cast<Eigen::Index>(i)) = model_V.row(out.source[i]);
    for (const auto& F : model_F) {
        Triangles G(F.rows(), 3);
        for (Eigen::Index i = 0; i < F.size(); ++i) G.data()[i] = map[static_cast<std::size_t>(F.data()[i])];
        out.F.push_back(std::move(G));
    }
    return out;
}

// Triangles of `polygons` with model-wide vertex ids.
std::vector<int> triangle_rows(const FaceModel& model, IndexRange polygons) {
    std::vector<int> rows;
    for (Eigen::Index f = 0; f < model.triangles.rows(); ++f) {
        const int p = model.triangle_polygon[static_cast<std::size_t>(f)];
        if (p >= polygons.begin && p < polygons.end) rows.push_back(static_cast<int>(f));
    }
    return rows;
}
Triangles rows_of(const FaceModel& model, const std::vector<int>& rows) {
    Triangles F(static_cast<Eigen::Index>(rows.size()), 3);
    for (std::size_t i = 0; i < rows.size(); ++i) F.row(static_cast<Eigen::Index>(i)) = model.triangles.row(rows[i]);
    return F;
}

// Connected components of the triangles (by shared vertices): a component id per vertex of V (-1 unused).
std::vector<int> components(Eigen::Index vertex_count, const Triangles& F) {
    std::vector<int> parent(static_cast<std::size_t>(vertex_count));
    std::iota(parent.begin(), parent.end(), 0);
    auto find = [&](int x) {
        while (parent[static_cast<std::size_t>(x)] != x) {
            auto& p = parent[static_cast<std::size_t>(x)];
            p = parent[static_cast<std::size_t>(p)];  // path halving
            x = p;
        }
        return x;
    };
    for (Eigen::Index f = 0; f < F.rows(); ++f)
        for (int k = 1; k < 3; ++k) parent[static_cast<std::size_t>(find(F(f, k)))] = find(F(f, 0));
    std::vector<int> out(static_cast<std::size_t>(vertex_count));
    for (Eigen::Index v = 0; v < vertex_count; ++v) out[static_cast<std::size_t>(v)] = find(static_cast<int>(v));
    return out;
}

// Jaw weight per vertex of a part made of separate pieces (teeth, gums and tongue): a component whose
// centre lies below the bite (model frame, +y up) moves with the jaw.
Eigen::VectorXd jaw_by_component(const Positions& model_V, const Triangles& F, double bite_y) {
    const auto comp = components(model_V.rows(), F);
    std::vector<double> sum_y(comp.size(), 0.0);
    std::vector<int> count(comp.size(), 0);
    for (std::size_t v = 0; v < comp.size(); ++v) {
        sum_y[static_cast<std::size_t>(comp[v])] += model_V(static_cast<Eigen::Index>(v), 1);
        ++count[static_cast<std::size_t>(comp[v])];
    }
    Eigen::VectorXd w(model_V.rows());
    for (std::size_t v = 0; v < comp.size(); ++v) {
        const auto c = static_cast<std::size_t>(comp[v]);
        w(static_cast<Eigen::Index>(v)) = sum_y[c] / count[c] < bite_y ? 1.0 : 0.0;
    }
    return w;
}

double luminance(const Rgb& c) { return 0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2]; }

// Per-channel median of colours (empty: nullopt).
std::optional<Rgb> median_colour(std::vector<Rgb> cs) {
    if (cs.empty()) return std::nullopt;
    Rgb out{};
    for (int k = 0; k < 3; ++k) {
        std::nth_element(cs.begin(), cs.begin() + static_cast<std::ptrdiff_t>(cs.size() / 2), cs.end(),
                         [k](const Rgb& a, const Rgb& b) { return a[static_cast<std::size_t>(k)] < b[static_cast<std::size_t>(k)]; });
        out[static_cast<std::size_t>(k)] = cs[cs.size() / 2][static_cast<std::size_t>(k)];
    }
    return out;
}

// The corresponded mesh's triangles that subdivide base triangle `base` (1-to-4 per level keeps children
// contiguous: child k of triangle f is 4 f + k).
std::pair<Eigen::Index, Eigen::Index> children(int base, Eigen::Index face_triangles) {
    const Eigen::Index per = face_triangles / processing::BaseFace::kTriangleCount;
    return {base * per, (base + 1) * per};
}

// Base triangles spanning eye `eye`'s opening: those whose three corners are among its corners and lids.
std::vector<int> opening_triangles(int eye) {
    std::array<int, 4> ids{};
    for (int k = 0; k < 4; ++k) ids[static_cast<std::size_t>(k)] = landmark(kEyeOpening[eye][k]);
    const auto& bf = processing::base_face();
    std::vector<int> out;
    for (Eigen::Index t = 0; t < bf.triangles.rows(); ++t) {
        bool all = true;
        for (int k = 0; k < 3; ++k) all = all && std::find(ids.begin(), ids.end(), bf.triangles(t, k)) != ids.end();
        if (all) out.push_back(static_cast<int>(t));
    }
    return out;
}

struct EyeFit {
    Positions V;                 // compacted eyeball, face frame
    std::vector<Triangles> F;    // sclera, iris, pupil
};

// Pushes the eyeball along -forward until its frontmost point over the opening's triangles lies
// kEyeClearanceMm behind them (or brings it forward to there: a gap would show the empty socket).
void seat_behind(Positions& eye, const Positions& faceV, const Triangles& opening, const Eigen::Vector3d& forward) {
    const Eigen::Vector3d a = forward.unitOrthogonal(), b = forward.cross(a);
    auto plane = [&](const Eigen::Vector3d& p) { return Eigen::Vector2d(p.dot(a), p.dot(b)); };
    double worst = -std::numeric_limits<double>::infinity();
    for (Eigen::Index f = 0; f < opening.rows(); ++f) {
        const Eigen::Vector3d p0 = row(faceV, opening(f, 0)), p1 = row(faceV, opening(f, 1)), p2 = row(faceV, opening(f, 2));
        const Eigen::Vector2d q0 = plane(p0), q1 = plane(p1), q2 = plane(p2);
        const double det = (q1 - q0).x() * (q2 - q0).y() - (q1 - q0).y() * (q2 - q0).x();
        if (std::abs(det) < 1e-12) continue;
        for (Eigen::Index i = 0; i < eye.rows(); ++i) {
            const Eigen::Vector3d p = row(eye, static_cast<int>(i));
            const Eigen::Vector2d q = plane(p) - q0;
            const double u = (q.x() * (q2 - q0).y() - q.y() * (q2 - q0).x()) / det;
            const double v = ((q1 - q0).x() * q.y() - (q1 - q0).y() * q.x()) / det;
            if (u < 0 || v < 0 || u + v > 1) continue;
            const double surface = ((1 - u - v) * p0 + u * p1 + v * p2).dot(forward);
            worst = std::max(worst, p.dot(forward) - surface);
        }
    }
    if (!std::isfinite(worst)) return;  // the opening has collapsed: leave the eyeball where the fit put it
    const Eigen::RowVector3d shift = -(worst + kEyeClearanceMm) * forward.transpose();
    eye.rowwise() += shift;
}

}  // namespace

bool has_part_topology(const Face& face) {
    const auto& full = processing::kTableOne[4];
    return face.mesh.V.rows() == full.vertices && face.mesh.F.rows() == full.triangles;
}

FaceParts fit_face_parts(const Face& face, const FaceModel& model) {
    if (!has_part_topology(face))
        throw_error(ErrorCode::kInvalidArgument, "eyes and mouth fit a corresponded face (9,648 vertices), not one of " +
                                                     std::to_string(face.mesh.V.rows()));
    const Positions& N = face.mesh.V;
    const Positions& M = model.neutral;
    auto mp = [&](int k) { return model.multipie68[static_cast<std::size_t>(k)]; };

    constexpr auto kFitCount = static_cast<Eigen::Index>(std::size(kFitLandmarks));
    Positions src(kFitCount, 3), dst(kFitCount, 3);
    for (Eigen::Index i = 0; i < kFitCount; ++i) {
        src.row(i) = M.row(mp(kFitLandmarks[i].second));
        dst.row(i) = N.row(landmark(kFitLandmarks[i].first));
    }
    const Eigen::Affine3d T = similarity(src, dst);
    const Eigen::Vector3d forward = (T.linear() * Eigen::Vector3d::UnitZ()).normalized();

    FaceParts out;
    out.neutral = N;
    const Colours face_colours = texture_colours(face);

    // --- eyes
    std::vector<Rgb> iris_samples, sclera_samples;  // both eyes
    std::vector<char> opening_triangle(static_cast<std::size_t>(N.rows() ? face.mesh.F.rows() : 0), 0);
    for (int eye = 0; eye < 2; ++eye) {
        // The eyeball is chosen by where the fit puts it: the model's left/right naming is not the face's.
        const Eigen::Vector3d corners_face = 0.5 * (row(N, landmark(kEyeCorners[eye][0])) + row(N, landmark(kEyeCorners[eye][1])));
        const Eigen::Vector3d corners_model = 0.5 * (row(M, mp(kEyeCornerMp[eye][0])) + row(M, mp(kEyeCornerMp[eye][1])));
        int ball = 0;
        double best = std::numeric_limits<double>::infinity();
        for (int k = 0; k < 2; ++k) {
            const Eigen::Vector3d c = M.middleRows(kEyeballVertices[k].begin, kEyeballVertices[k].size()).colwise().mean().transpose();
            const double d = (c - corners_model).norm();
            if (d < best) best = d, ball = k;
        }
        const IndexRange vr = kEyeballVertices[ball];
        const int iris_begin = vr.begin + kScleraCount;
        const Eigen::Vector3d iris_centre = M.middleRows(iris_begin, vr.end - iris_begin).colwise().mean().transpose();
        // The iris's visible radius is the cornea's (the iris mesh also wraps back into the eyeball).
        const double iris_radius = kCorneaRadiusMm;
        std::vector<int> sclera, iris, pupil;
        for (const int f : triangle_rows(model, kEyeballPolygons[ball])) {
            const Eigen::Vector3d c = (row(M, model.triangles(f, 0)) + row(M, model.triangles(f, 1)) + row(M, model.triangles(f, 2))) / 3.0;
            const double r = (c - iris_centre).head<2>().norm();
            if (model.triangles(f, 0) < iris_begin) {
                if (!(r < kCorneaRadiusMm && c.z() > iris_centre.z())) sclera.push_back(f);  // the model's eyes look along +z
            } else {
                (r < kPupilRadiusMm ? pupil : iris).push_back(f);
            }
        }
        Compact c = compact(M, {rows_of(model, sclera), rows_of(model, iris), rows_of(model, pupil)});
        c.V = transformed(T, c.V);
        c.V.rowwise() += (corners_face - T * corners_model).transpose();

        // The face's triangles spanning this eye's opening: the surface the eyeball seats behind, and
        // where its colours are read.
        std::vector<int> opening;
        for (const int base : opening_triangles(eye)) {
            const auto [b, e] = children(base, face.mesh.F.rows());
            for (Eigen::Index f = b; f < e; ++f) opening.push_back(static_cast<int>(f)), opening_triangle[static_cast<std::size_t>(f)] = 1;
        }
        Triangles& opening_F = out.openings[eye];
        opening_F.resize(static_cast<Eigen::Index>(opening.size()), 3);
        for (std::size_t i = 0; i < opening.size(); ++i) opening_F.row(static_cast<Eigen::Index>(i)) = face.mesh.F.row(opening[i]);
        seat_behind(c.V, N, opening_F, forward);

        // Colours from the face's own image across the opening: iris between the pupil and the rim,
        // sclera outside it; plain ones when the image gives no darker iris than sclera (dropout, glare).
        const double scale = T.linear().col(0).norm();
        const Eigen::Vector3d centre = T * iris_centre + (corners_face - T * corners_model);
        if (face_colours.rows() == N.rows()) {
            std::vector<char> seen(static_cast<std::size_t>(N.rows()), 0);
            for (Eigen::Index f = 0; f < opening_F.rows(); ++f)
                for (int k = 0; k < 3; ++k) {
                    const int v = opening_F(f, k);
                    if (seen[static_cast<std::size_t>(v)]++) continue;
                    const Eigen::Vector3d d = row(N, v) - centre;
                    const double r = (d - d.dot(forward) * forward).norm() / (scale * iris_radius);
                    const Rgb col{face_colours(v, 0), face_colours(v, 1), face_colours(v, 2)};
                    if (r > 0.45 && r < 0.85) iris_samples.push_back(col);
                    else if (r > 1.3) sclera_samples.push_back(col);
                }
        }
        const std::string side = eye == 0 ? "_r" : "_l";
        FacePart part;
        part.name = "eye" + side;
        part.V = std::move(c.V);
        part.jaw = Eigen::VectorXd::Zero(part.V.rows());
        part.pieces.push_back({"sclera" + side, std::move(c.F[0]), kDefaultSclera});
        part.pieces.push_back({"iris" + side, std::move(c.F[1]), kDefaultIris});
        if (c.F[2].rows() > 0) part.pieces.push_back({"pupil" + side, std::move(c.F[2]), kPupil});
        out.parts.push_back(std::move(part));
    }

    // Both eyes get the same colours: the image's where it gives a clearly darker iris and a light, nearly
    // grey sclera (few texels, the lids' skin or dropout at the opening give neither), else plain ones.
    const auto si = median_colour(iris_samples), ss = median_colour(sclera_samples);
    const bool sclera_ok = ss && luminance(*ss) > 150.0 &&
                           *std::max_element(ss->begin(), ss->end()) - *std::min_element(ss->begin(), ss->end()) < 40;
    const Rgb sclera_colour = sclera_ok ? *ss : kDefaultSclera;
    const Rgb iris_colour = si && iris_samples.size() >= 8 && luminance(*si) < 0.6 * luminance(sclera_colour) ? *si : kDefaultIris;
    for (int eye = 0; eye < 2; ++eye) {
        out.parts[static_cast<std::size_t>(eye)].pieces[0].colour = sclera_colour;
        out.parts[static_cast<std::size_t>(eye)].pieces[1].colour = iris_colour;
    }

    // --- mouth: socket, gums and tongue; teeth. Placed by the inner lips' centre.
    Eigen::Vector3d lips_model = Eigen::Vector3d::Zero(), lips_face = Eigen::Vector3d::Zero();
    for (int k = 0; k < 8; ++k) lips_model += row(M, mp(kInnerLipMp[k])), lips_face += row(N, landmark(kInnerLip[k]));
    lips_model /= 8.0;
    lips_face /= 8.0;
    const Eigen::Vector3d mouth_offset = lips_face - T * lips_model;
    // The bite: the lips' line in the model's neutral (closed mouth), +y up.
    const double bite_y = 0.5 * (M(mp(60), 1) + M(mp(64), 1));
    auto place = [&](Compact& c) {
        c.V = transformed(T, c.V);
        c.V.rowwise() += mouth_offset.transpose();
    };
    {
        Compact c = compact(M, {rows_of(model, triangle_rows(model, kSocketPolygons)), rows_of(model, triangle_rows(model, kGumsPolygons))});
        FacePart part;
        part.name = "mouth";
        part.jaw.resize(static_cast<Eigen::Index>(c.source.size()));
        // Socket: blended across the bite; gums and tongue: by piece.
        Triangles gums_F = c.F[1];
        const Eigen::VectorXd by_piece = [&] {
            Positions model_V(c.V.rows(), 3);
            for (Eigen::Index i = 0; i < c.V.rows(); ++i) model_V.row(i) = M.row(c.source[static_cast<std::size_t>(i)]);
            return jaw_by_component(model_V, gums_F, bite_y);
        }();
        for (Eigen::Index i = 0; i < c.V.rows(); ++i) {
            const int src_v = c.source[static_cast<std::size_t>(i)];
            if (src_v >= kSocketVertices.begin && src_v < kSocketVertices.end) {
                const double t = std::clamp((bite_y + 0.5 * kSocketBlendMm - M(src_v, 1)) / kSocketBlendMm, 0.0, 1.0);
                part.jaw(i) = t * t * (3 - 2 * t);
            } else {
                part.jaw(i) = by_piece(i);
            }
        }
        place(c);
        part.V = std::move(c.V);
        part.pieces.push_back({"mouth_cavity", std::move(c.F[0]), kCavity});
        part.pieces.push_back({"gums", std::move(gums_F), kGums});
        out.parts.push_back(std::move(part));
    }
    {
        Compact c = compact(M, {rows_of(model, triangle_rows(model, kTeethPolygons))});
        Positions model_V(c.V.rows(), 3);
        for (Eigen::Index i = 0; i < c.V.rows(); ++i) model_V.row(i) = M.row(c.source[static_cast<std::size_t>(i)]);
        FacePart part;
        part.name = "teeth";
        part.jaw = jaw_by_component(model_V, c.F[0], bite_y);
        place(c);
        part.V = std::move(c.V);
        part.pieces.push_back({"teeth", std::move(c.F[0]), kTeeth});
        out.parts.push_back(std::move(part));
    }

    // The face without its eye openings.
    Eigen::Index kept = 0;
    out.face_triangles.resize(face.mesh.F.rows(), 3);
    for (Eigen::Index f = 0; f < face.mesh.F.rows(); ++f)
        if (!opening_triangle[static_cast<std::size_t>(f)]) out.face_triangles.row(kept++) = face.mesh.F.row(f);
    out.face_triangles.conservativeResize(kept, 3);
    return out;
}

std::vector<Positions> part_positions(const FaceParts& parts, const Positions& V) {
    const Positions& N = parts.neutral;
    assert(V.rows() == N.rows());
    constexpr auto kStable = static_cast<Eigen::Index>(std::size(kStableLandmarks));
    Positions a(kStable, 3), b(kStable, 3);
    for (Eigen::Index i = 0; i < kStable; ++i) {
        const int l = landmark(kStableLandmarks[i]);
        a.row(i) = N.row(l);
        b.row(i) = V.row(l);
    }
    const Eigen::Affine3d H = similarity(a, b);
    const int chin = landmark("chin");
    const Eigen::Vector3d jaw = row(V, chin) - H * row(N, chin);
    std::vector<Positions> out;
    for (std::size_t p = 0; p < parts.parts.size(); ++p) {
        const FacePart& part = parts.parts[p];
        Positions P = transformed(H, part.V);
        if (p < 2) {
            // An eye follows its own corners (a caricature or a transfer may move them against the head).
            const int eye = part.name == "eye_r" ? 0 : 1;
            const int c0 = landmark(kEyeCorners[eye][0]), c1 = landmark(kEyeCorners[eye][1]);
            const Eigen::Vector3d shift = 0.5 * (row(V, c0) + row(V, c1)) - H * (0.5 * (row(N, c0) + row(N, c1)));
            P.rowwise() += shift.transpose();
        } else {
            for (Eigen::Index i = 0; i < P.rows(); ++i) P.row(i) += part.jaw(i) * jaw.transpose();
        }
        out.push_back(std::move(P));
    }
    return out;
}

std::array<double, 2> eye_openness(const FaceParts& parts, const Positions& V) {
    std::array<double, 2> out{};
    for (int eye = 0; eye < 2; ++eye) {
        const int up = landmark(kEyeOpening[eye][1]), down = landmark(kEyeOpening[eye][3]);
        const double rest = (parts.neutral.row(up) - parts.neutral.row(down)).norm();
        out[static_cast<std::size_t>(eye)] = rest > 0 ? (V.row(up) - V.row(down)).norm() / rest : 1.0;
    }
    return out;
}

Mesh mesh_with_parts(const FaceParts& parts, const Positions& V, const Colours& face_colours, Rgb base) {
    const auto positions = part_positions(parts, V);
    const auto open = eye_openness(parts, V);
    Triangles skin = parts.face_triangles;
    for (int eye = 0; eye < 2; ++eye)
        if (open[static_cast<std::size_t>(eye)] < kClosedEyeOpenness) {
            Triangles more(skin.rows() + parts.openings[eye].rows(), 3);
            more.topRows(skin.rows()) = skin;
            more.bottomRows(parts.openings[eye].rows()) = parts.openings[eye];
            skin = std::move(more);
        }
    Eigen::Index nv = V.rows(), nf = skin.rows();
    for (std::size_t p = 0; p < parts.parts.size(); ++p) {
        nv += positions[p].rows();
        for (const auto& piece : parts.parts[p].pieces) nf += piece.F.rows();
    }
    Mesh m;
    m.V.resize(nv, 3);
    m.F.resize(nf, 3);
    m.colours.resize(nv, 3);
    m.V.topRows(V.rows()) = V;
    m.F.topRows(skin.rows()) = skin;
    if (face_colours.rows() == V.rows()) m.colours.topRows(V.rows()) = face_colours;
    else
        for (Eigen::Index i = 0; i < V.rows(); ++i) m.colours.row(i) << base[0], base[1], base[2];
    Eigen::Index v0 = V.rows(), f0 = skin.rows();
    for (std::size_t p = 0; p < parts.parts.size(); ++p) {
        const Positions& P = positions[p];
        m.V.middleRows(v0, P.rows()) = P;
        for (const auto& piece : parts.parts[p].pieces) {
            m.F.middleRows(f0, piece.F.rows()) = (piece.F.array() + static_cast<int>(v0)).matrix();
            for (Eigen::Index f = 0; f < piece.F.rows(); ++f)
                for (int k = 0; k < 3; ++k) m.colours.row(v0 + piece.F(f, k)) << piece.colour[0], piece.colour[1], piece.colour[2];
            f0 += piece.F.rows();
        }
        v0 += P.rows();
    }
    return m;
}

std::shared_ptr<const FaceParts> face_parts(const Face& face) {
    if (!face.eyes_and_mouth || !has_part_topology(face)) return nullptr;
    // Keyed by the neutral's bytes and a sample of the texture's (the colours come from it).
    std::uint64_t key = 1469598103934665603ull;
    auto mix = [&](const void* data, std::size_t bytes, std::size_t stride) {
        const auto* p = static_cast<const unsigned char*>(data);
        for (std::size_t i = 0; i < bytes; i += stride) key = (key ^ p[i]) * 1099511628211ull;
    };
    mix(face.mesh.V.data(), static_cast<std::size_t>(face.mesh.V.size()) * sizeof(double), 1);
    if (face.texture) {
        const int wh[2] = {face.texture->width, face.texture->height};
        mix(wh, sizeof wh, 1);
        mix(face.texture->rgb.data(), face.texture->rgb.size(), 61);
    }
    if (face.mesh.uv.rows() > 0) mix(face.mesh.uv.data(), static_cast<std::size_t>(face.mesh.uv.size()) * sizeof(double), 7);
    static std::mutex mutex;
    static std::list<std::pair<std::uint64_t, std::shared_ptr<const FaceParts>>> recent;  // most recent first
    {
        std::lock_guard lock(mutex);
        for (auto it = recent.begin(); it != recent.end(); ++it)
            if (it->first == key) {
                recent.splice(recent.begin(), recent, it);
                return recent.front().second;
            }
    }
    const processing::FaceModel* model = nullptr;
    try {
        model = &processing::default_face_model();
    } catch (const Error& e) {
        throw_error(e.code(), std::string("the eyes and inner mouth come from the face model (--bare leaves them out): ") + e.what());
    }
    auto fitted = std::make_shared<const FaceParts>(fit_face_parts(face, *model));
    std::lock_guard lock(mutex);
    recent.emplace_front(key, fitted);
    if (recent.size() > 16) recent.pop_back();
    return fitted;
}

}  // namespace facestation::faces
