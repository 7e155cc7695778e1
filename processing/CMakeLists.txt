# facestation::processing: geometry of the method, independent of devices, SQL and UI.
# OpenMesh and Embree stay in src/ (PRIVATE); only Eigen and core types appear in public headers.

# Compile the base face definition into the library so the binary needs no data path.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/data/base_face.json FACESTATION_BASE_FACE_JSON)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/src/base_face_data.h.in
               ${CMAKE_CURRENT_BINARY_DIR}/generated/base_face_data.h @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS data/base_face.json)
# The expression-motion table (face_regions.h) as a numeric array: '#' lines dropped, spaces to commas.
file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/data/expression_motion.txt _motion_rows REGEX "^[0-9]")
list(JOIN _motion_rows ",\n" FACESTATION_EXPRESSION_MOTION)
string(REPLACE " " ", " FACESTATION_EXPRESSION_MOTION "${FACESTATION_EXPRESSION_MOTION}")
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/src/expression_motion_data.h.in
               ${CMAKE_CURRENT_BINARY_DIR}/generated/expression_motion_data.h @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS data/expression_motion.txt)

# The speech tables (speech.h, visemes.h), compiled in like the base face.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/data/phonemes_en.txt FACESTATION_PHONEMES_EN)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/data/phonemes_pt.txt FACESTATION_PHONEMES_PT)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/data/viseme_recipes.json FACESTATION_VISEME_RECIPES)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/src/speech_data.h.in
               ${CMAKE_CURRENT_BINARY_DIR}/generated/speech_data.h @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS data/phonemes_en.txt data/phonemes_pt.txt data/viseme_recipes.json)

