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

# libFuzzer targets for the mesh readers and the range format, when the compiler is clang (scripts/fuzz
# builds and runs them with the packet fuzzer; corpora in fuzz/corpus/).
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  foreach(_fuzz IN ITEMS "mesh;1" "range_image;2")
    list(GET _fuzz 0 _name)
    list(GET _fuzz 1 _id)
    add_executable(core_${_name}_fuzzer fuzz/reader_fuzzer.cpp src/mesh_io.cpp src/mesh.cpp src/error.cpp src/file_read.cpp
                   src/atomic_file.cpp src/range_image_io.cpp)
    target_include_directories(core_${_name}_fuzzer PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
    target_link_libraries(core_${_name}_fuzzer PRIVATE Eigen3::Eigen)
    target_compile_definitions(core_${_name}_fuzzer PRIVATE FACESTATION_FUZZ_TARGET=${_id})
    target_compile_options(core_${_name}_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(core_${_name}_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
  endforeach()
endif()
