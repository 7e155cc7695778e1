# facestation::storage: the station's catalogue (SQLite) and the content-addressed file store of its data
# directory (see README.md). The fleet (fleet/) builds on it. Depends only on core; SQLite, OpenSSL
# (SHA-256) and nlohmann_json stay PRIVATE.
find_package(SQLite3 REQUIRED)
find_package(OpenSSL REQUIRED)
add_library(facestation_storage
  src/sqlite_db.cpp
  src/fault_vfs.cpp
  src/schema.cpp
  src/sha256.cpp
  src/blob_format.cpp
  src/file_store.cpp
  src/catalogue.cpp
  src/catalogue_maintenance.cpp
  src/worker_lock.cpp
  src/subject_archive.cpp
  src/data_dir.cpp
  src/processing_results.cpp
  src/capture_files.cpp
  src/provenance.cpp
)
add_library(facestation::storage ALIAS facestation_storage)
target_include_directories(facestation_storage PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(facestation_storage
  PUBLIC facestation::core
  PRIVATE SQLite::SQLite3 OpenSSL::Crypto nlohmann_json::nlohmann_json)
facestation_warnings(facestation_storage)
