// The reconstruction's evaluation table, run by hand outside CI (minutes): models
// trained on 10, 30 and 100 simulated people x 7 poses (scanned and corresponded directly with the
// pipeline), tested on people outside every training set; per-vertex error (mm) against the true
// neutral geometry after rigid alignment, for the mean face, the paper's texture-PCA method and the
// landmark fit, at operator click errors of 0, 1, 2 and 4 px; per face region at 1 px.
//
//   build/bench/processing/reconstruction_eval [--sizes 10,30,100] [--clicks 0,1,2,4] [--held-out 10] [--colour-width 640]
//
// Prints a Markdown table on stdout and timings on stderr.
#include <chrono>
#include <cstdio>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "facestation/core/stats.h"
#include "facestation/processing/face_model.h"
#include "facestation/processing/face_regions.h"
#include "facestation/processing/reconstruction.h"
#include "facestation/processing/rigid_alignment.h"
#include "facestation/sim/reconstruction_data.h"

using namespace facestation;

namespace {

std::vector<double> parse_list(const std::string& s) {
    std::vector<double> out;
    std::stringstream ss(s);
    std::string item;
    while (std::getline(ss, item, ',')) out.push_back(std::stod(item));
    return out;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Per-vertex errors after rigid alignment.
std::vector<double> errors(const Positions& estimate, const Positions& truth) {
    const Eigen::Isometry3d T = processing::rigid_fit(estimate, truth);
    const Positions a = (estimate * T.linear().transpose()).rowwise() + T.translation().transpose();
    const Eigen::VectorXd e = (a - truth).rowwise().norm();
    return std::vector<double>(e.data(), e.data() + e.size());
}

}  // namespace

int main(int argc, char** argv) {
    std::vector<double> sizes{10, 30, 100}, clicks{0, 1, 2, 4};
    int held_out = 10;
    int colour_width = 640;
    for (int i = 1; i + 1 < argc; i += 2) {
        const std::string a = argv[i];
        if (a == "--sizes") sizes = parse_list(argv[i + 1]);
        else if (a == "--clicks") clicks = parse_list(argv[i + 1]);
        else if (a == "--held-out") held_out = std::stoi(argv[i + 1]);
        else if (a == "--colour-width") colour_width = std::stoi(argv[i + 1]);
        else {
            std::cerr << "usage: reconstruction_eval [--sizes 10,30,100] [--clicks 0,1,2,4] [--held-out N] [--colour-width 640]\n";
            return 2;
        }
    }
    const auto& face_model = processing::default_face_model();
    const auto scanner = sim::photo_scanner_options(colour_width);
    const int max_size = static_cast<int>(*std::max_element(sizes.begin(), sizes.end()));
    auto t0 = std::chrono::steady_clock::now();
    std::vector<processing::TrainingFace> faces;
    Triangles F;
    for (int p = 0; p < max_size; ++p) {
        auto person = sim::simulated_training_faces(face_model, 20000 + static_cast<std::uint64_t>(p), sim::paper_poses(), &F, scanner);
        faces.insert(faces.end(), person.begin(), person.end());
        if ((p + 1) % 10 == 0) std::cerr << "scanned " << p + 1 << " training people, " << seconds_since(t0) << " s\n";
    }
    std::vector<sim::SimulatedPhoto> photos;
    for (int i = 0; i < held_out; ++i) photos.push_back(sim::simulated_photo(face_model, 30000 + static_cast<std::uint64_t>(i), 0, scanner));
    std::cerr << "data: " << seconds_since(t0) << " s\n";

    const auto& regions = processing::vertex_regions(4);
    std::printf("| people (faces) | method | click px | mean mm | p95 mm |\n|---|---|---|---|---|\n");
    std::vector<std::string> region_rows;
    for (double size : sizes) {
        const std::vector<processing::TrainingFace> subset(faces.begin(), faces.begin() + static_cast<long>(size) * 7);
        t0 = std::chrono::steady_clock::now();
        const auto model = processing::train_reconstruction_model(subset, F);
        std::cerr << "trained on " << subset.size() << " faces in " << seconds_since(t0) << " s (prior weight " << model.prior_weight
                  << ", ridge " << model.regression_ridge << ")\n";
        std::vector<double> mean_face;
        for (const auto& ph : photos) {
            const auto e = errors(model.mean_shape(), ph.truth);
            mean_face.insert(mean_face.end(), e.begin(), e.end());
        }
        const auto mf = summarise(mean_face);
        std::printf("| %d (%zu) | mean face | - | %.2f | %.2f |\n", static_cast<int>(size), subset.size(), mf.mean, mf.p95);
        for (auto method : {processing::ReconstructionMethod::kTexturePca, processing::ReconstructionMethod::kLandmarkFit}) {
            for (double click : clicks) {
                std::vector<double> all;
                std::vector<std::vector<double>> per_region(processing::kFaceRegionCount);
                double seconds = 0;
                for (std::size_t i = 0; i < photos.size(); ++i) {
                    const auto lm = sim::operator_clicks_2d(photos[i].exact, click, 100 + i);
                    processing::ReconstructionOptions o;
                    o.method = method;
                    o.texture = false;
                    const auto t1 = std::chrono::steady_clock::now();
                    const auto r = processing::reconstruct_face(model, photos[i].photo, lm, o);
                    seconds += seconds_since(t1);
                    const auto e = errors(r.mesh.V, photos[i].truth);
                    all.insert(all.end(), e.begin(), e.end());
                    for (std::size_t v = 0; v < e.size(); ++v) per_region[static_cast<std::size_t>(regions[v])].push_back(e[v]);
                }
                const auto s = summarise(all);
                std::printf("| %d (%zu) | %s | %g | %.2f | %.2f |\n", static_cast<int>(size), subset.size(),
                            processing::method_name(method).c_str(), click, s.mean, s.p95);
                std::cerr << processing::method_name(method) << " " << 1000 * seconds / static_cast<double>(photos.size()) << " ms per photo\n";
                if (click == 1) {
                    std::ostringstream row;
                    row << "| " << static_cast<int>(size) << " | " << processing::method_name(method);
                    for (const auto& rv : per_region) {
                        char buf[32];
                        std::snprintf(buf, sizeof buf, " | %.2f", summarise(rv).mean);
                        row << buf;
                    }
                    region_rows.push_back(row.str() + " |");
                }
            }
        }
        std::vector<std::vector<double>> per_region(processing::kFaceRegionCount);
        for (const auto& ph : photos) {
            const auto e = errors(model.mean_shape(), ph.truth);
            for (std::size_t v = 0; v < e.size(); ++v) per_region[static_cast<std::size_t>(regions[v])].push_back(e[v]);
        }
        std::ostringstream row;
        row << "| " << static_cast<int>(size) << " | mean face";
        for (const auto& rv : per_region) {
            char buf[32];
            std::snprintf(buf, sizeof buf, " | %.2f", summarise(rv).mean);
            row << buf;
        }
        region_rows.push_back(row.str() + " |");
        std::fflush(stdout);
    }
    std::printf("\nPer region, mean mm at 1 px click error:\n\n| people | method");
    for (int r = 0; r < processing::kFaceRegionCount; ++r)
        std::printf(" | %s", std::string(processing::face_region_name(static_cast<processing::FaceRegion>(r))).c_str());
    std::printf(" |\n|---|---");
    for (int r = 0; r < processing::kFaceRegionCount; ++r) std::printf("|---");
    std::printf("|\n");
    for (const auto& row : region_rows) std::printf("%s\n", row.c_str());
    return 0;
}
