# Device-layer benchmarks: CRC-32 throughput and whole scans through the simulated bus.
facestation_bench(drivers_bench drivers_bench.cpp)
target_link_libraries(drivers_bench PRIVATE facestation::drivers)
