// Transfer accuracy against ground truth: ten simulated people, each in its own
// head pose, in exact correspondence (animation_truth.h). A base person's poses are transferred to a
// target given only its neutral; the error is the distance, per vertex, to the target's own expression
// (mm). Compared: the two readings of the bounding-box ratio (the paper's equations (4)-(6)),
// displacements copied
// without normalisation (the naive baseline), and, leave-one-person-out, a single-person base against
// the average-expression base of the other nine. The tables are printed; the asserts guard the ranking.
#include <gtest/gtest.h>

#include <cstdio>
#include <map>

#include "animation_truth.h"
#include "facestation/core/stats.h"
#include "facestation/processing/transfer.h"
#include "test_data.h"

using namespace facestation;
using namespace facestation::processing;
using facestation::testing::moved;
using facestation::testing::SimSubject;

namespace {

constexpr int kPeople = 10;

struct Person {
    SimSubject truth;          // model frame
    Eigen::Isometry3d pose;    // this person's head pose: model frame -> their own frame
    PoseBasis basis;           // their basis in their own frame (what a catalogue would hold)
};

std::vector<Person> make_people(const FaceModel& model, const sim::PersonOptions& options) {
    std::vector<Person> out;
    for (int i = 0; i < kPeople; ++i) {
        Person p;
        p.truth = facestation::testing::make_subject(model, 900 + static_cast<std::uint64_t>(i), options);
        p.pose = sim::scan_variation(model, p.truth.person, Pose::kNeutral, 0).head_offset;
        p.basis.neutral = moved(p.pose, p.truth.basis.neutral);
        p.basis.names = p.truth.basis.names;
        for (const Positions& M : p.truth.basis.displacements) p.basis.displacements.push_back(M * p.pose.linear().transpose());
        out.push_back(std::move(p));
    }
    return out;
}

// The simulator's people: each with an expression style of their own (intensity, per-term jitter,
// left/right balance, an extra shape, a smooth deformation field) on top of their face size.
const std::vector<Person>& people(const FaceModel& model) {
    static const std::vector<Person> all = make_people(model, {});
    return all;
}

// People whose expressions differ only by their face size (the face model's "person pairs whose
// expressions scale with their face size"): the style is switched off, so a person's displacements are
// the model's scaled per axis by their face's extent over the mean's. This isolates what the box
// normalisation is for, which the full style otherwise drowns.
const std::vector<Person>& size_only_people(const FaceModel& model) {
    static const std::vector<Person> all = [&] {
        sim::PersonOptions o;
        o.intensity_sigma = o.term_jitter_sigma = o.balance_sigma = 0.0;
        o.extra_shape_max = 0.0;
        o.field_amplitude = 0.0;
        return make_people(model, o);
    }();
    return all;
}

// Per pose, the pooled per-vertex errors of a transferred basis against the target's true poses.
using Errors = std::vector<std::vector<double>>;

void add_errors(const PoseBasis& transferred, const Person& target, Errors& err) {
    err.resize(transferred.names.size());
    for (std::size_t k = 0; k < transferred.names.size(); ++k) {
        const Positions predicted = transferred.neutral + transferred.displacements[k];
        const Positions truth = moved(target.pose, target.truth.poses[k]);
        const Eigen::VectorXd d = (predicted - truth).rowwise().norm();
        err[k].insert(err[k].end(), d.data(), d.data() + d.size());
    }
}

std::vector<DistanceStats> summarise_all(const Errors& err) {
    std::vector<DistanceStats> s;
    for (const auto& e : err) s.push_back(summarise(e));
    std::vector<double> pooled;
    for (const auto& e : err) pooled.insert(pooled.end(), e.begin(), e.end());
    s.push_back(summarise(pooled));
    return s;
}

void print_table(const char* title, const std::vector<std::string>& names, const std::vector<const char*>& columns,
                 const std::vector<std::vector<DistanceStats>>& stats) {
    std::printf("%s\n%-12s", title, "pose");
    for (const char* c : columns) std::printf(" %22s", c);
    std::printf("\n");
    for (std::size_t k = 0; k <= names.size(); ++k) {
        std::printf("%-12s", k < names.size() ? names[k].c_str() : "all");
        for (const auto& s : stats) std::printf("   %8.3f / %8.3f   ", s[k].mean, s[k].p95);
        std::printf("\n");
    }
    std::printf("(mean / p95 mm per vertex, 9,648 vertices)\n");
}

// Per method (reading A, no scaling (naive), reading B, reading A with the fit on all vertices, and
// nothing transferred: the target's neutral, for scale), per pose and pooled ("all" last).
std::vector<std::vector<DistanceStats>> ratio_table(const std::vector<Person>& P, const char* title) {
    constexpr int kMethods = 5;
    std::vector<Errors> err(kMethods);
    for (std::size_t b = 0; b < P.size(); ++b)
        for (std::size_t t = 0; t < P.size(); ++t) {
            if (b == t) continue;
            const Positions& target = P[t].basis.neutral;
            const BoxRatio ratios[3] = {BoxRatio::kTargetOverBase, BoxRatio::kNone, BoxRatio::kBaseOverTarget};
            for (int m = 0; m < 3; ++m) {
                TransferOptions o;
                o.ratio = ratios[m];
                add_errors(transfer_poses(P[b].basis, target, o).target, P[t], err[static_cast<std::size_t>(m)]);
            }
            TransferOptions all;
            all.fit = FitVertices::kAll;
            add_errors(transfer_poses(P[b].basis, target, all).target, P[t], err[3]);
            PoseBasis nothing = P[t].basis;
            for (auto& M : nothing.displacements) M.setZero();
            add_errors(nothing, P[t], err[4]);
        }
    std::vector<std::vector<DistanceStats>> stats;
    for (const auto& e : err) stats.push_back(summarise_all(e));
    print_table(title, P[0].basis.names, {"A: target/base", "naive: unscaled", "B: base/target", "A, fit on all", "no transfer"},
                stats);
    return stats;
}

}  // namespace

