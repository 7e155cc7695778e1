// The face-quality evaluation table, run by hand outside CI (minutes): simulated people scanned in all
// eight poses, landmarks clicked by the simulated operator (1 mm), processed by the pipeline (NICP, as
// the station does), and scored against the simulator's truth: per own pose the folded and collapsed
// triangles of the raw matrix, of the filled matrix and of the truth (the true skin motion sampled at the
// corresponded vertices), the matrices' error per region (eyes, nose, mouth, all: mean and p95), and the
// transfer table leave one person out (single-person base and the average of the others) for bounding-
// box transfer of the raw matrices (the station before), bounding-box and deformation transfer of the
// filled ones: error against the target's own true poses (mean, p95) and folds per transfer.
//
//   build/bench/processing/face_quality_eval [--people 10] [--seed 1] [--render DIR] [--cache FILE [--refill]]
//                                            [--no-transfers]
//
// Prints Markdown tables on stdout and progress on stderr; --render writes before/after PNGs. --cache
// keeps the processed people in FILE (written on the first run, read on later ones); --refill runs the
// fill again on the cached raw matrices with the pipeline's reliability, to try a change to the fill.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "facestation/core/error.h"
#include "facestation/core/image_io.h"
#include "facestation/core/stats.h"
#include "facestation/processing/face_model.h"
#include "facestation/processing/displacement_fill.h"
#include "facestation/processing/face_regions.h"
#include "facestation/processing/mesh_quality.h"
#include "facestation/processing/mesh_render.h"
#include "facestation/processing/pipeline.h"
#include "facestation/processing/transfer.h"
#include "facestation/sim/enrolment_eval.h"
#include "facestation/sim/person_scan.h"
#include "facestation/sim/scan_truth_record.h"
#include "facestation/sim/simulated_operator.h"

using namespace facestation;
using processing::FaceRegion;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct Person {
    std::uint64_t seed = 0;
    std::vector<processing::PoseResult> poses;  // pose, raw and filled matrices, reliability, folds
    std::vector<Positions> true_D;  // per pose, the neutral's frame
    processing::PoseBasis raw, filled, truth;
};

// The processed people kept in one binary file (--cache), so that the fill and the transfers can be
// tried again without scanning and processing everyone (minutes) each time.
template <typename T>
void put(std::ostream& o, const T& v) { o.write(reinterpret_cast<const char*>(&v), sizeof v); }
template <typename T>
T get(std::istream& i) {
    T v{};
    i.read(reinterpret_cast<char*>(&v), sizeof v);
    return v;
}
void put_matrix(std::ostream& o, const Positions& M) {
    put<std::int64_t>(o, M.rows());
    o.write(reinterpret_cast<const char*>(M.data()), static_cast<std::streamsize>(M.size() * sizeof(double)));
}
Positions get_matrix(std::istream& i) {
    Positions M(get<std::int64_t>(i), 3);
    i.read(reinterpret_cast<char*>(M.data()), static_cast<std::streamsize>(M.size() * sizeof(double)));
    return M;
}
void put_string(std::ostream& o, const std::string& s) {
    put<std::int64_t>(o, static_cast<std::int64_t>(s.size()));
    o.write(s.data(), static_cast<std::streamsize>(s.size()));
}
std::string get_string(std::istream& i) {
    std::string s(static_cast<std::size_t>(get<std::int64_t>(i)), '\0');
    i.read(s.data(), static_cast<std::streamsize>(s.size()));
    return s;
}

void save_people(const std::string& path, const std::vector<Person>& P) {
    std::ofstream o(path, std::ios::binary);
    put<std::int64_t>(o, static_cast<std::int64_t>(P.size()));
    for (const auto& p : P) {
        put(o, p.seed);
        put_matrix(o, p.raw.neutral);
        put<std::int64_t>(o, static_cast<std::int64_t>(p.poses.size()));
        for (std::size_t k = 0; k < p.poses.size(); ++k) {
            const auto& r = p.poses[k];
            put_string(o, r.pose);
            put_matrix(o, r.raw_displacement);
            put_matrix(o, r.displacement);
            put_matrix(o, p.true_D[k]);
            const auto n = static_cast<std::int64_t>(r.reliability.confidence.size());
            put(o, n);
            o.write(reinterpret_cast<const char*>(r.reliability.confidence.data()), static_cast<std::streamsize>(n * 8));
            o.write(reinterpret_cast<const char*>(r.reliability.reasons.data()), static_cast<std::streamsize>(n));
        }
    }
}

