# facestation::sim: the simulator (people, scanner physics, lamps, camera, ground truth) that sits
# behind the device bytes. Every src/*.cpp belongs to the library.
file(GLOB FACESTATION_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(facestation_sim ${FACESTATION_SIM_SOURCES})
add_library(facestation::sim ALIAS facestation_sim)
target_include_directories(facestation_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(facestation_sim PUBLIC facestation::core facestation::processing
  PRIVATE embree nlohmann_json::nlohmann_json Threads::Threads)
facestation_warnings(facestation_sim)
