# The faces module's suite: catalogue subjects loaded as Faces from a real SQLite catalogue and file
# store, the one export path written to real files, and eyes and an inner mouth on simulated people.
facestation_test(faces_tests catalogue_faces_test.cpp face_export_test.cpp face_parts_test.cpp)
target_link_libraries(faces_tests PRIVATE facestation::faces facestation::storage facestation::processing facestation::sim nlohmann_json::nlohmann_json)
