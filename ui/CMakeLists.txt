# facestation::ui: the command-line front end (CLI11). Commands are thin: parse, call the modules, print.
add_library(facestation_ui
  src/cli_support.cpp
  src/correspond_command.cpp
)
add_library(facestation::ui ALIAS facestation_ui)
target_include_directories(facestation_ui PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(facestation_ui
  PUBLIC facestation::core facestation::processing facestation::sim facestation::storage
         facestation::capture CLI11::CLI11 nlohmann_json::nlohmann_json
  PRIVATE spdlog::spdlog)
facestation_warnings(facestation_ui)

add_executable(facestation cli/main.cpp)
target_link_libraries(facestation PRIVATE facestation::ui)
facestation_warnings(facestation)