// The reliability the pipeline gave before its fold passes: the fold marks taken off again (default
// ReliabilityOptions: untrusted reasons give 0, the landmark and near reasons 0.5).
processing::VertexReliability before_fold_passes(processing::VertexReliability r) {
    using processing::UnreliableReason;
    const auto bit = [](UnreliableReason x) { return static_cast<std::uint8_t>(x); };
    const std::uint8_t zero = bit(UnreliableReason::kFallback) | bit(UnreliableReason::kHole) | bit(UnreliableReason::kGrazing) |
                              bit(UnreliableReason::kNeighbourJump) | bit(UnreliableReason::kSubdivisionJump);
    const std::uint8_t half = bit(UnreliableReason::kLandmark) | bit(UnreliableReason::kNearUnreliable);
    for (Eigen::Index v = 0; v < r.confidence.size(); ++v) {
        auto& why = r.reasons[static_cast<std::size_t>(v)];
        why &= static_cast<std::uint8_t>(~bit(UnreliableReason::kFold));
        r.confidence(v) = (why & zero) ? 0.0 : (why & half) ? 0.5 : 1.0;
    }
    return r;
}

std::vector<Person> load_people(const std::string& path, bool refill) {
    std::ifstream i(path, std::ios::binary);
    std::vector<Person> P(static_cast<std::size_t>(get<std::int64_t>(i)));
    const Triangles& F = processing::corresponded_triangles();
    for (auto& p : P) {
        p.seed = get<std::uint64_t>(i);
        const Positions N = get_matrix(i);
        p.raw.neutral = p.filled.neutral = p.truth.neutral = N;
        p.poses.resize(static_cast<std::size_t>(get<std::int64_t>(i)));
        for (auto& r : p.poses) {
            r.pose = get_string(i);
            r.raw_displacement = get_matrix(i);
            r.displacement = get_matrix(i);
            p.true_D.push_back(get_matrix(i));
            const auto n = get<std::int64_t>(i);
            r.reliability.confidence.resize(n);
            r.reliability.reasons.resize(static_cast<std::size_t>(n));
            i.read(reinterpret_cast<char*>(r.reliability.confidence.data()), static_cast<std::streamsize>(n * 8));
            i.read(reinterpret_cast<char*>(r.reliability.reasons.data()), static_cast<std::streamsize>(n));
            if (refill) {
                // The fill as the code now does it, from the pipeline's own reliability.
                auto filled = processing::fill_displacements(N, F, r.raw_displacement, before_fold_passes(r.reliability));
                r.displacement = std::move(filled.D);
                r.reliability = std::move(filled.reliability);
                r.filled = filled.filled;
            }
            r.filled = static_cast<int>((r.reliability.confidence.array() < 1.0).count());
            r.raw_mesh_quality = processing::measure_mesh_quality(N, N + r.raw_displacement, F);
            r.mesh_quality = processing::measure_mesh_quality(N, N + r.displacement, F);
            for (auto* b : {&p.raw, &p.filled, &p.truth}) b->names.push_back(r.pose);
            p.raw.displacements.push_back(r.raw_displacement);
            p.filled.displacements.push_back(r.displacement);
            p.truth.displacements.push_back(p.true_D.back());
        }
    }
    if (!i) throw std::runtime_error("cannot read the cache " + path);
    return P;
}