# The geometry's libraries, each for one part: PCL for the PCL ICP that pose alignment can be compared
# with (IcpMethod::kPcl; only the components used, confined to src/rigid_alignment.cpp); OpenCV for the
# lines of the renders (mesh_render.cpp) and DIS optical flow (video; photometric_refinement.cpp);
# CHOLMOD (Debian's SuiteSparse) as the sparse factorisation of the non-rigid refinement and the
# deformation transfer. The export (tinygltf), photos (dlib) and speech (espeak-ng) have targets of
# their own below.
find_package(PCL 1.12 REQUIRED COMPONENTS common kdtree search registration)
# The four libraries themselves, not ${PCL_LIBRARIES}: Debian's PCL appends all of VTK (and with it Qt)
# to that list, which every test and tool would then link although nothing here draws.
set(FACESTATION_PCL_LIBRARIES ${PCL_REGISTRATION_LIBRARY} ${PCL_SEARCH_LIBRARY} ${PCL_KDTREE_LIBRARY} ${PCL_COMMON_LIBRARY})
find_package(OpenCV REQUIRED COMPONENTS core imgproc video)
find_path(FACESTATION_CHOLMOD_INCLUDE cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(FACESTATION_CHOLMOD_LIBRARY cholmod REQUIRED)

add_library(facestation_processing
  src/base_face.cpp
  src/face_model.cpp
  src/surface_query.cpp
  src/subdivision.cpp
  src/correspondence.cpp
  src/landmark_file.cpp
  src/face_regions.cpp
  src/rigid_alignment.cpp
  src/pose_alignment.cpp
  src/scan_mesh.cpp
  src/capture_quality.cpp
  src/pipeline.cpp
  src/animation.cpp
  src/transfer.cpp
  src/mesh_quality.cpp
  src/displacement_fill.cpp
  src/deformation_transfer.cpp
  src/caricature.cpp
  src/mesh_render.cpp
  src/nonrigid_refinement.cpp
  src/photometric_refinement.cpp
  src/pca.cpp
  src/landmarks_2d.cpp
  src/photo_camera.cpp
  src/texture_coordinates.cpp
)
add_library(facestation::processing ALIAS facestation_processing)
target_include_directories(facestation_processing
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(facestation_processing
  PUBLIC facestation::core Eigen3::Eigen
  PRIVATE OpenMeshCore OpenMeshTools embree nlohmann_json::nlohmann_json Threads::Threads
          ${FACESTATION_PCL_LIBRARIES}
          opencv_core opencv_imgproc opencv_video ${FACESTATION_CHOLMOD_LIBRARY})
# OpenMesh's headers trip -Wpedantic/-Wextra; they are system headers to us.
get_target_property(_om_inc OpenMeshCore INTERFACE_INCLUDE_DIRECTORIES)
if(_om_inc)
  target_include_directories(facestation_processing SYSTEM PRIVATE ${_om_inc})
endif()
target_include_directories(facestation_processing SYSTEM PRIVATE ${PCL_INCLUDE_DIRS} ${OpenCV_INCLUDE_DIRS} ${FACESTATION_CHOLMOD_INCLUDE})
target_compile_definitions(facestation_processing PRIVATE _USE_MATH_DEFINES ${PCL_DEFINITIONS})
facestation_warnings(facestation_processing)
# GCC 12 reports a false -Warray-bounds inside Eigen's vectorised Umeyama as PCL instantiates it.
set_source_files_properties(src/rigid_alignment.cpp PROPERTIES COMPILE_OPTIONS "-Wno-array-bounds")

# facestation::gltf: the .glb export (gltf_export.h) with tinygltf (Debian's shared build), so that the
# geometry and its tests do not link it.
find_package(TinyGLTF REQUIRED)
add_library(facestation_gltf src/gltf_export.cpp)
add_library(facestation::gltf ALIAS facestation_gltf)
target_link_libraries(facestation_gltf PUBLIC facestation::processing PRIVATE TinyGLTF::TinyGLTF)
facestation_warnings(facestation_gltf)

# facestation::photo: what needs a face found on a colour image: dlib's 2D landmarks
# (face_landmarks_2d.h), the automatic landmarks they seed and the model those fit (auto_landmarks.h,
# landmark_model.h), and the photo-to-3D reconstruction (reconstruction.h; OpenCV for its texture
# warps and the lip corners). Its own target so that the geometry and its tests do not link dlib; the
# headers sit with processing's, and the camera both share (photo_camera.h) stays in the geometry.
# dlib (libdlib-dev) through its CMake package, not its pkg-config file (whose libraries land before the
# objects on the link line).
find_package(dlib REQUIRED)
add_library(facestation_photo
  src/face_landmarks_2d.cpp
  src/landmark_model.cpp
  src/auto_landmarks.cpp
  src/reconstruction.cpp
)
add_library(facestation::photo ALIAS facestation_photo)
target_link_libraries(facestation_photo PUBLIC facestation::processing PRIVATE opencv_core opencv_imgproc dlib::dlib)
target_include_directories(facestation_photo SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
facestation_warnings(facestation_photo)

# facestation::speech: typed text to phonemes and audio (espeak-ng, Debian libespeak-ng-dev), visemes,
# the coarticulated timeline and the artificial viseme head. Its own target so that the geometry and its
# tests do not link espeak-ng; the headers sit with processing's (speech.h, visemes.h).
find_package(PkgConfig REQUIRED)
pkg_check_modules(ESPEAK_NG REQUIRED IMPORTED_TARGET espeak-ng)
add_library(facestation_speech
  src/speech.cpp
  src/speech_synthesis.cpp
  src/visemes.cpp
)
add_library(facestation::speech ALIAS facestation_speech)
target_include_directories(facestation_speech PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(facestation_speech
  PUBLIC facestation::processing
  PRIVATE PkgConfig::ESPEAK_NG OpenMeshCore OpenMeshTools nlohmann_json::nlohmann_json)
if(_om_inc)
  target_include_directories(facestation_speech SYSTEM PRIVATE ${_om_inc})
endif()
facestation_warnings(facestation_speech)
# libFuzzer targets for the landmark and timeline JSON readers, when the compiler is clang (scripts/fuzz).
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  foreach(_fuzz IN ITEMS "landmarks;3" "timeline;4")
    list(GET _fuzz 0 _name)
    list(GET _fuzz 1 _id)
    add_executable(processing_${_name}_fuzzer fuzz/json_reader_fuzzer.cpp src/landmark_file.cpp src/base_face.cpp src/animation.cpp
                   ${PROJECT_SOURCE_DIR}/core/src/error.cpp ${PROJECT_SOURCE_DIR}/core/src/file_read.cpp
                   ${PROJECT_SOURCE_DIR}/core/src/mesh.cpp)
    target_include_directories(processing_${_name}_fuzzer PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include ${CMAKE_CURRENT_BINARY_DIR}/generated
                               ${PROJECT_SOURCE_DIR}/core/include)
    target_link_libraries(processing_${_name}_fuzzer PRIVATE Eigen3::Eigen nlohmann_json::nlohmann_json)
    target_compile_definitions(processing_${_name}_fuzzer PRIVATE FACESTATION_FUZZ_TARGET=${_id})
    target_compile_options(processing_${_name}_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(processing_${_name}_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
  endforeach()
endif()
