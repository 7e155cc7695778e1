# Catalogue benchmarks: ingest of simulated subjects (batched, and a naive per-record baseline) and
# the load of one subject's displacement matrices. Run: storage_bench --subjects=1000
facestation_bench(storage_bench storage_bench.cpp)
target_link_libraries(storage_bench PRIVATE facestation::storage)
# Object store benchmark: one subject's upload to the S3 gateway against the local file store; needs a
# running cluster (tests/fleet/cluster up BUILD). Run: FACESTATION_FLEET_ENV=BUILD/fleet-cluster.env object_store_bench
facestation_bench(object_store_bench object_store_bench.cpp)
target_link_libraries(object_store_bench PRIVATE facestation::storage)