std::optional<Person> process_person(const processing::FaceModel& model, std::uint64_t seed) {
    Person p;
    p.seed = seed;
    const sim::Person person = sim::make_person(model, seed);
    const sim::AlbedoTexture albedo = sim::paint_albedo(model, person);
    std::vector<sim::PersonScan> scans;
    std::vector<processing::PoseScan> inputs;
    for (const auto pose : sim::kAllPoses) {
        scans.push_back(sim::scan_person(model, person, albedo, pose, 0));
        sim::OperatorOptions oo;
        oo.seed = seed * 1000 + sim::seed_index(pose);
        processing::PoseScan ps;
        ps.pose = std::string(pose_name(pose));
        ps.range = scans.back().scan.scan.range;
        ps.colour = scans.back().scan.scan.colour;
        ps.landmarks = sim::place_landmarks(scans.back().scan.scan.raw, scans.back().truth.landmarks, oo).landmarks;
        inputs.push_back(std::move(ps));
    }
    processing::SubjectResult result;
    try {
        result = processing::process_subject(inputs);
    } catch (const Error& e) {
        std::cerr << "person " << seed << " skipped: " << e.what() << "\n";
        return std::nullopt;
    }
    std::vector<sim::ScanTruthRecord> records;
    for (const auto& s : scans) records.push_back(sim::make_truth_record(s, seed, 1, "still"));
    std::vector<sim::PoseTruthInput> truth_inputs;
    for (std::size_t k = 0; k < result.scans.size(); ++k)
        truth_inputs.push_back({&records[k + 1], &scans[k + 1].truth.face_vertices, &result.scans[k].correspondence.mesh.V});
    const Positions& N = result.neutral.correspondence.mesh.V;
    const auto truths = sim::evaluate_subject_poses(model, records[0], scans[0].truth.face_vertices, N, truth_inputs);
    p.raw.neutral = p.filled.neutral = p.truth.neutral = N;
    p.poses = result.poses;
    for (std::size_t k = 0; k < p.poses.size(); ++k) {
        const auto& r = p.poses[k];
        p.true_D.push_back(truths[k].true_displacement);
        for (auto* b : {&p.raw, &p.filled, &p.truth}) b->names.push_back(r.pose);
        p.raw.displacements.push_back(r.raw_displacement);
        p.filled.displacements.push_back(r.displacement);
        p.truth.displacements.push_back(truths[k].true_displacement);
    }
    return p;
}

// Per-vertex errors split by region: eyes, nose, mouth, all.
struct RegionErrors {
    std::array<std::vector<double>, 4> e;
    void add(const Positions& D, const Positions& truth) {
        const auto& regions = processing::vertex_regions(4);
        for (Eigen::Index i = 0; i < D.rows(); ++i) {
            const double d = (D.row(i) - truth.row(i)).norm();
            const FaceRegion r = regions[static_cast<std::size_t>(i)];
            if (r == FaceRegion::kEyes) e[0].push_back(d);
            if (r == FaceRegion::kNose) e[1].push_back(d);
            if (r == FaceRegion::kMouth) e[2].push_back(d);
            e[3].push_back(d);
        }
    }
};

std::string stats(std::vector<double> v) {
    const DistanceStats s = summarise(std::move(v));
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.2f / %.2f", s.mean, s.p95);
    return buf;
}

std::string counts(const std::vector<int>& v) {
    if (v.empty()) return "-";
    double sum = 0;
    int max = 0;
    for (int x : v) {
        sum += x;
        max = std::max(max, x);
    }
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.1f (max %d)", sum / static_cast<double>(v.size()), max);
    return buf;
}

int folds(const Positions& neutral, const Positions& D, const Triangles& F) {
    return processing::measure_mesh_quality(neutral, neutral + D, F).folded;
}

// The posed face coloured: red at the corners of folded triangles.
ColourImage render_posed(const Positions& neutral, const Positions& D, const Triangles& F, const Eigen::AlignedBox3d& box) {
    Mesh m;
    m.V = neutral + D;
    m.F = F;
    m.colours = Colours::Constant(m.V.rows(), 3, 0);
    m.colours.col(0).setConstant(205);
    m.colours.col(1).setConstant(160);
    m.colours.col(2).setConstant(140);
    for (const int f : processing::measure_mesh_quality(neutral, m.V, F).folded_ids)
        for (int k = 0; k < 3; ++k) m.colours.row(F(f, k)) << 220, 20, 20;
    processing::RenderOptions o;
    o.width = 480;
    o.height = 560;
    o.framing = box;
    return processing::render_mesh(m, o);
}

