// The lamps through Enttec framing to the simulated widget and rig: levels, fades, filament lag,
// a failed lamp (reported and darkening the scanner's colour image), a vanishing widget.
#include <gtest/gtest.h>

#include <chrono>
#include <numeric>
#include <thread>

#include "facestation/drivers/enttec_protocol.h"
#include "test_support.h"

namespace facestation::drivers {
namespace {

using test::describe;
using test::expect_error;
using test::fast_station;
using test::sim_options;

TEST(EnttecFraming, FullUniverseMatchesTheDocumentedBytes) {
    std::vector<std::uint8_t> slots(512, 0x11);
    const auto m = enttec::encode_dmx_output(slots);
    ASSERT_EQ(m.size(), 5u + 513u);
    EXPECT_EQ(m[0], 0x7E);
    EXPECT_EQ(m[1], 6);
    EXPECT_EQ(m[2], 0x01);
    EXPECT_EQ(m[3], 0x02);
    EXPECT_EQ(m[4], 0x00);  // start code
    EXPECT_EQ(m.back(), 0xE7);
}

TEST(EnttecFraming, ParserResyncsAfterGarbageAndDropsBadEnds) {
    enttec::Parser p;
    auto good = enttec::encode(10, std::vector<std::uint8_t>{1, 2, 3, 4});
    auto bad = good;
    bad.back() = 0x00;
    std::vector<std::uint8_t> stream{0x00, 0x13};
    stream.insert(stream.end(), bad.begin(), bad.end());
    stream.insert(stream.end(), good.begin(), good.end());
    // Fed one byte at a time, as a serial port may deliver them.
    for (auto b : stream) p.feed(std::span(&b, 1));
    const auto m = p.next();
    ASSERT_TRUE(m);
    EXPECT_EQ(m->label, 10);
    EXPECT_EQ(m->data, (std::vector<std::uint8_t>{1, 2, 3, 4}));
    EXPECT_FALSE(p.next());
    EXPECT_EQ(p.dropped_messages(), 1u);
}

TEST(LightRig, ReportsWidgetInfo) {
    auto rig = make_light_rig(sim_options(fast_station()));
    const auto info = rig->info();
    EXPECT_EQ(info.firmware, 0x0144);
    EXPECT_EQ(info.serial, "12345678");
    EXPECT_EQ(info.refresh_hz, 40.0);
    EXPECT_EQ(rig->channel_count(), 2);
}

TEST(LightRig, LampsFollowTheLevelsWithFilamentLag) {
    // Real time: the filament's 0.15 s is what is measured (at 1/100 it would be 1.5 ms, below what
    // a busy test machine can resolve).
    SimStationOptions real_time;
    real_time.initial_lamp_level = 0.0;
    auto station = make_sim_station(real_time);
    auto rig = make_light_rig(sim_options(station));
    rig->set_levels(std::vector<double>{1.0, 0.5});
    const auto just_after = station->lamps->output();
    EXPECT_LT(just_after[0], 0.5);  // a cold filament does not light at once
    std::this_thread::sleep_for(std::chrono::milliseconds(600));  // 4 tau
    const auto settled = station->lamps->output();
    EXPECT_GT(settled[0], 0.95);
    EXPECT_GT(settled[1], 0.475);
    EXPECT_LE(settled[1], 0.5);
    EXPECT_EQ(rig->levels(), (std::vector<double>{1.0, 0.5}));
}

TEST(LightRig, FadesSendInterpolatedFrames) {
    auto station = fast_station();
    auto rig = make_light_rig(sim_options(station));
    rig->set_levels(std::vector<double>{0.0, 0.0});
    const auto t0 = std::chrono::steady_clock::now();
    rig->set_levels(std::vector<double>{0.8, 0.8}, 1.0);  // 1 device s = 10 ms, 40 frames
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_GE(ms, 8.0);
    EXPECT_NEAR(rig->levels()[0], 0.8, 1e-9);
}

TEST(LightRig, RejectsBadLevels) {
    auto rig = make_light_rig(sim_options(fast_station()));
    EXPECT_EQ(expect_error([&] { rig->set_levels(std::vector<double>{1.5, 0.0}); }).code(), ErrorCode::kInvalidArgument);
    EXPECT_EQ(expect_error([&] { rig->set_levels(std::vector<double>{0.5}); }).code(), ErrorCode::kInvalidArgument);
}

TEST(LightRig, AFailedLampIsReportedAndDarkensTheScan) {
    auto station = fast_station();
    auto options = sim_options(station);
    auto rig = make_light_rig(options);
    auto scanner = make_range_scanner(options);
    rig->set_levels(std::vector<double>{0.9, 0.9});
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    EXPECT_EQ(rig->lamp_health(), (std::vector<LampHealth>{LampHealth::kOk, LampHealth::kOk}));
    const auto lit = scanner->scan();

    station->lamps->fail_lamp(0);
    EXPECT_EQ(rig->lamp_health(), (std::vector<LampHealth>{LampHealth::kFailed, LampHealth::kOk}));
    const auto dark = scanner->scan();
    auto brightness = [](const ScanImages& s) {
        return std::accumulate(s.colour.rgb.begin(), s.colour.rgb.end(), 0.0);
    };
    EXPECT_LT(brightness(dark), 0.85 * brightness(lit));
    // Range is unaffected by the lamps.
    EXPECT_EQ(dark.range.valid, lit.range.valid);
}

TEST(LightRig, AVanishingWidgetSurfacesAsDisconnectedAndRecovers) {
    auto station = fast_station();
    auto rig = make_light_rig(sim_options(station));
    station->dmx_widget->vanish();
    const auto e = expect_error([&] { rig->set_levels(std::vector<double>{0.5, 0.5}); });
    EXPECT_EQ(e.code(), ErrorCode::kDisconnected) << describe(e);
    EXPECT_TRUE(e.recoverable());
    // While it is away the rig cannot re-open it.
    EXPECT_EQ(expect_error([&] { rig->info(); }).code(), ErrorCode::kNotFound);
    station->dmx_widget->restore();
    rig->set_levels(std::vector<double>{0.5, 0.5});
    EXPECT_EQ(rig->info().firmware, 0x0144);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    EXPECT_EQ(rig->lamp_health(), (std::vector<LampHealth>{LampHealth::kOk, LampHealth::kOk}));
}

}  // namespace
}  // namespace facestation::drivers
