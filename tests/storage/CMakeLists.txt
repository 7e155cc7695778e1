# Tests of facestation::storage: real SQLite databases and real files in temporary folders, no mocks.
# crash/concurrency/full-disk tests fork, kill and mount a tmpfs (needs root); the suite stays < 60 s.
find_package(SQLite3 REQUIRED)
facestation_test(storage_tests
  blob_format_test.cpp
  file_store_test.cpp
  catalogue_test.cpp
  migration_test.cpp
  maintenance_test.cpp
  subject_archive_test.cpp
  crash_safety_test.cpp
  concurrency_test.cpp
  failing_write_test.cpp
  erasure_test.cpp
  catalogue_cli_test.cpp
  damage_test.cpp
  provenance_test.cpp
)
# SQLite directly only for what the API must not offer: building a schema-1 fixture row and
# poking the database's bytes.
target_link_libraries(storage_tests PRIVATE facestation::storage SQLite::SQLite3 nlohmann_json::nlohmann_json Threads::Threads)
# The archive fuzzer's input format, for the test that decodes its seeds.
target_include_directories(storage_tests PRIVATE ${PROJECT_SOURCE_DIR}/storage/fuzz)
