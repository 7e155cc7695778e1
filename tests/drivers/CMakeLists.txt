# The device layer's suite: protocol codecs, command round trips and every fault over the simulated
# bus, hot-plug, lamps, camera, record/replay, the hardware backends without hardware, the CLI.
# Simulated time runs at 1/100 (test_support.h), so the suite takes seconds.
set(DRIVERS_TEST_SOURCES
  scanner_protocol_test.cpp
  scanner_session_test.cpp
  fault_injection_test.cpp
  hotplug_test.cpp
  light_rig_test.cpp
  camera_test.cpp
  hardware_backends_test.cpp
  replay_test.cpp
  frame_source_test.cpp
  devices_cli_test.cpp)
facestation_test(drivers_tests ${DRIVERS_TEST_SOURCES})
target_link_libraries(drivers_tests PRIVATE facestation::drivers nlohmann_json::nlohmann_json)

# The leak check: the endurance test again, in a binary linked with LeakSanitizer (it fails the test
# process at exit on any leak). GCC and clang both ship liblsan.
facestation_test(drivers_leak_tests endurance_test.cpp)
target_link_libraries(drivers_leak_tests PRIVATE facestation::drivers)
target_link_options(drivers_leak_tests PRIVATE -fsanitize=leak)
