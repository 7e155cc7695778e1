# facestation::fleet: the stations' fleet. The central catalogue (PostgreSQL through libpqxx), the
# object store (S3 through libcurl, SigV4), a station's sync with the centre (in the foreground and in
# the background), a base subject fetched from the centre, the processing pool's job queue and its
# worker. It works on the station only through storage::Catalogue and storage's SQLite wrapper
# (sqlite_db.h); nothing below it (core, storage, processing, capture) uses it, and ui does.
# Joining a fleet is configuration: a station without one never connects. libpqxx, libcurl and
# nlohmann_json stay PRIVATE.
find_package(SQLite3 REQUIRED)
find_package(CURL REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(PQXX REQUIRED IMPORTED_TARGET libpqxx)
facestation_library(fleet
  SOURCES
    src/schema_concepts.cpp
    src/central_schema.cpp
    src/central_catalogue.cpp
    src/object_store.cpp
    src/fleet_sync.cpp
    src/central_fetch.cpp
    src/background_sync.cpp
    src/fleet_jobs.cpp
    src/fleet_worker.cpp
  PUBLIC facestation::core facestation::storage facestation::capture
  PRIVATE SQLite::SQLite3 CURL::libcurl PkgConfig::PQXX nlohmann_json::nlohmann_json Threads::Threads)
