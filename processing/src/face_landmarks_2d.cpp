// dlib's face detector and 68-point predictor behind face_landmarks_2d.h.
#include "facestation/processing/face_landmarks_2d.h"

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/image_transforms.h>

#include <map>
#include <mutex>

#include "facestation/core/error.h"
#include "facestation/processing/base_face.h"

namespace facestation::processing {

namespace {

// Base landmark name -> iBUG point (the MPEG-4 / Multi-PIE correspondence, and sim/src/ict_landmarks.cpp,
// which pins the
// same Multi-PIE points on the ICT model).
const std::map<std::string, int>& ibug_table() {
    static const std::map<std::string, int> t{
        {"chin", 8},          {"jaw_chin_l", 10},     {"jaw_chin_r", 6},
        {"lip_inner_corner_r", 60}, {"lip_inner_upper_r", 61}, {"lip_inner_upper_mid", 62}, {"lip_inner_upper_l", 63},
        {"lip_inner_corner_l", 64}, {"lip_inner_lower_l", 65}, {"lip_inner_lower_mid", 66}, {"lip_inner_lower_r", 67},
        {"brow_outer_r", 17}, {"brow_middle_r", 19}, {"brow_inner_r", 21}, {"brow_inner_l", 22}, {"brow_middle_l", 24}, {"brow_outer_l", 26},
        {"eye_outer_corner_r", 36}, {"eye_upper_lid_r", 37}, {"eye_inner_corner_r", 39}, {"eye_lower_lid_r", 41},
        {"eye_inner_corner_l", 42}, {"eye_upper_lid_l", 44}, {"eye_outer_corner_l", 45}, {"eye_lower_lid_l", 46},
        {"nose_bridge", 27}, {"nose_tip", 30}, {"nose_ala_r", 31}, {"subnasale", 33}, {"nose_ala_l", 35},
        {"lip_outer_upper_r", 49}, {"lip_outer_upper_l", 53}, {"lip_outer_lower_l", 55}, {"lip_outer_lower_r", 59},
        {"lip_outer_lower_mid", 57}};
    return t;
}

struct Detector {
    dlib::frontal_face_detector detector = dlib::get_frontal_face_detector();
    dlib::shape_predictor predictor;
};

Detector& detector_for(const std::filesystem::path& path) {
    static std::mutex mutex;
    static std::map<std::string, std::unique_ptr<Detector>> loaded;
    std::lock_guard lock(mutex);
    auto& d = loaded[path.string()];
    if (!d) {
        std::error_code ec;
        if (!std::filesystem::is_regular_file(path, ec))
            throw_error(ErrorCode::kNotFound, path.string() + ": dlib's 68-point predictor is missing (Debian package libdlib-data)");
        auto fresh = std::make_unique<Detector>();
        try {
            dlib::deserialize(path.string()) >> fresh->predictor;
        } catch (const std::exception& e) {
            throw_error(ErrorCode::kCorrupt, path.string() + ": not a dlib shape predictor (" + e.what() + ")");
        }
        d = std::move(fresh);
    }
    return *d;
}

}  // namespace

const std::array<int, 48>& ibug_point_of_landmark() {
    static const std::array<int, 48> table = [] {
        std::array<int, 48> t{};
        t.fill(-1);
        const auto& face = base_face();
        for (const auto& [name, point] : ibug_table()) t[static_cast<std::size_t>(*face.index_of(name))] = point;
        return t;
    }();
    return table;
}

Landmarks2D landmarks_from_ibug68(const Pixels& points68, int width, int height) {
    if (points68.rows() != 68) throw_error(ErrorCode::kInvalidArgument, "landmarks_from_ibug68: needs 68 points");
    Landmarks2D out;
    out.image_width = width;
    out.image_height = height;
    out.source = "auto";
    const auto& table = ibug_point_of_landmark();
    const auto& face = base_face();
    for (int l = 0; l < BaseFace::kLandmarkCount; ++l) {
        const int p = table[static_cast<std::size_t>(l)];
        if (p < 0) continue;
        out.points(l, 0) = std::clamp(points68(p, 0), 0.0, width - 1.0);
        out.points(l, 1) = std::clamp(points68(p, 1), 0.0, height - 1.0);
        out.visible[static_cast<std::size_t>(l)] = 1;
        // dlib's jaw points 0-16 follow the outline, not fixed facial points.
        out.contour[static_cast<std::size_t>(l)] = p <= 16 && face.landmarks[static_cast<std::size_t>(l)].name != "chin" ? 1 : 0;
    }
    return out;
}

DetectedLandmarks detect_landmarks_2d(const ColourImage& photo, const std::filesystem::path& predictor) {
    if (photo.width < 32 || photo.height < 32 || photo.rgb.size() != static_cast<std::size_t>(photo.width) * photo.height * 3)
        throw_error(ErrorCode::kInvalidArgument, "face detection: the image is too small or inconsistent");
    Detector& d = detector_for(predictor);
    dlib::matrix<dlib::rgb_pixel> img(photo.height, photo.width);
    for (int r = 0; r < photo.height; ++r)
        for (int c = 0; c < photo.width; ++c) {
            const std::size_t i = (static_cast<std::size_t>(r) * static_cast<std::size_t>(photo.width) + static_cast<std::size_t>(c)) * 3;
            img(r, c) = dlib::rgb_pixel(photo.rgb[i], photo.rgb[i + 1], photo.rgb[i + 2]);
        }
    std::vector<dlib::rectangle> faces;
    double scale = 1.0;
    {
        // The detector itself is not thread-safe; one photo at a time.
        static std::mutex mutex;
        std::lock_guard lock(mutex);
        faces = d.detector(img);
        if (faces.empty() && photo.width * photo.height < 1500 * 1500) {
            // Small faces (under about 80 pixels) are found after one doubling of the image.
            dlib::pyramid_up(img);
            scale = 0.5;
            faces = d.detector(img);
        }
    }
    if (faces.empty()) throw_error(ErrorCode::kNotFound, "no face found in the photo");
    const auto largest = *std::max_element(faces.begin(), faces.end(), [](const auto& a, const auto& b) { return a.area() < b.area(); });
    const dlib::full_object_detection shape = d.predictor(img, largest);
    DetectedLandmarks out;
    out.faces_found = static_cast<int>(faces.size());
    out.box_width_px = static_cast<double>(largest.width()) * scale;
    out.points68.resize(68, 2);
    for (unsigned k = 0; k < 68 && k < shape.num_parts(); ++k) {
        // dlib's coordinates are pixel indices, as ours (pixel centres at integers).
        out.points68(k, 0) = static_cast<double>(shape.part(k).x()) * scale;
        out.points68(k, 1) = static_cast<double>(shape.part(k).y()) * scale;
    }
    out.landmarks = landmarks_from_ibug68(out.points68, photo.width, photo.height);
    return out;
}

}  // namespace facestation::processing
