// Simulated training sets and held-out scans for the automatic landmarks (landmark_data.h).
#include "facestation/sim/landmark_data.h"

#include "facestation/sim/albedo.h"

namespace facestation::sim {

namespace {
constexpr double kPi = 3.14159265358979323846;
}

std::vector<processing::LandmarkTrainingFace> simulated_landmark_training_set(const processing::FaceModel& model, std::uint64_t first_seed,
                                                                              int count, const std::vector<Pose>& poses,
                                                                              const ScannerOptions& scanner) {
    std::vector<processing::LandmarkTrainingFace> out;
    for (int i = 0; i < count; ++i)
        for (auto& f : simulated_training_faces(model, first_seed + static_cast<std::uint64_t>(i), poses, nullptr, scanner))
            out.push_back({f.subject, f.pose, std::move(f.V)});
    return out;
}

PersonOptions held_out_people() {
    PersonOptions o;
    o.identity_sigma *= 1.5;
    o.field_amplitude *= 2.0;
    return o;
}

LandmarkTestScan simulated_landmark_scan(const processing::FaceModel& model, const Person& person, const AlbedoTexture& albedo, Pose pose,
                                         int scan_index, const ScannerOptions& scanner, const PersonOptions& people, double head_turn_deg) {
    LandmarkTestScan out;
    out.person = person;
    ScanVariation variation = scan_variation(model, person, pose, scan_index, people);
    if (head_turn_deg != 0.0) {
        const Eigen::Vector3d pivot = head_pivot(model);
        const Eigen::Isometry3d turn =
            Eigen::Translation3d(pivot) * Eigen::AngleAxisd(head_turn_deg * kPi / 180.0, Eigen::Vector3d::UnitY()) * Eigen::Translation3d(-pivot);
        variation.head_offset = turn * variation.head_offset;
    }
    ScannerOptions o = scanner;
    o.seed = person.seed * 7919 + seed_index(pose) * 13 + static_cast<std::uint64_t>(scan_index) + 3;
    out.scan = scan_person(model, person, albedo, variation, scan_index, o);
    out.raw = processing::mesh_from_range_image(out.scan.scan.scan.range, &out.scan.scan.scan.colour);
    return out;
}

LandmarkTestScan simulated_landmark_scan(const processing::FaceModel& model, std::uint64_t seed, Pose pose, int scan_index,
                                         const ScannerOptions& scanner, const PersonOptions& people, double head_turn_deg) {
    const Person person = make_person(model, seed, people);
    AlbedoOptions a;
    if (scanner.colour_width < 640) a.face_size = 512, a.head_size = 256;
    return simulated_landmark_scan(model, person, paint_albedo(model, person, a), pose, scan_index, scanner, people, head_turn_deg);
}

}  // namespace facestation::sim
