// Simulated training faces and photos with truth for the reconstruction (reconstruction_data.h).
#include "facestation/sim/reconstruction_data.h"

#include <algorithm>
#include <random>

#include "facestation/processing/correspondence.h"
#include "facestation/sim/albedo.h"
#include "facestation/sim/person.h"
#include "facestation/sim/person_scan.h"
#include "facestation/sim/simulated_operator.h"

namespace facestation::sim {

ScannerOptions photo_scanner_options(int colour_width) {
    ScannerOptions o;
    o.colour_width = colour_width;
    o.colour_height = colour_width * 3 / 4;
    o.mode = ScanMode::kFast;
    o.drift_speed_mm_s = 0.0;
    o.drift_rotation_deg_s = 0.0;
    return o;
}

processing::PinholeCamera colour_camera(const ScannerOptions& o) {
    const double f = focal_length_mm(o.lens);
    const double image_distance = f * o.distance_mm / (o.distance_mm - f);  // as simulate_scan focuses
    const double pitch = o.sensor_width_mm / o.colour_width;
    return processing::PinholeCamera{o.colour_width, o.colour_height, image_distance / pitch, 0.5 * o.colour_width - 0.5,
                                     0.5 * o.colour_height - 0.5};
}

namespace {

// A painted texture no finer than the photo needs (painting dominates for small photos).
AlbedoOptions albedo_for(const ScannerOptions& scanner) {
    AlbedoOptions a;
    if (scanner.colour_width < 640) a.face_size = 512, a.head_size = 256;
    return a;
}

processing::TrainingFace training_face(const processing::FaceModel& model, const Person& person, const AlbedoTexture& albedo,
                                       std::uint64_t seed, Pose pose, int scan_index, Triangles* F, const ScannerOptions& scanner) {
    ScannerOptions o = scanner;
    o.seed = seed * 131 + seed_index(pose) * 7 + static_cast<std::uint64_t>(scan_index);
    const PersonScan scan = scan_person(model, person, albedo, pose, scan_index, o);
    // The landmarks as a careful operator clicks them: on the scan's surface (a grazing cheek edge may
    // have dropped out a few millimetres from the true point).
    OperatorOptions careful;
    careful.click_sigma_mm = 0.0;
    const Positions landmarks = place_landmarks(scan.scan.scan.raw, scan.truth.landmarks, careful).landmarks;
    const auto result = processing::correspond(scan.scan.scan.raw, landmarks);
    processing::TrainingFace face;
    face.subject = person.id;
    face.pose = std::string(pose_name(pose));
    face.V = result.mesh.V;
    face.photo = scan.scan.scan.colour;
    face.pixels = processing::registered_pixels(scan.scan.scan.raw, face.V, face.photo.width, face.photo.height);
    face.landmarks = landmarks;
    if (F) *F = result.mesh.F;
    return face;
}

}  // namespace

const std::vector<Pose>& paper_poses() {
    static const std::vector<Pose> poses{Pose::kNeutral, Pose::kJoy, Pose::kSadness, Pose::kSurprise, Pose::kFear, Pose::kAnger, Pose::kDisgust};
    return poses;
}

processing::TrainingFace simulated_training_face(const processing::FaceModel& model, std::uint64_t seed, Pose pose, int scan_index,
                                                 Triangles* F, const ScannerOptions& scanner) {
    const Person person = make_person(model, seed);
    return training_face(model, person, paint_albedo(model, person, albedo_for(scanner)), seed, pose, scan_index, F, scanner);
}

std::vector<processing::TrainingFace> simulated_training_faces(const processing::FaceModel& model, std::uint64_t seed,
                                                               const std::vector<Pose>& poses, Triangles* F, const ScannerOptions& scanner) {
    const Person person = make_person(model, seed);
    const AlbedoTexture albedo = paint_albedo(model, person, albedo_for(scanner));
    std::vector<processing::TrainingFace> out;
    for (Pose pose : poses) out.push_back(training_face(model, person, albedo, seed, pose, 0, F, scanner));
    return out;
}

SimulatedPhoto simulated_photo(const processing::FaceModel& model, std::uint64_t seed, int scan_index, const ScannerOptions& scanner) {
    const Person person = make_person(model, seed);
    const AlbedoTexture albedo = paint_albedo(model, person, albedo_for(scanner));
    ScannerOptions o = scanner;
    o.seed = seed * 977 + static_cast<std::uint64_t>(scan_index) + 5;
    const PersonScan scan = scan_person(model, person, albedo, Pose::kNeutral, scan_index, o);
    SimulatedPhoto out;
    out.subject = person.id;
    out.photo = scan.scan.scan.colour;
    out.camera = colour_camera(o);
    out.exact.image_width = out.photo.width;
    out.exact.image_height = out.photo.height;
    out.exact.source = "simulated";
    for (int l = 0; l < 48; ++l) {
        out.exact.points.row(l) = out.camera.project(scan.truth.landmarks.row(l).transpose()).transpose();
        out.exact.visible[static_cast<std::size_t>(l)] = 1;
    }
    // The truth: the true neutral surface (face area of the model, no scanner) in correspondence.
    Mesh surface;
    surface.V = scan.truth.face_vertices.topRows(processing::FaceModel::kFaceVertices.end);
    Eigen::Index n = 0;
    while (n < model.triangles.rows() && model.triangle_polygon[static_cast<std::size_t>(n)] < processing::FaceModel::kFacePolygons.end) ++n;
    surface.F = model.triangles.topRows(n);
    out.truth = processing::correspond(surface, scan.truth.model_landmarks).mesh.V;
    return out;
}

processing::Landmarks2D operator_clicks_2d(const processing::Landmarks2D& exact, double sigma_px, std::uint64_t seed) {
    processing::Landmarks2D out = exact;
    out.source = "simulated";
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> noise(0.0, std::max(0.0, sigma_px));
    for (Eigen::Index l = 0; l < out.points.rows(); ++l) {
        if (sigma_px > 0) {
            out.points(l, 0) += noise(rng);
            out.points(l, 1) += noise(rng);
        }
        out.points(l, 0) = std::clamp(out.points(l, 0), 0.0, out.image_width - 1.0);
        out.points(l, 1) = std::clamp(out.points(l, 1), 0.0, out.image_height - 1.0);
    }
    return out;
}

}  // namespace facestation::sim
