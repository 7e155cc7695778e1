# facestation::drivers: the device layer. Interfaces in include/, one folder of sources per
# device kind under src/; each device has a hardware backend and a simulated one, chosen at run time
# (device_factory.h). libusb, V4L2 and OpenCV stay in src/ (linked PRIVATE).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
pkg_check_modules(V4L2 REQUIRED IMPORTED_TARGET libv4l2)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)

file(GLOB_RECURSE FACESTATION_DRIVERS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
facestation_library(drivers
  SOURCES
    ${FACESTATION_DRIVERS_SOURCES}
  PUBLIC facestation::core
  PRIVATE facestation::sim PkgConfig::LIBUSB PkgConfig::V4L2 Threads::Threads opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(facestation_drivers SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

# libFuzzer target for the packet decoders (host and device side), when the compiler is clang.
# Build: cmake -DCMAKE_CXX_COMPILER=clang++ ... && ninja drivers_packet_fuzzer;
# run:   drivers_packet_fuzzer -max_total_time=60 drivers/fuzz/corpus
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  add_executable(drivers_packet_fuzzer fuzz/packet_fuzzer.cpp src/scanner/scanner_protocol.cpp
                 src/scan_images.cpp src/lights/enttec_protocol.cpp)
  target_include_directories(drivers_packet_fuzzer PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(drivers_packet_fuzzer PRIVATE facestation::core)
  target_compile_options(drivers_packet_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(drivers_packet_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
endif()
