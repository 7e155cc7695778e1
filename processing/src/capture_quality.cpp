// The capture quality checks (see capture_quality.h).
#include "facestation/processing/capture_quality.h"

#include <algorithm>
#include <array>

#include <cmath>
#include <cstdio>
#include <map>

#include "facestation/core/error.h"
#include "facestation/core/pose.h"
#include "facestation/processing/base_face.h"
#include "facestation/processing/face_regions.h"

namespace facestation::processing {

namespace {

std::string format(const char* fmt, double a, double b) {
    char buf[160];
    std::snprintf(buf, sizeof buf, fmt, a, b);
    return buf;
}

QualityCheck make(const std::string& name, bool passed, double value, double limit, const std::string& reason) {
    return {name, passed, value, limit, passed ? std::string() : reason};
}

}  // namespace

bool QualityReport::passed() const {
    for (const auto& c : checks)
        if (!c.passed) return false;
    return true;
}

std::string QualityReport::reasons() const {
    std::string out;
    for (const auto& c : checks)
        if (!c.passed) out += (out.empty() ? "" : "; ") + c.reason;
    return out;
}

QualityReport check_scan(const RangeImage& range, const ScanMesh& mesh, const CorrespondenceResult& corr, const QualityOptions& o) {
    QualityReport report;
    const auto& face = base_face();
    // In view: the nose tip's distance in the working range, and no face sample on the image border.
    const Eigen::Vector3d tip = corr.mesh.V.row(*face.index_of("nose_tip")).transpose();
    const double distance = tip.norm();
    if (distance < o.min_distance_mm || distance > o.max_distance_mm) {
        report.checks.push_back(make("in_view", false, distance, distance < o.min_distance_mm ? o.min_distance_mm : o.max_distance_mm,
                                     format(distance < o.min_distance_mm ? "face at %.0f mm, nearer than the scanner's %.0f mm: move back"
                                                                         : "face at %.0f mm, beyond the scanner's %.0f mm: move closer",
                                            distance, distance < o.min_distance_mm ? o.min_distance_mm : o.max_distance_mm)));
    } else {
        int on_border = 0;
        for (const int px : mesh.pixel) {
            const int row = px / range.width, col = px % range.width;
            if (row < o.border_margin_px || col < o.border_margin_px || row >= range.height - o.border_margin_px ||
                col >= range.width - o.border_margin_px)
                ++on_border;
        }
        report.checks.push_back(make("in_view", on_border == 0, on_border, 0,
                                     "the face runs off the edge of the view (" + std::to_string(on_border) +
                                         " samples on the border): centre the head"));
    }
    // Coverage: corresponded vertices whose projection found the scan.
    int fallbacks = 0;
    for (const char f : corr.fallback) fallbacks += f;
    const double coverage = 1.0 - static_cast<double>(fallbacks) / static_cast<double>(std::max<std::size_t>(1, corr.fallback.size()));
    report.checks.push_back(make("coverage", coverage >= o.min_coverage, coverage, o.min_coverage,
                                 format("only %.0f%% of the face was measured (need %.0f%%): check the lamps, hair over the face, or glasses",
                                        100.0 * coverage, 100.0 * o.min_coverage)));
    // Holes at the points the method needs most.
    double worst = 0.0;
    std::string worst_name;
    for (const char* name : {"eye_outer_corner_l", "eye_outer_corner_r", "eye_inner_corner_l", "eye_inner_corner_r", "nose_tip",
                             "nose_ala_l", "nose_ala_r", "lip_inner_corner_l", "lip_inner_corner_r"}) {
        const Eigen::RowVector3d c = corr.mesh.V.row(*face.index_of(name));
        int near = 0, missing = 0;
        for (Eigen::Index v = 0; v < corr.mesh.V.rows(); ++v)
            if ((corr.mesh.V.row(v) - c).norm() <= o.hole_radius_mm) {
                ++near;
                missing += corr.fallback[static_cast<std::size_t>(v)];
            }
        const double fraction = near > 0 ? static_cast<double>(missing) / near : 1.0;
        if (fraction > worst) {
            worst = fraction;
            worst_name = name;
        }
    }
    report.checks.push_back(make("holes", worst <= o.max_hole_fraction, worst, o.max_hole_fraction,
                                 "a hole in the scan at " + worst_name + format(" (%.0f%% missing, limit %.0f%%)", 100.0 * worst, 100.0 * o.max_hole_fraction)));
    return report;
}

namespace {

// Lid gap of each eye (left, right) in mm, from the lid landmarks.
std::array<double, 2> lid_gaps(const Positions& corresponded) {
    const auto& face = base_face();
    if (corresponded.rows() < BaseFace::kLandmarkCount)
        throw_error(ErrorCode::kInvalidArgument, "quality: the corresponded mesh has too few vertices for the lid landmarks");
    std::array<double, 2> gaps{};
    int i = 0;
    for (const char* side : {"l", "r"}) {
        const std::string s(side);
        gaps[static_cast<std::size_t>(i++)] =
            (corresponded.row(*face.index_of("eye_upper_lid_" + s)) - corresponded.row(*face.index_of("eye_lower_lid_" + s))).norm();
    }
    return gaps;
}

}  // namespace

QualityReport check_against_neutral(const std::string& pose, const Positions& displacement, const Positions& corresponded,
                                    const QualityOptions& o, const Positions* neutral_normals) {
    if (displacement.rows() != static_cast<Eigen::Index>(vertex_regions(4).size()) || corresponded.rows() != displacement.rows())
        throw_error(ErrorCode::kInvalidArgument, "quality: the displacement matrix must have 9,648 rows");
    QualityReport report;
    const auto& regions = vertex_regions(4);
    // Stillness: a head that moves during the top-to-bottom sweep shears the scan, so after the rigid
    // alignment the still parts of the face (the skin this pose moves least) are displaced differently
    // in the upper, middle and lower thirds. Correspondence sliding averages out within a third;
    // shear does not. The figure is the largest difference between the thirds' mean displacements.
    // Drift towards or away from the scanner tilts the scan instead of shearing it: that is a rigid
    // motion the alignment takes out, and this check does not (and need not) see it.
    const auto stable = least_moving_vertices(parse_pose(pose), 1000);
    const Positions neutral = corresponded - displacement;
    double lo = 1e18, hi = -1e18;
    for (const int v : stable) {
        lo = std::min(lo, neutral(v, 1));
        hi = std::max(hi, neutral(v, 1));
    }
    std::array<Eigen::Vector3d, 3> band_sum{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
    std::array<int, 3> band_n{0, 0, 0};
    for (const int v : stable) {
        const int band = std::clamp(static_cast<int>(3.0 * (neutral(v, 1) - lo) / std::max(hi - lo, 1e-9)), 0, 2);
        band_sum[static_cast<std::size_t>(band)] += displacement.row(v).transpose();
        ++band_n[static_cast<std::size_t>(band)];
    }
    double stable_rms = 0.0;
    for (std::size_t i = 0; i < 3; ++i)
        for (std::size_t j = i + 1; j < 3; ++j)
            if (band_n[i] > 0 && band_n[j] > 0)
                stable_rms = std::max(stable_rms, (band_sum[i] / band_n[i] - band_sum[j] / band_n[j]).norm());
    (void)neutral_normals;
    report.checks.push_back(make("stillness", stable_rms <= o.max_stable_change_mm, stable_rms, o.max_stable_change_mm,
                                 format("the parts of the face this pose should not move moved %.1f mm (limit %.1f mm): hold still during the sweep",
                                        stable_rms, o.max_stable_change_mm)));
    // The regions each pose must move (the EMFACS prototypes).
    static const std::map<Pose, std::vector<FaceRegion>> kExpected = {
        {Pose::kJoy, {FaceRegion::kMouth, FaceRegion::kCheeks}},
        {Pose::kSadness, {FaceRegion::kBrows, FaceRegion::kMouth}},
        {Pose::kFear, {FaceRegion::kBrows, FaceRegion::kMouth}},
        {Pose::kAnger, {FaceRegion::kBrows}},
        {Pose::kSurprise, {FaceRegion::kBrows, FaceRegion::kMouth, FaceRegion::kChinJaw}},
        {Pose::kDisgust, {FaceRegion::kNose, FaceRegion::kMouth}},
    };
    const auto expression = parse_pose(pose);
    if (const auto it = expression ? kExpected.find(*expression) : kExpected.end(); it != kExpected.end()) {
        double sum = 0.0;
        int n = 0;
        for (std::size_t v = 0; v < regions.size(); ++v)
            for (const auto r : it->second)
                if (regions[v] == r) {
                    sum += displacement.row(static_cast<Eigen::Index>(v)).norm();
                    ++n;
                }
        const double change = n > 0 ? sum / n : 0.0;
        report.checks.push_back(make("expression_change", change >= o.min_expression_change_mm, change, o.min_expression_change_mm,
                                     format("the face barely changed from the neutral (%.1f mm, need %.1f mm): show the expression more", change,
                                            o.min_expression_change_mm) + " (" + pose + ")"));
    }
    if (pose == pose_name(Pose::kEyesClosed)) {
        // Against the neutral's opening: people's open eyes differ by several millimetres.
        const auto e = lid_gaps(corresponded), n = lid_gaps(neutral);
        const double ratio = std::max(e[0] / std::max(n[0], 1e-6), e[1] / std::max(n[1], 1e-6));
        report.checks.push_back(make("eyes_closed", ratio <= o.max_closed_eye_ratio, ratio, o.max_closed_eye_ratio,
                                     format("the eyes are open (%.0f%% of the neutral's opening, limit %.0f%%): close your eyes",
                                            ratio * 100.0, o.max_closed_eye_ratio * 100.0)));
    } else if (!is_neutral(pose)) {
        const auto e = lid_gaps(corresponded), n = lid_gaps(neutral);
        const double ratio = std::min(e[0] / std::max(n[0], 1e-6), e[1] / std::max(n[1], 1e-6));
        report.checks.push_back(make("eyes_open", ratio >= o.min_eye_opening_ratio, ratio, o.min_eye_opening_ratio,
                                     format("the eyes were shut (%.0f%% of the neutral's opening, need %.0f%%): keep your eyes open during the scan",
                                            ratio * 100.0, o.min_eye_opening_ratio * 100.0)));
    }
    return report;
}

void QualityReport::merge(const QualityReport& other) {
    for (const auto& c : other.checks) {
        bool present = false;
        for (const auto& mine : checks) present = present || mine.name == c.name;
        if (!present) checks.push_back(c);
    }
}

QualityReport check_eyes(const std::string& pose, const Positions& corresponded, const QualityOptions& o) {
    const auto gaps = lid_gaps(corresponded);
    QualityReport report;
    if (pose == pose_name(Pose::kEyesClosed)) {
        const double widest = std::max(gaps[0], gaps[1]);
        report.checks.push_back(make("eyes_closed", widest <= o.max_eye_opening_mm, widest, o.max_eye_opening_mm,
                                     format("the eyes are open (lid gap %.1f mm, limit %.1f mm): close your eyes", widest,
                                            o.max_eye_opening_mm)));
    } else if (is_neutral(pose)) {
        const double narrowest = std::min(gaps[0], gaps[1]);
        report.checks.push_back(make("eyes_open", narrowest >= o.min_neutral_eye_opening_mm, narrowest, o.min_neutral_eye_opening_mm,
                                     format("the eyes were shut (lid gap %.1f mm, need %.1f mm): keep your eyes open during the scan",
                                            narrowest, o.min_neutral_eye_opening_mm)));
    }
    return report;
}

}  // namespace facestation::processing
