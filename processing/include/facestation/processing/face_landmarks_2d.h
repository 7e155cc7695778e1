// Automatic 2D landmarks on a photo with dlib (Debian's libdlib-dev): its HOG frontal face detector and
// the 68-point shape predictor that libdlib-data ships (/usr/share/dlib/shape_predictor_68_face_landmarks.dat,
// CC0 in Debian's copyright file). The 68 points (iBUG / Multi-PIE order) map to the 35 base-face
// landmarks they correspond to (Multi-PIE 68); the jaw points are marked as contour points, since a
// detector puts them on the face's outline. dlib's types stay in src/.
#pragma once

#include <array>
#include <filesystem>

#include "facestation/core/range_image.h"
#include "facestation/processing/landmarks_2d.h"

namespace facestation::processing {

inline constexpr const char* kDlibPredictorPath = "/usr/share/dlib/shape_predictor_68_face_landmarks.dat";

// Base-face landmark id -> 0-based iBUG point, -1 where the 68 points have none (forehead, temples,
// cheeks, the jaw points between chin and ear).
const std::array<int, 48>& ibug_point_of_landmark();

struct DetectedLandmarks {
    Landmarks2D landmarks;   // source "auto"; visible where a 68-point maps
    Pixels points68;         // 68 x 2
    int faces_found = 0;     // faces the detector found (the largest is used)
    double box_width_px = 0; // the used face's detection box
};

// The base-face landmarks from 68 iBUG points (68 x 2) on a width x height image.
Landmarks2D landmarks_from_ibug68(const Pixels& points68, int width, int height);

// Detects faces and places the 68 points on the largest. Throws Error(kNotFound) when the predictor
// file is missing or no face is found; thread-safe (the predictor loads once).
DetectedLandmarks detect_landmarks_2d(const ColourImage& photo, const std::filesystem::path& predictor = kDlibPredictorPath);

}  // namespace facestation::processing
