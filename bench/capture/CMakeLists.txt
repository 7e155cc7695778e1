facestation_bench(capture_bench pipeline_bench.cpp)
target_link_libraries(capture_bench PRIVATE facestation::processing facestation::sim)
