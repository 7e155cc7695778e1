# facestation::core: the shared vocabulary every module may use (errors, mesh value types, mesh files).
add_library(facestation_core
  src/error.cpp
  src/mesh.cpp
  src/mesh_io.cpp
  src/atomic_file.cpp
  src/file_read.cpp
  src/stats.cpp
  src/range_image.cpp
  src/range_image_io.cpp
  src/image_io.cpp
  src/video_writer.cpp
  src/pose.cpp
  src/file_role.cpp
)
# OpenCV's codecs for PNG (image_io.cpp only; kept out of the headers).
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(facestation::core ALIAS facestation_core)
target_include_directories(facestation_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(facestation_core PUBLIC Eigen3::Eigen PRIVATE opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(facestation_core SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
facestation_warnings(facestation_core)