TEST(TransferAccuracy, TargetOverBaseIsRightWhereExpressionsScaleWithTheFace) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto& P = size_only_people(model);
    const auto stats = ratio_table(P, "Transfer, people whose expressions scale with their face (90 ordered pairs of 10)");
    const std::size_t all = P[0].basis.names.size();
    for (std::size_t k = 0; k <= all; ++k) {
        const char* pose = k < all ? P[0].basis.names[k].c_str() : "all";
        EXPECT_LT(stats[0][k].mean, stats[1][k].mean) << pose << ": reading A should beat copying the displacements";
        EXPECT_LT(stats[1][k].mean, stats[2][k].mean) << pose << ": reading B should be worse than copying";
        EXPECT_LT(stats[0][k].p95, stats[2][k].p95) << pose;
    }
    EXPECT_LT(stats[0][all].p95, stats[1][all].p95);
    // Neutral to neutral, the stable-region fit and the all-vertex fit are within a few per cent.
    EXPECT_LE(stats[0][all].mean, stats[3][all].mean * 1.03) << "the stable-region fit should be about as good as fitting all vertices";
}

TEST(TransferAccuracy, WithPersonalStylesTheRankingHoldsOverall) {
    // Each person's own expression style differs from the base's by far more than face size does, so
    // every transfer errs by ~1.4 mm and the readings differ by little; reading A still comes first.
    FACESTATION_REQUIRE_MODEL(model);
    const auto& P = people(model);
    const auto stats = ratio_table(P, "Transfer, people with their own expression styles (90 ordered pairs of 10)");
    const std::size_t all = P[0].basis.names.size();
    EXPECT_LE(stats[0][all].mean, stats[1][all].mean * 1.005);
    EXPECT_LT(stats[0][all].mean, stats[2][all].mean);
    EXPECT_LT(stats[0][all].mean, 0.6 * stats[4][all].mean) << "a transfer should be far better than none";
}

TEST(TransferAccuracy, AverageBaseBeatsASinglePersonLeaveOneOut) {
    FACESTATION_REQUIRE_MODEL(model);
    const auto& P = people(model);
    Errors single, average;
    for (int t = 0; t < kPeople; ++t) {
        std::vector<PoseBasis> others;
        for (int b = 0; b < kPeople; ++b) {
            if (b == t) continue;
            others.push_back(P[static_cast<std::size_t>(b)].basis);
            // The paper's base: one person; every other person in turn, pooled.
            add_errors(transfer_poses(P[static_cast<std::size_t>(b)].basis, P[static_cast<std::size_t>(t)].basis.neutral).target,
                       P[static_cast<std::size_t>(t)], single);
        }
        const PoseBasis avg = average_pose_basis(others);
        add_errors(transfer_poses(avg, P[static_cast<std::size_t>(t)].basis.neutral).target, P[static_cast<std::size_t>(t)], average);
    }
    const auto s = summarise_all(single), a = summarise_all(average);
    print_table("Leave-one-person-out over 10 people: single-person base vs average of the other 9", P[0].basis.names,
                {"single-person base", "average base"}, {s, a});
    const std::size_t all = P[0].basis.names.size();
    EXPECT_LT(a[all].mean, s[all].mean);
    EXPECT_LT(a[all].p95, s[all].p95);
    for (std::size_t k = 0; k < all; ++k) EXPECT_LT(a[k].mean, s[k].mean) << P[0].basis.names[k];
}
