facestation_test(processing_tests
  base_face_test.cpp
  face_model_test.cpp
  subdivision_test.cpp
  correspondence_test.cpp
  correspondence_reference_test.cpp
  eval_correspondence_cli_test.cpp
  correspond_cli_test.cpp
  alignment_test.cpp
  scan_mesh_test.cpp
  capture_quality_test.cpp
  alignment_accuracy_test.cpp
  animation_test.cpp
  json_files_test.cpp
  transfer_accuracy_test.cpp
  mesh_render_test.cpp
  nonrigid_refinement_test.cpp
)
target_link_libraries(processing_tests PRIVATE facestation::processing facestation::sim nlohmann_json::nlohmann_json OpenMeshCore OpenMeshTools)
get_target_property(_om_inc OpenMeshCore INTERFACE_INCLUDE_DIRECTORIES)
target_include_directories(processing_tests SYSTEM PRIVATE ${_om_inc})
target_compile_definitions(processing_tests PRIVATE _USE_MATH_DEFINES)
# Offline generator of processing/data/expression_motion.txt (the stable-mask statistic); not a test.
add_executable(expression_motion_tool expression_motion_tool.cpp)
target_link_libraries(expression_motion_tool PRIVATE facestation::processing facestation::sim)
facestation_warnings(expression_motion_tool)
# The photometric refinement of the correspondence: flow and both against the simulator's truth.
facestation_test(refinement_tests photometric_refinement_test.cpp refine_cli_test.cpp)
target_link_libraries(refinement_tests PRIVATE facestation::processing facestation::sim)
# Speech: phoneme tables, timeline, the artificial viseme head (one binary: the head is built once).
facestation_test(speech_tests speech_test.cpp)
target_link_libraries(speech_tests PRIVATE facestation::processing facestation::speech facestation::sim)
# Automatic landmarks: its own binary, so that its trained-model fixture is built only by its tests.
facestation_test(auto_landmarks_tests auto_landmarks_test.cpp)
target_link_libraries(auto_landmarks_tests PRIVATE facestation::photo facestation::sim)
# The photo reconstruction and the .glb export: binaries of their own, as their targets are (dlib, tinygltf).
facestation_test(reconstruction_tests reconstruction_test.cpp)
target_link_libraries(reconstruction_tests PRIVATE facestation::photo facestation::sim)
find_package(TinyGLTF REQUIRED)  # reading exported .glb files back
facestation_test(gltf_export_tests gltf_export_test.cpp)
target_link_libraries(gltf_export_tests PRIVATE facestation::gltf facestation::sim nlohmann_json::nlohmann_json TinyGLTF::TinyGLTF)
# Mesh quality, reliable displacements and deformation transfer: its own binary, small to relink.
facestation_test(face_quality_tests face_quality_test.cpp)
target_link_libraries(face_quality_tests PRIVATE facestation::processing facestation::sim)
