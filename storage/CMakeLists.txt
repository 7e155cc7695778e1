# facestation::storage: placeholder target until its issue lands (see README, Architecture).
add_library(facestation_storage INTERFACE)
add_library(facestation::storage ALIAS facestation_storage)
target_include_directories(facestation_storage INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(facestation_storage INTERFACE facestation::core)
