# facestation::storage: the station's catalogue (SQLite) and the content-addressed file store of its data
# directory (see README.md). The fleet (fleet/) builds on it. Depends only on core; SQLite, OpenSSL
# (SHA-256) and nlohmann_json stay PRIVATE.
find_package(SQLite3 REQUIRED)
find_package(OpenSSL REQUIRED)
facestation_library(storage
  SOURCES
    src/sqlite_db.cpp
    src/fault_vfs.cpp
    src/schema.cpp
    src/sha256.cpp
    src/blob_format.cpp
    src/file_store.cpp
    src/records.cpp
    src/catalogue.cpp
    src/catalogue_maintenance.cpp
    src/worker_lock.cpp
    src/subject_archive.cpp
    src/subject_archive_reader.cpp
    src/data_dir.cpp
    src/processing_results.cpp
    src/capture_files.cpp
    src/provenance.cpp
  PUBLIC facestation::core
  PRIVATE SQLite::SQLite3 OpenSSL::Crypto nlohmann_json::nlohmann_json)

# libFuzzer target for the subject-archive reader, when the compiler is clang (scripts/fuzz; corpus in
# fuzz/corpus/archive). Only the reader's sources, so no SQLite or OpenSSL is linked.
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  add_executable(storage_archive_fuzzer fuzz/archive_fuzzer.cpp src/subject_archive_reader.cpp src/records.cpp
                 src/blob_format.cpp ${PROJECT_SOURCE_DIR}/core/src/mesh_io.cpp ${PROJECT_SOURCE_DIR}/core/src/mesh.cpp
                 ${PROJECT_SOURCE_DIR}/core/src/error.cpp ${PROJECT_SOURCE_DIR}/core/src/file_read.cpp
                 ${PROJECT_SOURCE_DIR}/core/src/atomic_file.cpp)
  target_include_directories(storage_archive_fuzzer PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/core/include)
  target_link_libraries(storage_archive_fuzzer PRIVATE Eigen3::Eigen nlohmann_json::nlohmann_json)
  target_compile_options(storage_archive_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(storage_archive_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
endif()
