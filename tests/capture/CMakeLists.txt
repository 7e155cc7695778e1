facestation_test(capture_tests enrolment_test.cpp)
target_link_libraries(capture_tests PRIVATE facestation::capture)
facestation_test(station_tests station_test.cpp)
find_package(SQLite3 REQUIRED)  # the station tests damage a catalogue as a lost WAL would
target_link_libraries(station_tests PRIVATE facestation::storage nlohmann_json::nlohmann_json SQLite::SQLite3)
facestation_test(behaviour_checks_tests behaviour_checks_test.cpp)
target_link_libraries(behaviour_checks_tests PRIVATE facestation::processing facestation::sim)
# Automatic landmarks at the station: `enrol --sim` on a one-pose plan with a small landmarks model.
facestation_test(auto_landmarks_station_tests auto_landmarks_station_test.cpp)
target_link_libraries(auto_landmarks_station_tests PRIVATE facestation::capture facestation::sim nlohmann_json::nlohmann_json)