ColourImage side_by_side(const std::vector<ColourImage>& images) {
    ColourImage out;
    out.height = images.at(0).height;
    for (const auto& i : images) out.width += i.width;
    out.rgb.assign(static_cast<std::size_t>(out.width * out.height * 3), 255);
    int x0 = 0;
    for (const auto& i : images) {
        for (int y = 0; y < i.height; ++y)
            std::copy_n(i.rgb.begin() + static_cast<long>(y * i.width * 3), i.width * 3,
                        out.rgb.begin() + static_cast<long>((y * out.width + x0) * 3));
        x0 += i.width;
    }
    return out;
}

Eigen::AlignedBox3d box_of(const Positions& V) {
    Eigen::AlignedBox3d b;
    for (Eigen::Index i = 0; i < V.rows(); ++i) b.extend(V.row(i).transpose());
    return b;
}

}  // namespace

int main(int argc, char** argv) {
    int people = 10;
    std::uint64_t first_seed = 1;
    std::string render_dir, cache;
    bool refill = false, transfers = true;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        const bool value = i + 1 < argc;
        if (a == "--people" && value) people = std::stoi(argv[++i]);
        else if (a == "--seed" && value) first_seed = std::stoull(argv[++i]);
        else if (a == "--render" && value) render_dir = argv[++i];
        else if (a == "--cache" && value) cache = argv[++i];
        else if (a == "--refill") refill = true;
        else if (a == "--no-transfers") transfers = false;
        else {
            std::cerr << "usage: face_quality_eval [--people 10] [--seed 1] [--render DIR] [--cache FILE [--refill]] [--no-transfers]\n";
            return 2;
        }
    }
    const auto& model = processing::default_face_model();
    const Triangles& F = processing::corresponded_triangles();
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<Person> P;
    if (!cache.empty() && std::filesystem::exists(cache)) {
        P = load_people(cache, refill);
        std::cerr << "read " << P.size() << " people from " << cache << (refill ? " (filled again)" : "") << ", " << seconds_since(t0) << " s\n";
    } else {
        for (int i = 0; i < people; ++i) {
            auto p = process_person(model, first_seed + static_cast<std::uint64_t>(i));
            if (p) P.push_back(std::move(*p));
            std::cerr << "processed " << i + 1 << " of " << people << " people, " << seconds_since(t0) << " s\n";
        }
        if (!cache.empty()) save_people(cache, P);
    }
    if (P.size() < 2) {
        std::cerr << "fewer than two people processed\n";
        return 1;
    }
    const std::vector<std::string>& names = P[0].raw.names;
    const std::size_t K = names.size();

    // Own poses.
    std::printf("## Own poses (%zu people)\n\n", P.size());
    std::printf("| pose | folded raw | folded filled | folded truth | worst filled - truth | collapsed raw | collapsed filled | vertices filled |\n");
    std::printf("|---|---|---|---|---|---|---|---|\n");
    std::map<std::string, std::array<RegionErrors, 2>> errors;
    for (std::size_t k = 0; k < K; ++k) {
        std::vector<int> fr, ff, ft, cr, cf, filled;
        int worst = -1000000;
        for (const auto& p : P) {
            const auto& r = p.poses[k];
            const Positions& N = p.raw.neutral;
            fr.push_back(r.raw_mesh_quality.folded);
            ff.push_back(r.mesh_quality.folded);
            const int t = folds(N, p.true_D[k], F);
            ft.push_back(t);
            worst = std::max(worst, r.mesh_quality.folded - t);
            cr.push_back(r.raw_mesh_quality.collapsed);
            cf.push_back(r.mesh_quality.collapsed);
            filled.push_back(r.filled);
            errors[names[k]][0].add(r.raw_displacement, p.true_D[k]);
            errors[names[k]][1].add(r.displacement, p.true_D[k]);
        }
        std::printf("| %s | %s | %s | %s | %d | %s | %s | %s |\n", names[k].c_str(), counts(fr).c_str(), counts(ff).c_str(),
                    counts(ft).c_str(), worst, counts(cr).c_str(), counts(cf).c_str(), counts(filled).c_str());
    }
    std::printf("\n(triangles of 18,944 per pose: mean over people, max)\n\n");
    std::printf("Filled poses folding more than 10 (person, pose: folds per region, the truth's):\n\n");
    for (const auto& p : P)
        for (std::size_t k = 0; k < K; ++k) {
            const auto& q = p.poses[k].mesh_quality;
            if (q.folded <= 10) continue;
            std::printf("- person %llu, %s: %d (truth %d):", static_cast<unsigned long long>(p.seed), names[k].c_str(), q.folded,
                        folds(p.raw.neutral, p.true_D[k], F));
            for (int r = 0; r < processing::kFaceRegionCount; ++r)
                if (q.per_region[static_cast<std::size_t>(r)].folded)
                    std::printf(" %s %d", std::string(processing::face_region_name(static_cast<FaceRegion>(r))).c_str(), q.per_region[static_cast<std::size_t>(r)].folded);
            std::printf("\n");
        }
    std::printf("\n");
    std::printf("## Matrix error against the true displacement, raw -> filled (mm, mean / p95)\n\n");
    std::printf("| pose | eyes | nose | mouth | all |\n|---|---|---|---|---|\n");
    std::array<RegionErrors, 2> pooled;
    for (const auto& name : names) {
        const auto& e = errors[name];
        std::printf("| %s |", name.c_str());
        for (int r = 0; r < 4; ++r) {
            std::printf(" %s -> %s |", stats(e[0].e[static_cast<std::size_t>(r)]).c_str(), stats(e[1].e[static_cast<std::size_t>(r)]).c_str());
            for (int m = 0; m < 2; ++m)
                pooled[static_cast<std::size_t>(m)].e[static_cast<std::size_t>(r)].insert(
                    pooled[static_cast<std::size_t>(m)].e[static_cast<std::size_t>(r)].end(), e[static_cast<std::size_t>(m)].e[static_cast<std::size_t>(r)].begin(),
                    e[static_cast<std::size_t>(m)].e[static_cast<std::size_t>(r)].end());
        }
        std::printf("\n");
    }
    std::printf("| all |");
    for (int r = 0; r < 4; ++r)
        std::printf(" %s -> %s |", stats(pooled[0].e[static_cast<std::size_t>(r)]).c_str(), stats(pooled[1].e[static_cast<std::size_t>(r)]).c_str());
    std::printf("\n\n");

    // Transfers, leave one person out.
    struct Method {
        const char* name;
        bool filled;
        processing::TransferMethod method;
        bool repair;
    };
    const std::vector<Method> methods{{"box, raw (before)", false, processing::TransferMethod::kBoundingBox, false},
                                      {"box, filled", true, processing::TransferMethod::kBoundingBox, false},
                                      {"box, filled, repaired", true, processing::TransferMethod::kBoundingBox, true},
                                      {"deformation, filled, repaired", true, processing::TransferMethod::kDeformation, true}};
    const auto tt = std::chrono::steady_clock::now();
    for (const bool average : {false, true}) {
        if (!transfers) break;
        std::vector<std::vector<std::vector<double>>> err(methods.size(), std::vector<std::vector<double>>(K + 1));
        std::vector<std::vector<std::vector<int>>> fold(methods.size(), std::vector<std::vector<int>>(K + 1));
        std::vector<std::string> over;  // the repaired transfers folding more than 10
        for (std::size_t t = 0; t < P.size(); ++t) {
            for (std::size_t m = 0; m < methods.size(); ++m) {
                std::vector<processing::PoseBasis> bases;
                std::vector<processing::PoseBasis> others;
                for (std::size_t b = 0; b < P.size(); ++b)
                    if (b != t) (average ? others : bases).push_back(methods[m].filled ? P[b].filled : P[b].raw);
                processing::AverageBaseOptions ao;
                if (!methods[m].repair) ao.fold_repair.passes = 0;  // the average as it was before
                if (average) bases.push_back(processing::average_pose_basis(others, ao));
                processing::TransferOptions o;
                o.method = methods[m].method;
                if (!methods[m].repair) o.fold_repair.passes = 0;
                for (std::size_t bi = 0; bi < bases.size(); ++bi) {
                    const auto r = processing::transfer_poses(bases[bi], P[t].raw.neutral, o);
                    for (std::size_t k = 0; k < K; ++k) {
                        const Eigen::VectorXd d = (r.target.displacements[k] - P[t].true_D[k]).rowwise().norm();
                        err[m][k].insert(err[m][k].end(), d.data(), d.data() + d.size());
                        err[m][K].insert(err[m][K].end(), d.data(), d.data() + d.size());
                        const int f = folds(P[t].raw.neutral, r.target.displacements[k], F);
                        fold[m][k].push_back(f);
                        fold[m][K].push_back(f);
                        if (f > 10 && methods[m].repair) {
                            const auto q = processing::measure_mesh_quality(P[t].raw.neutral, P[t].raw.neutral + r.target.displacements[k], F);
                            std::string line = std::string(methods[m].name) + ", person " + std::to_string(P[t].seed) +
                                               (average ? "" : " from person " + std::to_string(P[bi < t ? bi : bi + 1].seed)) + ", " +
                                               names[k] + ": " + std::to_string(f) + " (before repair " +
                                               std::to_string(r.folded_before_repair[k]) + "):";
                            for (int g = 0; g < processing::kFaceRegionCount; ++g)
                                if (const int n = q.per_region[static_cast<std::size_t>(g)].folded)
                                    line += " " + std::string(processing::face_region_name(static_cast<FaceRegion>(g))) + " " + std::to_string(n);
                            over.push_back(line);
                        }
                    }
                }
            }
        }
        std::printf("## Transfer, leave one person out: %s\n\n", average ? "average base of the other people" : "single-person base (each other person)");
        std::printf("| pose |");
        for (const auto& m : methods) std::printf(" %s mm | %s folds |", m.name, m.name);
        std::printf("\n|---|");
        for (std::size_t m = 0; m < methods.size(); ++m) std::printf("---|---|");
        std::printf("\n");
        for (std::size_t k = 0; k <= K; ++k) {
            std::printf("| %s |", k < K ? names[k].c_str() : "all");
            for (std::size_t m = 0; m < methods.size(); ++m) std::printf(" %s | %s |", stats(err[m][k]).c_str(), counts(fold[m][k]).c_str());
            std::printf("\n");
        }
        std::printf("\nRepaired transfers folding more than 10 (folds per region):%s\n\n", over.empty() ? " none" : "");
        for (const auto& line : over) std::printf("- %s\n", line.c_str());
        if (!over.empty()) std::printf("\n");
    }
    std::cerr << "transfers: " << seconds_since(tt) << " s\n";

    if (!render_dir.empty()) {
        std::filesystem::create_directories(render_dir);
        // The own pose with the most raw folds, raw beside filled beside the truth.
        std::size_t pk = 0, pp = 0;
        for (std::size_t i = 0; i < P.size(); ++i)
            for (std::size_t k = 0; k < K; ++k)
                if (P[i].poses[k].raw_mesh_quality.folded > P[pp].poses[pk].raw_mesh_quality.folded) pp = i, pk = k;
        const Person& p = P[pp];
        const auto box = box_of(p.raw.neutral);
        write_png(std::filesystem::path(render_dir) / "own_pose_raw_filled_truth.png",
                  side_by_side({render_posed(p.raw.neutral, p.raw.displacements[pk], F, box),
                                render_posed(p.raw.neutral, p.filled.displacements[pk], F, box),
                                render_posed(p.raw.neutral, p.true_D[pk], F, box)}));
        std::cerr << "own pose: person " << p.seed << " " << names[pk] << "\n";
        // A joy transferred from one person to the next: box transfer of the raw matrix (before),
        // deformation transfer of the filled one, and the target's true joy.
        const std::size_t joy = static_cast<std::size_t>(std::find(names.begin(), names.end(), "joy") - names.begin());
        const Person& target = P[0];
        const Person& base = P[1];
        processing::TransferOptions before, after;
        after.method = processing::TransferMethod::kDeformation;
        const auto a = processing::transfer_poses(base.raw, target.raw.neutral, before);
        const auto b = processing::transfer_poses(base.filled, target.raw.neutral, after);
        const auto tbox = box_of(target.raw.neutral);
        write_png(std::filesystem::path(render_dir) / "transfer_joy_before_after_truth.png",
                  side_by_side({render_posed(target.raw.neutral, a.target.displacements[joy], F, tbox),
                                render_posed(target.raw.neutral, b.target.displacements[joy], F, tbox),
                                render_posed(target.raw.neutral, target.true_D[joy], F, tbox)}));
    }
    std::cerr << "total " << seconds_since(t0) << " s\n";
    return 0;
}
