# Google Benchmark programs, one per module folder; never part of ctest (STYLE.md section 8).
function(facestation_bench name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE benchmark::benchmark)
  facestation_warnings(${name})
endfunction()
facestation_add_module_folders(${CMAKE_CURRENT_SOURCE_DIR})
