facestation_bench(processing_bench correspondence_bench.cpp face_model_bench.cpp animation_bench.cpp export_bench.cpp
  speech_bench.cpp nonrigid_refinement_bench.cpp reconstruction_bench.cpp auto_landmarks_bench.cpp face_quality_bench.cpp)
target_link_libraries(processing_bench PRIVATE facestation::processing facestation::gltf facestation::photo facestation::speech facestation::sim)
# export_bench.cpp and face_quality_bench.cpp build their faces with the test fixtures (tests/processing).
target_include_directories(processing_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/processing)
# The reconstruction's evaluation table: run by hand (minutes), never by ctest or CI.
add_executable(reconstruction_eval reconstruction_eval.cpp)
target_link_libraries(reconstruction_eval PRIVATE facestation::photo facestation::sim)
facestation_warnings(reconstruction_eval)
# The automatic landmarks' evaluation table: run by hand (minutes), never by ctest or CI.
add_executable(landmarks_eval landmarks_eval.cpp)
target_link_libraries(landmarks_eval PRIVATE facestation::photo facestation::sim)
facestation_warnings(landmarks_eval)
# The face-quality table (folds, filled matrices, deformation transfer): run by hand (minutes), never by ctest or CI.
add_executable(face_quality_eval face_quality_eval.cpp)
target_link_libraries(face_quality_eval PRIVATE facestation::processing facestation::sim)
facestation_warnings(face_quality_eval)
