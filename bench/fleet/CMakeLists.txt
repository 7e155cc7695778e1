# The fleet's benchmarks: the object store's upload and the processing pool.
# Object store benchmark: one subject's upload to the S3 gateway against the local file store; needs a
# running cluster (tests/fleet/cluster up BUILD). Run: FACESTATION_FLEET_ENV=BUILD/fleet-cluster.env object_store_bench
facestation_bench(object_store_bench object_store_bench.cpp)
target_link_libraries(object_store_bench PRIVATE facestation::fleet)
# Processing pool benchmark: job dispatch latency (LISTEN/NOTIFY and 50 ms polling, beside a bare
# SELECT round trip) and one worker against two finishing N jobs; needs a running cluster and the CLI
# (it enrols one simulated subject). Run: FACESTATION_FLEET_ENV=BUILD/fleet-cluster.env fleet_pool_bench
find_package(PkgConfig REQUIRED)
pkg_check_modules(PQXX REQUIRED IMPORTED_TARGET libpqxx)
facestation_bench(fleet_pool_bench fleet_pool_bench.cpp)
target_link_libraries(fleet_pool_bench PRIVATE facestation::fleet PkgConfig::PQXX Threads::Threads)
target_compile_definitions(fleet_pool_bench PRIVATE FACESTATION_CLI_PATH="$<TARGET_FILE:facestation>")
add_dependencies(fleet_pool_bench facestation)
