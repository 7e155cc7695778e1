// A 9,648-vertex face with displacement matrices for the export tests: the 48 true landmarks of the ICT
// model's neutral face and of seven of its expression shapes, refined by the paper's four subdivision
// steps (two linear, two Loop) without projection. Subdivision is linear in the positions, so each
// pose's displacement matrix is the refined landmark displacements: smooth, face-shaped and sized like
// real ones (mm), which is all the exporters need.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "facestation/processing/base_face.h"
#include "facestation/processing/face_model.h"
#include "facestation/processing/subdivision.h"
#include "facestation/sim/ict_landmarks.h"

namespace facestation::testing {

struct ExportFace {
    Mesh neutral;                                          // 9,648 vertices, mm, model frame
    std::vector<std::pair<std::string, Positions>> poses;  // 7 displacement matrices, 9,648 x 3 mm
};

inline ExportFace make_export_face(const processing::FaceModel& model) {
    using processing::SubdivisionScheme;
    const SubdivisionScheme schedule[] = {SubdivisionScheme::kLinear, SubdivisionScheme::kLinear,
                                          SubdivisionScheme::kLoop, SubdivisionScheme::kLoop};
    Triangles F = processing::base_face().triangles;
    Eigen::SparseMatrix<double, Eigen::RowMajor> S;  // 9,648 x 48 after the loop
    Eigen::Index n = processing::BaseFace::kLandmarkCount;
    for (const auto scheme : schedule) {
        auto step = processing::subdivision_stencil(F, n, scheme);
        S = S.rows() == 0 ? step.S : Eigen::SparseMatrix<double, Eigen::RowMajor>(step.S * S);
        F = step.F;
        n = step.S.rows();
    }
    ExportFace face;
    const Positions L0 = sim::true_landmarks(model.neutral);
    face.neutral.V = S * L0;
    face.neutral.F = F;
    for (const char* name : {"jawOpen", "mouthSmile_L", "mouthSmile_R", "browInnerUp_L", "browInnerUp_R",
                             "mouthFunnel", "cheekPuff_L"}) {
        const auto j = model.expression_index(name);
        if (!j) continue;  // the caller checks that seven were found
        Eigen::VectorXd b = Eigen::VectorXd::Zero(model.expression_count());
        b[*j] = 1.0;
        const Positions L = sim::true_landmarks(model.evaluate(Eigen::VectorXd(), b));
        face.poses.emplace_back(name, Positions(S * (L - L0)));
    }
    return face;
}

}  // namespace facestation::testing
