// 100 FINE scans in a row through the simulated bus, with faults sprinkled in, all whole. Run under
// LeakSanitizer (the drivers_leak_tests binary, linked with -fsanitize=leak), this is the
// suite's leak check: LSan fails the process at exit if anything was left allocated.
#include <gtest/gtest.h>

#include "test_support.h"

namespace facestation::drivers {
namespace {

using test::fast_station;
using test::sim_options;

TEST(Endurance, HundredScansInARowAreAllWhole) {
    auto station = fast_station();
    auto scanner = make_range_scanner(sim_options(station));
    const auto first = scanner->scan();
    int failures = 0;
    for (int i = 1; i < 100; ++i) {
        // Every tenth scan meets a transient fault, which must be cured inside the scan.
        if (i % 10 == 0) station->bus->inject({static_cast<BusFault>(1 + (i / 10) % 5), 3, 1, 1.0});
        try {
            const auto s = scanner->scan();
            ASSERT_EQ(s.range.valid, first.range.valid) << "scan " << i;
            ASSERT_EQ(s.colour.rgb, first.colour.rgb) << "scan " << i;
        } catch (const Error& e) {
            ++failures;
            ADD_FAILURE() << "scan " << i << ": " << error_code_name(e.code()) << ": " << e.what();
        }
        station->bus->clear_faults();
    }
    EXPECT_EQ(failures, 0);
    EXPECT_EQ(station->scanner->scans_taken(), 100u);
    const auto stats = scanner->stats();
    EXPECT_EQ(stats.payload_bytes, 100u * first.payload_bytes());
    EXPECT_GE(static_cast<double>(stats.payload_bytes) / static_cast<double>(stats.bus_bytes), 0.98);
}

}  // namespace
}  // namespace facestation::drivers
