# facestation::sim: the simulator (people, scanner physics, lamps, camera, ground truth) that sits
# behind the device bytes. Every src/*.cpp belongs to the library.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)  # PNG writing (image_io.cpp) only
file(GLOB FACESTATION_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
facestation_library(sim
  SOURCES
    ${FACESTATION_SIM_SOURCES}
  PUBLIC facestation::core facestation::processing
  PRIVATE embree nlohmann_json::nlohmann_json Threads::Threads opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(facestation_sim SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
