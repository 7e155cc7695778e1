# The ui module's suite: the facestation executable's animation commands, run as users run them.
facestation_test(ui_cli_tests animation_cli_test.cpp)
target_link_libraries(ui_cli_tests PRIVATE facestation::storage nlohmann_json::nlohmann_json)
# `facestation speak` and `facestation visemes` (one person enrolled and the viseme set built once).
facestation_test(speak_cli_tests speak_cli_test.cpp)
target_link_libraries(speak_cli_tests PRIVATE facestation::storage nlohmann_json::nlohmann_json)
