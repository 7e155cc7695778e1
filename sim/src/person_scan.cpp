// scan_person(): person -> target -> placed in front of the scanner -> simulated scan + its truth.
#include "facestation/sim/person_scan.h"

#include "facestation/sim/ict_landmarks.h"
#include "facestation/sim/random.h"

namespace facestation::sim {

PersonScan scan_person(const processing::FaceModel& model, const Person& person, const AlbedoTexture& albedo, Pose pose,
                       int scan_index, const ScannerOptions& scanner, const PersonOptions& people,
                       const FaceMaterialOptions& materials) {
    return scan_person(model, person, albedo, scan_variation(model, person, pose, scan_index, people), scan_index, scanner,
                       materials);
}

PersonScan scan_person(const processing::FaceModel& model, const Person& person, const AlbedoTexture& albedo,
                       const ScanVariation& variation, int scan_index, const ScannerOptions& scanner,
                       const FaceMaterialOptions& materials) {
    validate_scanner_options(scanner);
    const Pose pose = variation.pose;
    PersonScan out;
    out.truth.variation = variation;
    const ScanTarget target = make_face_target(model, person, albedo, out.truth.variation.expression_weights, materials);
    // Placement from the person's neutral, so an expression (an open jaw) does not move the head.
    const Eigen::Isometry3d place =
        place_face(model.evaluate(person.identity_weights, Eigen::VectorXd(), processing::FaceModel::kNarrowFaceVertices), scanner.distance_mm);
    ScannerOptions o = scanner;
    o.seed = derive_seed(derive_seed(scanner.seed, person.seed), seed_index(pose) * 1000 + static_cast<std::uint64_t>(scan_index));
    out.scan = simulate_scan(target, place * out.truth.variation.head_offset, o);
    out.truth.face_vertices = target.V;
    out.truth.model_landmarks = true_landmarks(target.V);
    out.truth.landmarks.resize(48, 3);
    for (int i = 0; i < 48; ++i) out.truth.landmarks.row(i) = out.scan.truth.to_scanner(out.truth.model_landmarks.row(i).transpose()).transpose();
    return out;
}

}  // namespace facestation::sim
