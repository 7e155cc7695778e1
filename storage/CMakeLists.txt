# facestation::storage: the catalogue (SQLite) and the content-addressed file store of the station's data
# directory (see README.md), and the fleet's central catalogue (PostgreSQL through libpqxx) and object
# store (S3 through libcurl), linked into every build: joining a fleet is configuration, and a station
# without one never connects. Depends only on core; SQLite, OpenSSL (SHA-256), libpqxx, libcurl and
# nlohmann_json stay PRIVATE.
find_package(SQLite3 REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(CURL REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(PQXX REQUIRED IMPORTED_TARGET libpqxx)
pkg_check_modules(PQ REQUIRED IMPORTED_TARGET libpq)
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
  src/schema_concepts.cpp
  src/central_schema.cpp
  src/central_catalogue.cpp
  src/object_store.cpp
  src/fleet_sync.cpp
  src/central_fetch.cpp
  src/background_sync.cpp
  src/processing_results.cpp
  src/capture_files.cpp
  src/fleet_jobs.cpp
)
add_library(facestation::storage ALIAS facestation_storage)
target_include_directories(facestation_storage PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(facestation_storage
  PUBLIC facestation::core
  PRIVATE SQLite::SQLite3 OpenSSL::Crypto CURL::libcurl PkgConfig::PQXX PkgConfig::PQ nlohmann_json::nlohmann_json)
facestation_warnings(facestation_storage)
