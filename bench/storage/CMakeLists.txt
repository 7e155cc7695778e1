# Catalogue benchmarks: ingest of simulated subjects (batched, and a naive per-record baseline) and
# the load of one subject's displacement matrices. Run: storage_bench --subjects=1000
facestation_bench(storage_bench storage_bench.cpp)
target_link_libraries(storage_bench PRIVATE facestation::storage)
