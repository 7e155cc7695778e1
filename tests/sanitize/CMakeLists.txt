# The file readers' tests in one executable for the sanitizer build (FACESTATION_SANITIZE, built and
# run by scripts/sanitize in build-asan/): meshes (PLY, OBJ), the .fsr range format, PNG, the hostile
# headers, landmark and timeline files, the subject archive and the catalogue's blobs. The same
# sources are in their module's test binary too; here they link only core, storage and the three
# processing sources the JSON readers need, so the build stays small.
if(FACESTATION_SANITIZE)
  set(_t ${FACESTATION_TESTS_DIR})
  add_executable(reader_sanitizer_tests
    ${_t}/core/mesh_io_test.cpp ${_t}/core/hostile_files_test.cpp ${_t}/core/file_read_test.cpp
    ${_t}/storage/subject_archive_test.cpp ${_t}/storage/blob_format_test.cpp
    ${_t}/processing/json_files_test.cpp
    ${PROJECT_SOURCE_DIR}/processing/src/landmark_file.cpp ${PROJECT_SOURCE_DIR}/processing/src/base_face.cpp
    ${PROJECT_SOURCE_DIR}/processing/src/animation.cpp)
  target_include_directories(reader_sanitizer_tests PRIVATE ${PROJECT_SOURCE_DIR}/processing/include
                             ${PROJECT_BINARY_DIR}/processing/generated ${_t}/storage ${PROJECT_SOURCE_DIR}/storage/fuzz)
  target_link_libraries(reader_sanitizer_tests PRIVATE facestation::core facestation::storage nlohmann_json::nlohmann_json
                        GTest::gtest GTest::gtest_main Threads::Threads)
  facestation_warnings(reader_sanitizer_tests)
endif()
