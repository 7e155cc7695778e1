// Landmark weights, regions and the stable mask of the corresponded mesh (see face_regions.h).
#include "facestation/processing/face_regions.h"

#include <algorithm>
#include <array>
#include <mutex>
#include <numeric>

#include "facestation/core/error.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/subdivision.h"
#include "expression_motion_data.h"

namespace facestation::processing {

std::string_view face_region_name(FaceRegion region) {
    switch (region) {
        case FaceRegion::kForehead: return "forehead";
        case FaceRegion::kBrows: return "brows";
        case FaceRegion::kEyes: return "eyes";
        case FaceRegion::kNose: return "nose";
        case FaceRegion::kCheeks: return "cheeks";
        case FaceRegion::kMouth: return "mouth";
        case FaceRegion::kChinJaw: return "chin_jaw";
    }
    return "unknown";
}

FaceRegion landmark_region(int landmark) {
    const std::string& n = base_face().landmarks.at(static_cast<std::size_t>(landmark)).name;
    auto starts = [&n](const char* prefix) { return n.rfind(prefix, 0) == 0; };
    if (starts("forehead") || starts("temple")) return FaceRegion::kForehead;
    if (starts("brow")) return FaceRegion::kBrows;
    if (starts("eye")) return FaceRegion::kEyes;
    if (starts("nose") || starts("subnasale")) return FaceRegion::kNose;
    if (starts("cheek")) return FaceRegion::kCheeks;
    if (starts("lip")) return FaceRegion::kMouth;
    return FaceRegion::kChinJaw;
}

namespace {

struct RegionTables {
    std::array<Eigen::SparseMatrix<double, Eigen::RowMajor>, 5> weights;
    std::array<std::vector<FaceRegion>, 5> regions;
    std::array<Triangles, 5> triangles;
};

const RegionTables& tables() {
    static const RegionTables t = [] {
        RegionTables out;
        Triangles F = base_face().triangles;
        Eigen::SparseMatrix<double, Eigen::RowMajor> W(BaseFace::kLandmarkCount, BaseFace::kLandmarkCount);
        W.setIdentity();
        for (int level = 0; level <= 4; ++level) {
            if (level > 0) {
                // Parametric positions follow the linear rule whatever scheme moved the geometry.
                const auto s = subdivision_stencil(F, W.rows(), SubdivisionScheme::kLinear);
                W = (s.S * W).pruned();
                F = s.F;
            }
            out.weights[static_cast<std::size_t>(level)] = W;
            out.triangles[static_cast<std::size_t>(level)] = F;
            auto& regions = out.regions[static_cast<std::size_t>(level)];
            regions.resize(static_cast<std::size_t>(W.rows()));
            for (Eigen::Index v = 0; v < W.rows(); ++v) {
                // Heaviest landmark; ties (edge midpoints) go to the lower landmark id, deterministically.
                int best = -1;
                double best_w = -1.0;
                for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(W, v); it; ++it)
                    if (it.value() > best_w + 1e-12 || (std::abs(it.value() - best_w) <= 1e-12 && it.col() < best)) {
                        best = static_cast<int>(it.col());
                        best_w = it.value();
                    }
                regions[static_cast<std::size_t>(v)] = landmark_region(best);
            }
        }
        return out;
    }();
    return t;
}

void check_level(int level) {
    if (level < 0 || level > 4) throw_error(ErrorCode::kInvalidArgument, "face regions: level must be 0-4, not " + std::to_string(level));
}

}  // namespace

const Eigen::SparseMatrix<double, Eigen::RowMajor>& landmark_weights(int level) {
    check_level(level);
    return tables().weights[static_cast<std::size_t>(level)];
}

const Triangles& corresponded_triangles(int level) {
    check_level(level);
    return tables().triangles[static_cast<std::size_t>(level)];
}

const std::vector<FaceRegion>& vertex_regions(int level) {
    check_level(level);
    return tables().regions[static_cast<std::size_t>(level)];
}

std::vector<int> stable_vertices(double threshold, int level) {
    const auto& W = landmark_weights(level);
    const auto& face = base_face();
    std::vector<char> stable_landmark(BaseFace::kLandmarkCount, 0);
    for (int i = 0; i < BaseFace::kLandmarkCount; ++i)
        stable_landmark[static_cast<std::size_t>(i)] =
            landmark_region(i) == FaceRegion::kForehead || face.landmarks[static_cast<std::size_t>(i)].name == "nose_bridge";
    std::vector<int> out;
    for (Eigen::Index v = 0; v < W.rows(); ++v) {
        double w = 0.0;
        for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(W, v); it; ++it)
            if (stable_landmark[static_cast<std::size_t>(it.col())]) w += it.value();
        if (w >= threshold) out.push_back(static_cast<int>(v));
    }
    return out;
}

namespace {

// The table's column of a pose: 0 pools all six expressions, then joy, sadness, surprise, fear, anger,
// disgust (the order expression_motion_tool writes them in).
std::size_t motion_column(std::optional<Pose> pose) {
    if (!pose) return 0;
    switch (*pose) {
        case Pose::kJoy: return 1;
        case Pose::kSadness: return 2;
        case Pose::kSurprise: return 3;
        case Pose::kFear: return 4;
        case Pose::kAnger: return 5;
        case Pose::kDisgust: return 6;
        case Pose::kNeutral:
        case Pose::kEyesClosed: return 0;
    }
    return 0;
}

}  // namespace

const std::vector<double>& expression_motion(std::optional<Pose> pose) {
    constexpr int kColumns = 7;  // all six pooled, then the six expressions (motion_column)
    static const std::array<std::vector<double>, kColumns> columns = [] {
        constexpr std::size_t n = std::size(detail::kExpressionMotion) / kColumns;
        static_assert(n * kColumns == std::size(detail::kExpressionMotion), "expression_motion.txt: 7 columns per row");
        std::array<std::vector<double>, kColumns> out;
        for (std::size_t c = 0; c < kColumns; ++c) {
            out[c].resize(n);
            for (std::size_t i = 0; i < n; ++i) out[c][i] = detail::kExpressionMotion[i * kColumns + c];
        }
        return out;
    }();
    const auto& column = columns.at(motion_column(pose));
    if (column.size() != static_cast<std::size_t>(landmark_weights(4).rows()))
        throw_error(ErrorCode::kInternal, "expression_motion.txt has " + std::to_string(column.size()) + " rows, not one per vertex");
    return column;
}

std::vector<int> least_moving_vertices(std::optional<Pose> pose, int count) {
    const auto& motion = expression_motion(pose);
    if (count < 3 || count > static_cast<int>(motion.size()))
        throw_error(ErrorCode::kInvalidArgument, "least moving vertices: count must be 3-" + std::to_string(motion.size()) +
                                                     ", not " + std::to_string(count));
    std::vector<int> ids(motion.size());
    std::iota(ids.begin(), ids.end(), 0);
    // Ties (equal rounded motion) go to the lower id, so the mask is deterministic.
    std::nth_element(ids.begin(), ids.begin() + count, ids.end(),
                     [&motion](int a, int b) { return motion[static_cast<std::size_t>(a)] < motion[static_cast<std::size_t>(b)] ||
                                                      (motion[static_cast<std::size_t>(a)] == motion[static_cast<std::size_t>(b)] && a < b); });
    ids.resize(static_cast<std::size_t>(count));
    std::sort(ids.begin(), ids.end());
    return ids;
}

}  // namespace facestation::processing
