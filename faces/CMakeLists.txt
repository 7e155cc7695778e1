# facestation::faces: a catalogue subject as a Face (neutral, uv, texture, poses, provenance), what the
# station makes of faces (transfer, caricature, speech, the viseme set, photo reconstructions' catalogue
# glue), and the one export path from a Face to .glb / .ply / .png / .mp4 that the command line, the web
# server and the demo's figures all use. Between processing (the geometry) and ui (commands, server):
# uses core, processing and storage; never capture, drivers, sim or ui.
# OpenCV's Hershey font and lines for the figures' labels (figure_labels.cpp only).
find_package(OpenCV REQUIRED COMPONENTS core imgproc)
facestation_library(faces
  SOURCES
    src/catalogue_faces.cpp
    src/face_export.cpp
    src/face_edits.cpp
    src/face_parts.cpp
    src/figures.cpp
    src/figure_labels.cpp
    src/speech_face.cpp
    src/viseme_set.cpp
    src/reconstruction_catalogue.cpp
  PUBLIC facestation::core facestation::processing facestation::gltf facestation::photo facestation::speech facestation::storage
  PRIVATE nlohmann_json::nlohmann_json opencv_core opencv_imgproc)
target_include_directories(facestation_faces SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
