# facestation::drivers: placeholder target until its issue lands (see README, Architecture).
add_library(facestation_drivers INTERFACE)
add_library(facestation::drivers ALIAS facestation_drivers)
target_include_directories(facestation_drivers INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(facestation_drivers INTERFACE facestation::core)
