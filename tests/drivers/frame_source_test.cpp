// The pluggable frame sources of the simulated scanner: the synthetic head, a face of the ICT model
// rasterised through the scanner's pinhole, and the sim/scanner physics; each gives the configured
// grid, responds to the lamps, and one of them goes through the whole bus.
#include <gtest/gtest.h>

#include <numeric>

#include "test_support.h"

namespace facestation::drivers {
namespace {

using test::fast_station;
using test::sim_options;

double brightness(const ScanImages& s) { return std::accumulate(s.colour.rgb.begin(), s.colour.rgb.end(), 0.0); }

FrameRequest request(ScanMode mode, std::vector<double> lamps) {
    FrameRequest r;
    r.config.mode = mode;
    r.lamp_levels = std::move(lamps);
    return r;
}

TEST(FrameSources, SyntheticHeadFillsTheGridAndFollowsTheLamps) {
    const auto source = make_synthetic_head_source();
    const auto lit = source(request(ScanMode::kFast, {1.0, 1.0}));
    EXPECT_EQ(lit.range.width, 320);
    EXPECT_EQ(lit.colour.width, 640);
    EXPECT_GT(lit.range.valid_count(), 5000u);
    const auto one_dead = source(request(ScanMode::kFast, {0.0, 1.0}));
    EXPECT_LT(brightness(one_dead), 0.8 * brightness(lit));
    EXPECT_EQ(one_dead.range.valid, lit.range.valid);
}

TEST(FrameSources, ResampledFaceIsAFaceAtTheFocusDistance) {
    const auto source = make_resampled_face_source(3);
    const auto s = source(request(ScanMode::kFine, {0.9, 0.7}));
    ASSERT_EQ(s.range.width, 640);
    // From the VIVID 910's field of view: a face at 1.2 m with the MIDDLE lens covers ~80k samples of the
    // FINE grid.
    EXPECT_GT(s.range.valid_count(), 40000u);
    EXPECT_LT(s.range.valid_count(), 120000u);
    float nearest = -1e9f;
    for (std::size_t i = 0; i < s.range.valid.size(); ++i)
        if (s.range.valid[i]) nearest = std::max(nearest, s.range.xyz[3 * i + 2]);
    EXPECT_NEAR(nearest, -1200.0f, 5.0f);  // the nose tip
    const auto dark = source(request(ScanMode::kFine, {0.0, 0.0}));
    EXPECT_LT(brightness(dark), 0.5 * brightness(s));
}

TEST(FrameSources, ResampledFaceGoesThroughTheBus) {
    auto station = fast_station(make_resampled_face_source(3));
    auto scanner = make_range_scanner(sim_options(station));
    ScannerConfig c;
    c.mode = ScanMode::kFast;
    scanner->configure(c);
    EXPECT_GT(scanner->scan().range.valid_count(), 10000u);
}

TEST(FrameSources, SimScannerPhysicsAdapterGivesARealisticFastScan) {
    const auto source = make_sim_scanner_source(2);
    const auto s = source(request(ScanMode::kFast, {0.9, 0.7}));
    ASSERT_EQ(s.range.width, 320);
    ASSERT_EQ(s.range.height, 240);
    EXPECT_GT(s.range.valid_count(), 5000u);
    EXPECT_EQ(s.colour.width, 640);
    const auto dark = source(request(ScanMode::kFast, {0.0, 0.0}));
    EXPECT_LT(brightness(dark), 0.7 * brightness(s));
}

}  // namespace
}  // namespace facestation::drivers
