facestation_test(core_tests mesh_io_test.cpp hostile_files_test.cpp mesh_test.cpp error_test.cpp video_writer_test.cpp file_read_test.cpp)
target_link_libraries(core_tests PRIVATE facestation::core nlohmann_json::nlohmann_json)
