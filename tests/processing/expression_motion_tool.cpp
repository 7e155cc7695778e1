// Writes processing/data/expression_motion.txt: for each of the 9,648 corresponded vertices, how far the
// six expressions move the skin under it along the surface normal (RMS over simulated people and the six
// expressions, mm). Rigid alignment weights and masks its vertices by it (pose_alignment.h). Made from the
// simulator's ground truth, offline: nothing reads the truth at run time, only this table.
// Usage: expression_motion_tool OUT.txt [PEOPLE (default 24)]. People are seeds 1000.. (the tests use
// others), scans are held still (a head rest), landmarks are clicked with the operator's 1 mm error.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>

#include "facestation/core/error.h"
#include "facestation/processing/correspondence.h"
#include "facestation/processing/scan_mesh.h"
#include "facestation/processing/surface_query.h"
#include "facestation/sim/person_scan.h"
#include "facestation/sim/simulated_operator.h"

using namespace facestation;
using namespace facestation::processing;

int main(int argc, char** argv) {
    if (argc < 2) {
        std::cerr << "usage: expression_motion_tool OUT.txt [PEOPLE]\n";
        return 2;
    }
    const int people = argc > 2 ? std::atoi(argv[2]) : 24;
    try {
        const FaceModel& model = default_face_model();
        const Triangles faceF = model.triangles_of(FaceModel::kFacePolygons, FaceModel::kFaceVertices);
        const Pose expressions[] = {Pose::kJoy,  Pose::kSadness, Pose::kSurprise,
                                         Pose::kFear, Pose::kAnger,   Pose::kDisgust};
        sim::ScannerOptions scanner;
        scanner.drift_speed_mm_s = 0.3;
        scanner.drift_rotation_deg_s = 0.06;
        Eigen::MatrixXd sum_sq;  // #V x 7: all expressions, then each
        Eigen::VectorXi count;   // people who see the vertex
        for (int p = 0; p < people; ++p) {
            const std::uint64_t seed = 1000u + static_cast<std::uint64_t>(p);
            const sim::Person person = sim::make_person(model, seed);
            const sim::AlbedoTexture albedo = sim::paint_albedo(model, person);
            const sim::PersonScan ns = sim::scan_person(model, person, albedo, Pose::kNeutral, 0, scanner);
            const ScanMesh nm = mesh_from_range_image(ns.scan.scan.range, &ns.scan.scan.colour);
            sim::OperatorOptions clicks;
            clicks.seed = seed;
            const auto nc = correspond(nm.mesh, sim::place_landmarks(nm.mesh, ns.truth.landmarks, clicks).landmarks);
            const Eigen::Index nv = nc.mesh.V.rows();
            if (sum_sq.size() == 0) {
                sum_sq = Eigen::MatrixXd::Zero(nv, 7);
                count = Eigen::VectorXi::Zero(nv);
            }
            // Where each corresponded vertex lies on this person's neutral face (model frame).
            const Positions neutral_face = ns.truth.face_vertices.topRows(FaceModel::kFaceVertices.end);
            const SurfaceQuery face(neutral_face, faceF);
            std::vector<std::optional<SurfacePoint>> at(static_cast<std::size_t>(nv));
            for (Eigen::Index i = 0; i < nv; ++i)
                at[static_cast<std::size_t>(i)] = face.closest_point(ns.scan.truth.to_model(nc.mesh.V.row(i).transpose()), 3.0);
            for (Eigen::Index i = 0; i < nv; ++i) count(i) += at[static_cast<std::size_t>(i)] ? 1 : 0;
            for (int e = 0; e < 6; ++e) {
                const Pose pose = expressions[e];
                const sim::ScanVariation v = sim::scan_variation(model, person, pose, 0);
                const Positions D = sim::person_vertices(model, person, v.expression_weights).topRows(neutral_face.rows()) - neutral_face;
                for (Eigen::Index i = 0; i < nv; ++i) {
                    const auto& s = at[static_cast<std::size_t>(i)];
                    if (!s) continue;
                    const auto tri = faceF.row(s->triangle);
                    const double u = s->barycentric.x(), w = s->barycentric.y();
                    const Eigen::Vector3d d = ((1 - u - w) * D.row(tri(0)) + u * D.row(tri(1)) + w * D.row(tri(2))).transpose();
                    const double normal = s->normal.dot(d);
                    sum_sq(i, 0) += normal * normal / 6.0;
                    sum_sq(i, 1 + e) += normal * normal;
                }
            }
            std::cerr << "person " << p + 1 << " of " << people << "\n";
        }
        std::ofstream out(argv[1]);
        out << "# expression_motion_tool " << people << ": per corresponded vertex (row), RMS normal motion (mm) over "
               "people of: all six expressions, joy, sadness, surprise, fear, anger, disgust\n";
        for (Eigen::Index i = 0; i < sum_sq.rows(); ++i) {
            for (int c = 0; c < 7; ++c) {
                char cell[32];
                std::snprintf(cell, sizeof cell, c < 6 ? "%.2f " : "%.2f\n", count(i) > 0 ? std::sqrt(sum_sq(i, c) / count(i)) : 99.0);
                out << cell;
            }
        }
        if (!out) throw_error(ErrorCode::kIo, std::string("cannot write ") + argv[1]);
    } catch (const Error& e) {
        std::cerr << "expression_motion_tool: " << e.what() << "\n";
        return 1;
    }
    return 0;
}
