// make_face_target(): the person's posed vertices, the model's triangles below the render-only
// shells, and a material per triangle from the model's part ranges (the ICT FaceKit's part ranges).
#include "facestation/sim/scan_target.h"

#include <cmath>

namespace facestation::sim {

namespace {

FaceMaterial material_of(int polygon, int first_vertex) {
    if (polygon < 11144) return kSkin;        // face 0-9229, head and neck 9230-11143
    if (polygon < 13226) return kMouth;       // mouth socket
    if (polygon < 14034) return kEyeSocket;   // eye sockets
    if (polygon < 17006) return kMouth;       // gums and tongue
    if (polygon < 21496) return kTeeth;
    // Eyeballs: sclera left 21451-22220, iris left 22221-23020, sclera right 23021-23790, iris right 23791-24590.
    if (first_vertex < 22221 || (first_vertex >= 23021 && first_vertex < 23791)) return kSclera;
    return kIris;
}

}  // namespace

ScanTarget make_face_target(const processing::FaceModel& model, const Person& person, const AlbedoTexture& albedo,
                            const Eigen::VectorXd& expression_weights, const FaceMaterialOptions& o) {
    ScanTarget t;
    t.V = person_vertices(model, person, expression_weights);
    t.texture = &albedo;
    const Appearance& a = person.appearance;
    t.materials.resize(kFaceMaterialCount);
    t.materials[kSkin] = {a.skin, a.skin_laser, o.skin_specular, 25.0, o.skin_noise_factor, 0.0, true};
    t.materials[kSclera] = {{0.72, 0.66, 0.60}, 0.6, 1.0, 60.0, o.skin_noise_factor * o.eye_noise_factor, o.eye_dropout, false};
    t.materials[kIris] = {a.iris, a.iris_laser, 1.0, 60.0, o.skin_noise_factor * o.eye_noise_factor, o.eye_dropout, false};
    t.materials[kPupil] = {{0.01, 0.01, 0.01}, 0.015, 1.0, 60.0, o.skin_noise_factor * o.eye_noise_factor, o.eye_dropout, false};
    t.materials[kMouth] = {{0.30, 0.07, 0.07}, 0.25, 0.2, 30.0, o.skin_noise_factor, 0.0, false};
    t.materials[kTeeth] = {{0.80, 0.76, 0.66}, 0.7, 0.4, 40.0, o.skin_noise_factor, 0.0, false};
    t.materials[kEyeSocket] = {{0.25, 0.10, 0.09}, 0.3, 0.3, 30.0, o.skin_noise_factor, 0.0, false};
    // Pupil centre of each eye: the iris vertices' mean in x and y (eyes look along +z in the model).
    Eigen::Vector2d pupil[2];
    for (int eye = 0; eye < 2; ++eye) {
        const int b = eye == 0 ? 22221 : 23791, e = eye == 0 ? 23021 : 24591;
        pupil[eye] = t.V.middleRows(b, e - b).leftCols<2>().colwise().mean().transpose();
    }
    // The sclera mesh is a closed ball whose front cap stands for the cornea: transparent, so the camera
    // and the laser see the iris through it. Its triangles (within the iris radius, in front of the iris
    // centre) are left out of the target.
    Eigen::Vector3d iris_centre[2];
    for (int eye = 0; eye < 2; ++eye) {
        const int b = eye == 0 ? 22221 : 23791, e = eye == 0 ? 23021 : 24591;
        iris_centre[eye] = t.V.middleRows(b, e - b).colwise().mean().transpose();
    }
    auto cornea = [&](Eigen::Index f) {
        const int v0 = model.triangles(f, 0);
        const bool sclera = (v0 >= 21451 && v0 < 22221) || (v0 >= 23021 && v0 < 23791);
        if (!sclera) return false;
        const Eigen::Vector3d c = (t.V.row(model.triangles(f, 0)) + t.V.row(model.triangles(f, 1)) + t.V.row(model.triangles(f, 2))).transpose() / 3.0;
        const Eigen::Vector3d& ic = iris_centre[v0 < 23021 ? 0 : 1];
        return (c - ic).head<2>().norm() < 6.0 && c.z() > ic.z();
    };
    std::vector<int> rows;
    for (Eigen::Index f = 0; f < model.triangles.rows(); ++f)
        if (model.triangles.row(f).maxCoeff() < kSceneVertices.end && !cornea(f)) rows.push_back(static_cast<int>(f));
    const auto n = static_cast<Eigen::Index>(rows.size());
    t.F.resize(n, 3);
    t.corner_uv.resize(3 * n, 2);
    for (Eigen::Index i = 0; i < n; ++i) {
        const int f = rows[static_cast<std::size_t>(i)];
        t.F.row(i) = model.triangles.row(f);
        for (int k = 0; k < 3; ++k) t.corner_uv.row(3 * i + k) = model.uv.row(model.triangle_uv(f, k));
        const int poly = model.triangle_polygon[static_cast<std::size_t>(f)];
        FaceMaterial m = material_of(poly, model.triangles(f, 0));
        if (m == kIris) {
            const int eye = model.triangles(f, 0) < 23021 ? 0 : 1;
            const Eigen::Vector2d c = (t.V.row(t.F(i, 0)) + t.V.row(t.F(i, 1)) + t.V.row(t.F(i, 2))).leftCols<2>().transpose() / 3.0;
            if ((c - pupil[eye]).norm() < 2.0) m = kPupil;
        }
        t.triangle_id.push_back(f);
        t.material.push_back(m);
        const int face_end = o.narrow_raw_region ? 6560 : 9230;
        t.raw_region.push_back(poly >= face_end && poly < 11144 ? 0 : 1);
    }
    return t;
}

}  // namespace facestation::sim
