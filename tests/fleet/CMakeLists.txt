# Fleet tests against a real PostgreSQL 15 server and a real Ceph cluster with its S3 gateway on
# 127.0.0.1. The fixture fleet_cluster (tests/fleet/cluster, through scripts/fleet) starts both once for
# all of them and always stops both by PID after; the tests share them one at a time (RESOURCE_LOCK),
# since one stops the OSD. Not facestation_test(): the discovered tests need the fixture's properties.
find_package(SQLite3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(PQXX REQUIRED IMPORTED_TARGET libpqxx)
add_executable(fleet_tests schema_drift_test.cpp central_migration_test.cpp object_store_test.cpp)
target_link_libraries(fleet_tests PRIVATE GTest::gtest GTest::gtest_main facestation::fleet SQLite::SQLite3
                                          PkgConfig::PQXX Threads::Threads)
facestation_warnings(fleet_tests)
# The station's fleet commands end to end (join, sync, status, erasure, the station-level tables:
# models, jobs, the audit log), through the built CLI.
add_executable(fleet_sync_tests sync_test.cpp station_tables_test.cpp)
target_link_libraries(fleet_sync_tests PRIVATE GTest::gtest GTest::gtest_main facestation::fleet SQLite::SQLite3
                                               PkgConfig::PQXX nlohmann_json::nlohmann_json Threads::Threads)
target_compile_definitions(fleet_sync_tests PRIVATE "FACESTATION_CLI=facestation_test_cli_path()")
target_compile_options(fleet_sync_tests PRIVATE -include ${FACESTATION_TESTS_DIR}/cli_path.h)
add_dependencies(fleet_sync_tests facestation)
facestation_warnings(fleet_sync_tests)
# A base subject from the centre (transfer, animate) and the uploader in the background (enrol, serve).
add_executable(fleet_ui_tests central_fetch_test.cpp background_sync_test.cpp)
target_link_libraries(fleet_ui_tests PRIVATE GTest::gtest GTest::gtest_main facestation::fleet facestation::processing
                                             PkgConfig::PQXX nlohmann_json::nlohmann_json Threads::Threads)
target_compile_definitions(fleet_ui_tests PRIVATE "FACESTATION_CLI=facestation_test_cli_path()")
target_compile_options(fleet_ui_tests PRIVATE -include ${FACESTATION_TESTS_DIR}/cli_path.h)
add_dependencies(fleet_ui_tests facestation)
facestation_warnings(fleet_ui_tests)
gtest_discover_tests(fleet_ui_tests DISCOVERY_TIMEOUT 120 TEST_PREFIX "fleet." PROPERTIES
  FIXTURES_REQUIRED fleet_cluster RESOURCE_LOCK fleet_cluster TIMEOUT 180
  ENVIRONMENT "FACESTATION_FLEET_ENV=${CMAKE_BINARY_DIR}/fleet-cluster.env")
gtest_discover_tests(fleet_sync_tests DISCOVERY_TIMEOUT 120 TEST_PREFIX "fleet." PROPERTIES
  FIXTURES_REQUIRED fleet_cluster RESOURCE_LOCK fleet_cluster TIMEOUT 120
  ENVIRONMENT "FACESTATION_FLEET_ENV=${CMAKE_BINARY_DIR}/fleet-cluster.env")
# The processing pool (worker, submit, results back) end to end, on one simulated enrolment.
add_executable(fleet_worker_tests worker_test.cpp)
target_link_libraries(fleet_worker_tests PRIVATE GTest::gtest GTest::gtest_main facestation::fleet
                                                 SQLite::SQLite3 PkgConfig::PQXX nlohmann_json::nlohmann_json Threads::Threads)
target_compile_definitions(fleet_worker_tests PRIVATE "FACESTATION_CLI=facestation_test_cli_path()")
target_compile_options(fleet_worker_tests PRIVATE -include ${FACESTATION_TESTS_DIR}/cli_path.h)
add_dependencies(fleet_worker_tests facestation)
facestation_warnings(fleet_worker_tests)
gtest_discover_tests(fleet_worker_tests DISCOVERY_TIMEOUT 120 TEST_PREFIX "fleet." PROPERTIES
  FIXTURES_REQUIRED fleet_cluster RESOURCE_LOCK fleet_cluster TIMEOUT 120
  ENVIRONMENT "FACESTATION_FLEET_ENV=${CMAKE_BINARY_DIR}/fleet-cluster.env")
add_test(NAME fleet_cluster_up COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cluster up ${CMAKE_BINARY_DIR})
set_tests_properties(fleet_cluster_up PROPERTIES FIXTURES_SETUP fleet_cluster TIMEOUT 240 RESOURCE_LOCK fleet_cluster)
add_test(NAME fleet_cluster_down COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cluster down ${CMAKE_BINARY_DIR})
set_tests_properties(fleet_cluster_down PROPERTIES FIXTURES_CLEANUP fleet_cluster TIMEOUT 120 RESOURCE_LOCK fleet_cluster)
gtest_discover_tests(fleet_tests DISCOVERY_TIMEOUT 120 TEST_PREFIX "fleet." PROPERTIES
  FIXTURES_REQUIRED fleet_cluster RESOURCE_LOCK fleet_cluster TIMEOUT 120
  ENVIRONMENT "FACESTATION_FLEET_ENV=${CMAKE_BINARY_DIR}/fleet-cluster.env")
add_test(NAME fleet_scripts COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts_test.sh ${CMAKE_BINARY_DIR}/fleet-cluster.env)
set_tests_properties(fleet_scripts PROPERTIES FIXTURES_REQUIRED fleet_cluster RESOURCE_LOCK fleet_cluster TIMEOUT 120)
# The centre's integrity check (`catalogue check --central`), on a good and a damaged centre.
add_executable(fleet_check_tests central_check_test.cpp)
target_link_libraries(fleet_check_tests PRIVATE GTest::gtest GTest::gtest_main facestation::fleet facestation::core
                                                SQLite::SQLite3 PkgConfig::PQXX nlohmann_json::nlohmann_json Threads::Threads)
target_compile_definitions(fleet_check_tests PRIVATE "FACESTATION_CLI=facestation_test_cli_path()")
target_compile_options(fleet_check_tests PRIVATE -include ${FACESTATION_TESTS_DIR}/cli_path.h)
add_dependencies(fleet_check_tests facestation)
facestation_warnings(fleet_check_tests)
gtest_discover_tests(fleet_check_tests DISCOVERY_TIMEOUT 120 TEST_PREFIX "fleet." PROPERTIES
  FIXTURES_REQUIRED fleet_cluster RESOURCE_LOCK fleet_cluster TIMEOUT 120 LABELS fleet
  ENVIRONMENT "FACESTATION_FLEET_ENV=${CMAKE_BINARY_DIR}/fleet-cluster.env")
# Several hosts on one machine (tests/fleet/netns/run: network namespaces joined by a bridge, PostgreSQL,
# the Ceph cluster and three stations each at its own address): a station's link cut mid-upload,
# PostgreSQL restarted and the OSD restarted during sync. Its own fixture: run makes and always removes
# the namespaces and daemons around the binary. Needs root (skipped otherwise).
add_executable(fleet_netns_tests netns/fault_test.cpp)
target_link_libraries(fleet_netns_tests PRIVATE GTest::gtest GTest::gtest_main facestation::fleet facestation::core
                                                SQLite::SQLite3 PkgConfig::PQXX nlohmann_json::nlohmann_json Threads::Threads)
target_compile_definitions(fleet_netns_tests PRIVATE "FACESTATION_CLI=facestation_test_cli_path()")
target_compile_options(fleet_netns_tests PRIVATE -include ${FACESTATION_TESTS_DIR}/cli_path.h)
add_dependencies(fleet_netns_tests facestation)
facestation_warnings(fleet_netns_tests)
add_test(NAME fleet_netns COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/netns/run ${CMAKE_BINARY_DIR} $<TARGET_FILE:fleet_netns_tests>)
set_tests_properties(fleet_netns PROPERTIES LABELS fleet TIMEOUT 320 SKIP_RETURN_CODE 77 RESOURCE_LOCK fleet_cluster)
add_test(NAME fleet_netns_scripts COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/netns/scripts_test.sh)
set_tests_properties(fleet_netns_scripts PROPERTIES LABELS fleet TIMEOUT 60 SKIP_RETURN_CODE 77 RESOURCE_LOCK fleet_cluster)
# The fleet's place in the dependency order (no fixture: it reads the source tree).
add_test(NAME fleet_layering COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/layering_test.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(fleet_layering PROPERTIES LABELS fleet TIMEOUT 30)
