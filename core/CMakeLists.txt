# facestation::core: the shared vocabulary every module may use (errors, mesh value types, mesh files).
add_library(facestation_core
  src/error.cpp
  src/mesh.cpp
  src/mesh_io.cpp
  src/atomic_file.cpp
  src/stats.cpp
  src/range_image.cpp
)
add_library(facestation::core ALIAS facestation_core)
target_include_directories(facestation_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(facestation_core PUBLIC Eigen3::Eigen)
facestation_warnings(facestation_core)
