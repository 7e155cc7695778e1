// How fast the host protocol moves a scan: CRC-32 over a FINE blob, and FINE / FAST scans through the
// simulated bus at time scale 1e-4 (almost no simulated waiting: pure protocol and copy cost) and 0.01.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <vector>

#include "facestation/drivers/device_factory.h"
#include "facestation/drivers/scanner_protocol.h"

namespace facestation::drivers {
namespace {

void BM_Crc32(benchmark::State& state) {
    std::vector<std::uint8_t> data(static_cast<std::size_t>(state.range(0)), 0x5A);
    for (auto _ : state) benchmark::DoNotOptimize(protocol::crc32(data));
    state.SetBytesProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_Crc32)->Arg(32 * 1024)->Arg(4915200);

void BM_SimulatedScan(benchmark::State& state) {
    SimStationOptions s;
    s.time_scale = std::max(1e-4, static_cast<double>(state.range(1)) / 100.0);  // 0: no simulated waiting
    s.scanner.keepalive_timeout_s = 1e6;
    DeviceOptions o;
    o.station = make_sim_station(s);
    o.scanner.transfer_timeout_ms = 200;
    o.scanner.poll_interval_ms = 1;
    auto scanner = make_range_scanner(o);
    ScannerConfig c;
    c.mode = state.range(0) == 0 ? ScanMode::kFine : ScanMode::kFast;
    scanner->configure(c);
    std::size_t bytes = 0;
    for (auto _ : state) bytes += scanner->scan().payload_bytes();
    state.SetBytesProcessed(static_cast<std::int64_t>(bytes));
    const auto stats = scanner->stats();
    state.counters["payload_over_bus"] = static_cast<double>(stats.payload_bytes) / static_cast<double>(stats.bus_bytes);
}
// Args: mode (0 FINE, 1 FAST), time scale in percent.
BENCHMARK(BM_SimulatedScan)->Args({0, 0})->Args({0, 1})->Args({1, 0})->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace facestation::drivers

BENCHMARK_MAIN();
