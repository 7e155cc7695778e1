# facestation::ui: the command-line front end (CLI11). Commands are thin: parse, call the modules, print.
# Each subcommand lives in src/<name>_command.cpp and registers itself (see cli_support.h), so adding a
# command touches no shared file. The library is an OBJECT library so that no registration is dropped
# by the linker. server/ is the web server of `facestation serve`; like the commands it writes faces
# through facestation::faces.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
file(GLOB FACESTATION_UI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/server/src/*.cpp)
add_library(facestation_ui OBJECT ${FACESTATION_UI_SOURCES})
add_library(facestation::ui ALIAS facestation_ui)
target_include_directories(facestation_ui PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include ${CMAKE_CURRENT_SOURCE_DIR}/server/include)
target_link_libraries(facestation_ui
  PUBLIC facestation::core facestation::processing facestation::gltf facestation::photo facestation::sim facestation::storage
         facestation::drivers facestation::capture facestation::faces facestation::fleet CLI11::CLI11 nlohmann_json::nlohmann_json spdlog::spdlog
  PRIVATE PkgConfig::HTTPLIB PkgConfig::SODIUM opencv_core opencv_imgproc opencv_imgcodecs)
# The front end (ui/web) and three.js (.tools/node_modules) are served from the source tree by default.
target_compile_definitions(facestation_ui PRIVATE FACESTATION_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
facestation_warnings(facestation_ui)

add_executable(facestation cli/main.cpp)
target_link_libraries(facestation PRIVATE facestation::ui)
facestation_warnings(facestation)
