// Catalogues for the automatic-landmark tests: simulated people scanned and corresponded the
// fast way (sim/reconstruction_data.h, from the true landmarks, not enrolled through the station), each
// stored as a scanned subject with one accepted capture per pose: its landmark set (source and review
// as the test needs) and its level-4 mesh, which is what `model train --kind landmarks` reads. Shared by
// the command and station suites.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "facestation/processing/base_face.h"
#include "facestation/processing/face_model.h"
#include "facestation/sim/reconstruction_data.h"
#include "facestation/storage/catalogue.h"

namespace facestation::testing {

// The scanner of these catalogues: FAST, no drift, a 320-wide colour image (four times faster to render).
inline const sim::ScannerOptions& landmark_test_scanner() {
    static const sim::ScannerOptions options = sim::photo_scanner_options(320);
    return options;
}

inline storage::SubjectId store_landmark_training_person(storage::Catalogue& c, const processing::FaceModel& model, std::uint64_t seed,
                                                         const std::vector<Pose>& poses,
                                                         storage::LandmarkSource source = storage::LandmarkSource::kSimulated,
                                                         storage::LandmarkReview review = storage::LandmarkReview::kNone) {
    Triangles F;
    const auto faces = sim::simulated_training_faces(model, seed, poses, &F, landmark_test_scanner());
    const auto subject = c.registry().add_subject(storage::NewSubject{});
    const auto session = c.records().open_session({subject, "test", "test", storage::SessionMode::kOperator, std::nullopt});
    for (const auto& face : faces) {
        storage::NewCapture nc;
        nc.session = session;
        nc.pose = face.pose;
        nc.verdict = storage::CaptureVerdict::kAccepted;
        const auto id = c.records().add_capture(nc);
        storage::LandmarkSet set;
        set.capture = id;
        set.source = source;
        set.author = "test";
        for (const auto& l : processing::base_face().landmarks) set.names.push_back(l.name);
        set.positions = face.landmarks.rows() == processing::BaseFace::kLandmarkCount ? face.landmarks
                                                                                       : Positions(face.V.topRows(processing::BaseFace::kLandmarkCount));
        set.review = review;
        c.records().add_landmarks(set);
        Mesh mesh;
        mesh.V = face.V;
        mesh.F = F;
        c.records().put_mesh(id, 4, mesh);
    }
    return subject;
}

}  // namespace facestation::testing
