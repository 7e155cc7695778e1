# facestation::capture: placeholder target until its issue lands (see README, Architecture).
add_library(facestation_capture INTERFACE)
add_library(facestation::capture ALIAS facestation_capture)
target_include_directories(facestation_capture INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(facestation_capture INTERFACE facestation::core)
