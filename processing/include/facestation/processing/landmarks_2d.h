// 2D landmarks on a frontal photo: the pixel positions of the base-face landmarks that can be seen,
// as the operator (or the simulated operator, or dlib's 68-point predictor) places them. The file:
//   {"image":{"width":640,"height":480},"source":"manual",
//    "landmarks":[{"name":"nose_tip","x":321.5,"y":250.0,"visible":true,"contour":false}, ...]}
// Pixel coordinates have (0, 0) at the centre of the top-left pixel, x to the right, y down. Landmarks
// not listed count as not visible. "contour" marks a point on the face's outline (a detector's jaw
// line) rather than on a fixed facial point, so the fit may slide it along the jaw (reconstruction.h).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

namespace facestation::processing {

using Pixels = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;  // #P x 2 (x, y) pixels

struct Landmarks2D {
    int image_width = 0;
    int image_height = 0;
    std::string source = "manual";  // "manual", "auto" (a detector) or "simulated"
    Pixels points = Pixels::Zero(48, 2);   // 48 x 2, base-face order; meaningless where not visible
    std::vector<char> visible = std::vector<char>(48, 0);
    std::vector<char> contour = std::vector<char>(48, 0);

    int visible_count() const;
};

// Parses the file text. Throws Error(kCorrupt) for malformed JSON and Error(kInvalidArgument) naming the
// landmark for an unknown or duplicated name, a non-finite position, a visible landmark outside the
// image, a missing or non-positive image size, or an unknown source.
Landmarks2D parse_landmarks_2d(const std::string& json_text, const std::string& source_name);
// Reads and parses a file; also Error(kNotFound) when it is missing.
Landmarks2D read_landmarks_2d(const std::filesystem::path& path);
// The file text (visible landmarks only).
std::string format_landmarks_2d(const Landmarks2D& landmarks);

}  // namespace facestation::processing
