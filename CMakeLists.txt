# FaceStation: a 3D face capture station (scanner, lamps, camera) and its processing, after the
# SIBGRAPI 2010 method: 48 landmarks -> 74-triangle base mesh -> subdivision with projection ->
# displacement matrices. One library per top-level folder; dependencies point inward (see README).
cmake_minimum_required(VERSION 3.25)
# C as well as C++: PCL pulls in VTK, whose config needs MPI::MPI_C (Debian 12 packaging).
project(facestation VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

option(FACESTATION_BUILD_TESTS "Build the GoogleTest suites" ON)
option(FACESTATION_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
# AddressSanitizer and UndefinedBehaviorSanitizer on everything built, any finding fatal; for the
# sanitizer build of the file readers' tests (scripts/sanitize builds only those, into build-asan/).
option(FACESTATION_SANITIZE "Build with -fsanitize=address,undefined (tests/sanitize)" OFF)
if(FACESTATION_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined -fno-sanitize-recover=all)
endif()

# Every dependency comes from a Debian 12 package (scripts/setup installs them).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMesh REQUIRED)
find_package(embree 3 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

# Warnings as errors on project code only: helper for every target we define.
function(facestation_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Werror)
endfunction()

# One module's library: facestation_<name> with the alias facestation::<name>, its include/ folder public,
# its links, and the warnings. capture, faces, storage, fleet, sim and drivers use it; core, processing
# and ui still spell the same steps out (their extra targets and generated headers).
function(facestation_library name)
  cmake_parse_arguments(PARSE_ARGV 1 _lib "" "" "SOURCES;PUBLIC;PRIVATE")
  add_library(facestation_${name} ${_lib_SOURCES})
  add_library(facestation::${name} ALIAS facestation_${name})
  target_include_directories(facestation_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(facestation_${name} PUBLIC ${_lib_PUBLIC} PRIVATE ${_lib_PRIVATE})
  facestation_warnings(facestation_${name})
endfunction()

# tests/ and bench/ hold one folder per module; every such folder with a CMakeLists.txt is added.
function(facestation_add_module_folders parent)
  file(GLOB _folders LIST_DIRECTORIES true ${parent}/*)
  foreach(_folder ${_folders})
    if(IS_DIRECTORY ${_folder} AND EXISTS ${_folder}/CMakeLists.txt)
      add_subdirectory(${_folder})
    endif()
  endforeach()
endfunction()

add_subdirectory(core)
add_subdirectory(processing)
add_subdirectory(sim)
add_subdirectory(storage)
add_subdirectory(drivers)
add_subdirectory(capture)
add_subdirectory(faces)
add_subdirectory(fleet)
add_subdirectory(ui)

if(FACESTATION_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(FACESTATION_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
