facestation_bench(processing_bench correspondence_bench.cpp face_model_bench.cpp animation_bench.cpp export_bench.cpp
  speech_bench.cpp nonrigid_refinement_bench.cpp reconstruction_bench.cpp auto_landmarks_bench.cpp)
target_link_libraries(processing_bench PRIVATE facestation::processing facestation::speech facestation::sim)
# export_bench.cpp builds its face with the test fixture (tests/processing/export_face.h).
target_include_directories(processing_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/processing)
# The reconstruction's evaluation table: run by hand (minutes), never by ctest or CI.
add_executable(reconstruction_eval reconstruction_eval.cpp)
target_link_libraries(reconstruction_eval PRIVATE facestation::processing facestation::sim)
facestation_warnings(reconstruction_eval)
# The automatic landmarks' evaluation table: run by hand (minutes), never by ctest or CI.
add_executable(landmarks_eval landmarks_eval.cpp)
target_link_libraries(landmarks_eval PRIVATE facestation::processing facestation::sim)
facestation_warnings(landmarks_eval)
