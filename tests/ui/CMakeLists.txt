# The ui module's suite: the facestation executable's animation commands, run as users run them.
facestation_test(ui_cli_tests animation_cli_test.cpp)
target_link_libraries(ui_cli_tests PRIVATE facestation::storage nlohmann_json::nlohmann_json)
