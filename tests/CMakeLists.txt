# One GoogleTest binary per module (STYLE.md section 7), discovered by ctest. Every folder here with a
# CMakeLists.txt is a module's suite; facestation_test() is the one way to declare a test binary.
include(GoogleTest)
set(FACESTATION_TESTS_DIR ${CMAKE_CURRENT_SOURCE_DIR})
function(facestation_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest GTest::gtest_main)
  # FACESTATION_CLI: the built executable, located at run time (tests/cli_path.h).
  target_compile_definitions(${name} PRIVATE "FACESTATION_CLI=facestation_test_cli_path()")
  target_compile_options(${name} PRIVATE -include ${FACESTATION_TESTS_DIR}/cli_path.h)
  add_dependencies(${name} facestation)
  facestation_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120)
endfunction()
facestation_add_module_folders(${CMAKE_CURRENT_SOURCE_DIR})
