# Scanner simulation speed: a FINE scan (range + colour + raw mesh) against the <= 1 s target.
facestation_bench(sim_bench sim_bench.cpp)
target_link_libraries(sim_bench PRIVATE facestation::sim)
