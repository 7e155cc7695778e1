# The ui module's suite: the facestation executable's animation commands, run as users run them.
facestation_test(ui_cli_tests animation_cli_test.cpp reconstruct_cli_test.cpp)
target_link_libraries(ui_cli_tests PRIVATE facestation::storage facestation::photo facestation::sim nlohmann_json::nlohmann_json)
# `facestation model train --kind landmarks` and `facestation landmarks auto`.
facestation_test(landmarks_auto_cli_tests landmarks_auto_cli_test.cpp)
target_link_libraries(landmarks_auto_cli_tests PRIVATE facestation::storage facestation::processing facestation::sim nlohmann_json::nlohmann_json)
# `facestation speak` and `facestation visemes` (one person enrolled and the viseme set built once).
facestation_test(speak_cli_tests speak_cli_test.cpp)
target_link_libraries(speak_cli_tests PRIVATE facestation::storage nlohmann_json::nlohmann_json)

# The web server's parts without HTTP.
facestation_test(ui_server_tests server_test.cpp)
target_link_libraries(ui_server_tests PRIVATE facestation::ui)

# The station in the browser: node scripts against `facestation serve` on a free loopback
# port; the browser tests drive Debian's Chromium with playwright-core from .tools/ and fail (never
# skip) when either is missing. Screenshots and figures go to <build>/test-artifacts/ui.
find_program(FACESTATION_NODE node)
if(NOT FACESTATION_NODE)
  set(FACESTATION_NODE node)  # the tests then fail with "node not found": scripts/setup installs it
endif()
set(FACESTATION_UI_ARTIFACTS ${CMAKE_BINARY_DIR}/test-artifacts/ui)
foreach(_web_test api_test access_test kiosk_e2e kiosk_screens_e2e console_e2e load_test fleet_e2e)
  add_test(NAME ui_web_${_web_test}
           COMMAND ${FACESTATION_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/e2e/${_web_test}.mjs --cli $<TARGET_FILE:facestation>
                   --out ${FACESTATION_UI_ARTIFACTS})
  set_tests_properties(ui_web_${_web_test} PROPERTIES TIMEOUT 400 LABELS "web")
endforeach()
