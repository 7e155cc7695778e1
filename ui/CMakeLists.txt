# facestation::ui: the command-line front end (CLI11). Commands are thin: parse, call the modules, print.
# Each subcommand lives in src/<name>_command.cpp and registers itself (see cli_support.h), so adding a
# command touches no shared file. The library is an OBJECT library so that no registration is dropped
# by the linker.
file(GLOB FACESTATION_UI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(facestation_ui OBJECT ${FACESTATION_UI_SOURCES})
add_library(facestation::ui ALIAS facestation_ui)
target_include_directories(facestation_ui PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(facestation_ui
  PUBLIC facestation::core facestation::processing facestation::sim facestation::storage
         facestation::drivers facestation::capture CLI11::CLI11 nlohmann_json::nlohmann_json spdlog::spdlog)
facestation_warnings(facestation_ui)

add_executable(facestation cli/main.cpp)
target_link_libraries(facestation PRIVATE facestation::ui)
facestation_warnings(facestation)
