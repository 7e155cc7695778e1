# facestation::capture: the station at work: the enrolment state machine, its events, the station
# that drives it through the devices and the catalogue, processing as catalogue jobs, and the
# automatic landmarks' catalogue glue.
add_library(facestation_capture
  src/enrolment.cpp
  src/events.cpp
  src/station.cpp
  src/processing_jobs.cpp
  src/landmark_models.cpp
)
add_library(facestation::capture ALIAS facestation_capture)
target_include_directories(facestation_capture PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(facestation_capture
  PUBLIC facestation::core facestation::drivers facestation::processing facestation::storage
  PRIVATE Threads::Threads nlohmann_json::nlohmann_json)
facestation_warnings(facestation_capture)
