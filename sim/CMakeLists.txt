# facestation::sim: the simulator (people, scanner physics, ground truth) behind the device bytes.
add_library(facestation_sim
  src/ict_landmarks.cpp
  src/surface_resampling.cpp
  src/resampled_face.cpp
)
add_library(facestation::sim ALIAS facestation_sim)
target_include_directories(facestation_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(facestation_sim PUBLIC facestation::core facestation::processing
  PRIVATE embree nlohmann_json::nlohmann_json Threads::Threads)
facestation_warnings(facestation_sim)
