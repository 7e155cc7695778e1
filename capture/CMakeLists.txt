# facestation::capture: the station at work: the enrolment state machine, its events, the station
# that drives it through the devices and the catalogue, processing as catalogue jobs, and the
# automatic landmarks' catalogue glue.
facestation_library(capture
  SOURCES
    src/enrolment.cpp
    src/events.cpp
    src/station.cpp
    src/processing_jobs.cpp
    src/landmark_models.cpp
  PUBLIC facestation::core facestation::drivers facestation::processing facestation::photo facestation::storage
  PRIVATE Threads::Threads nlohmann_json::nlohmann_json)
