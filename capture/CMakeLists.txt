# facestation::capture: the enrolment workflow (state machine now; devices, quality checks and the
# catalogue join it in issue 6).
add_library(facestation_capture src/enrolment.cpp)
add_library(facestation::capture ALIAS facestation_capture)
target_include_directories(facestation_capture PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(facestation_capture
  PUBLIC facestation::core facestation::drivers facestation::processing facestation::storage nlohmann_json::nlohmann_json)
facestation_warnings(facestation_capture)
