# One GoogleTest binary per module (STYLE.md section 7), discovered by ctest. Every folder here with a
# CMakeLists.txt is a module's suite; facestation_test() is the one way to declare a test binary.
include(GoogleTest)
function(facestation_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE FACESTATION_CLI="$<TARGET_FILE:facestation>")
  add_dependencies(${name} facestation)
  facestation_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120)
endfunction()
facestation_add_module_folders(${CMAKE_CURRENT_SOURCE_DIR})
