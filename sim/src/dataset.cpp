// write_dataset() and write_contact_sheet(): the simulator's on-disk output. Ground truth goes to
// truth/ beside scans/, in files nothing in processing/ or capture/ reads.
#include "facestation/sim/dataset.h"

#include <unistd.h>

#include <cstring>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"
#include "facestation/core/mesh_io.h"
#include "facestation/processing/landmark_file.h"
#include "facestation/sim/albedo.h"
#include "facestation/core/image_io.h"
#include "facestation/sim/person_scan.h"
#include "facestation/sim/random.h"
#include "facestation/core/range_image_io.h"

namespace facestation::sim {

namespace fs = std::filesystem;

namespace {

nlohmann::json to_json(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
nlohmann::json to_json(const Eigen::Isometry3d& T) {
    nlohmann::json rows = nlohmann::json::array();
    for (int r = 0; r < 4; ++r) rows.push_back({T(r, 0), T(r, 1), T(r, 2), T(r, 3)});
    return rows;
}
nlohmann::json to_json(const Positions& P) {
    nlohmann::json a = nlohmann::json::array();
    for (Eigen::Index i = 0; i < P.rows(); ++i) a.push_back({P(i, 0), P(i, 1), P(i, 2)});
    return a;
}
nlohmann::json weights_json(const processing::FaceModel& model, const Eigen::VectorXd& w) {
    nlohmann::json j = nlohmann::json::object();
    for (Eigen::Index i = 0; i < w.size(); ++i)
        if (w(i) != 0.0) j[model.expression_names[static_cast<std::size_t>(i)]] = w(i);
    return j;
}

nlohmann::json person_json(const processing::FaceModel& model, const Person& p) {
    const Appearance& a = p.appearance;
    nlohmann::json style = {{"axis_scale", to_json(p.style.axis_scale)},
                            {"balance_bias", p.style.balance_bias},
                            {"field_wavelength_mm", p.style.field_wavelength_mm}};
    nlohmann::json field = nlohmann::json::array();
    for (const FieldMode& m : p.style.field) {
        nlohmann::json M = nlohmann::json::array();
        for (int r = 0; r < 3; ++r) M.push_back({m.M(r, 0), m.M(r, 1), m.M(r, 2)});
        field.push_back({{"wave", to_json(m.wave)}, {"phase", m.phase}, {"M", M}});
    }
    style["field"] = field;
    for (Pose pose : kAllPoses) {
        const auto i = seed_index(pose);
        style["poses"][std::string(pose_name(pose))] = {{"weights", weights_json(model, p.style.pose_weights[i])},
                                                        {"balance", p.style.pose_balance[i]}};
    }
    return {{"id", p.id},
            {"seed", p.seed},
            {"identity_weights", std::vector<double>(p.identity_weights.data(), p.identity_weights.data() + p.identity_weights.size())},
            {"appearance",
             {{"skin", to_json(a.skin)}, {"skin_laser", a.skin_laser}, {"hair", to_json(a.hair)}, {"hair_laser", a.hair_laser},
              {"iris", to_json(a.iris)}, {"iris_laser", a.iris_laser}, {"lip_strength", a.lip_strength},
              {"brow_thickness_mm", a.brow_thickness_mm}, {"brow_density", a.brow_density}, {"hairline_mm", a.hairline_mm},
              {"moles", a.moles}, {"texture_seed", a.texture_seed}}},
            {"style", style}};
}

// Per raw vertex: int32 model triangle, float32 three barycentric weights, int32 range pixel.
std::string vertex_truth_bytes(const ScanTruth& t, const std::vector<int>& pixel) {
    const auto n = static_cast<std::uint32_t>(t.vertex_triangle.size());
    std::string out(12 + 20 * static_cast<std::size_t>(n), '\0');
    std::memcpy(out.data(), "FSTRUTH1", 8);
    std::memcpy(out.data() + 8, &n, 4);
    for (std::uint32_t i = 0; i < n; ++i) {
        char* p = out.data() + 12 + 20 * static_cast<std::size_t>(i);
        const std::int32_t tri = t.vertex_triangle[i], px = pixel[i];
        const float b[3] = {static_cast<float>(t.vertex_barycentric(i, 0)), static_cast<float>(t.vertex_barycentric(i, 1)),
                            static_cast<float>(t.vertex_barycentric(i, 2))};
        std::memcpy(p, &tri, 4);
        std::memcpy(p + 4, b, 12);
        std::memcpy(p + 16, &px, 4);
    }
    return out;
}

ColourImage to_colour_image(const AlbedoTexture& tex) {
    ColourImage im{tex.size[0], tex.size[0], {}};
    im.rgb.reserve(static_cast<std::size_t>(im.width) * static_cast<std::size_t>(im.height) * 3);
    for (std::size_t i = 0; i < tex.texels[0].size() / 4; ++i)
        for (int k = 0; k < 3; ++k)
            im.rgb.push_back(static_cast<std::uint8_t>(std::lround(255.0 * std::pow(std::clamp<double>(tex.texels[0][4 * i + static_cast<std::size_t>(k)], 0.0, 1.0), 1.0 / 2.2))));
    return im;
}

void write_text(const fs::path& path, const std::string& text) { write_file_atomically(path, text); }

}  // namespace

std::vector<DatasetSubject> write_dataset(const processing::FaceModel& model, const DatasetOptions& o,
                                          const std::function<void(const std::string&)>& progress) {
    if (o.subjects < 1 || o.subjects > 10000) throw_error(ErrorCode::kInvalidArgument, "dataset: --subjects must be 1..10000");
    if (o.out.empty()) throw_error(ErrorCode::kInvalidArgument, "dataset: no output folder");
    validate_scanner_options(o.scanner);
    (void)make_person(model, 0, o.people);  // validates the person options before anything is written
    std::error_code ec;
    if (fs::exists(o.out, ec) && !(fs::is_directory(o.out, ec) && fs::is_empty(o.out, ec)))
        throw_error(ErrorCode::kInvalidArgument, "dataset: output " + o.out.string() + " exists and is not an empty folder");
    const fs::path parent = o.out.has_parent_path() ? o.out.parent_path() : fs::path(".");
    if (!fs::is_directory(parent, ec)) throw_error(ErrorCode::kIo, "dataset: parent folder " + parent.string() + " does not exist");
    if (::access(parent.c_str(), W_OK) != 0) throw_error(ErrorCode::kIo, "dataset: cannot write into " + parent.string());
    const fs::path staging = parent / (o.out.filename().string() + ".partial");
    fs::remove_all(staging, ec);
    if (!fs::create_directory(staging, ec)) throw_error(ErrorCode::kIo, "dataset: cannot create " + staging.string() + ": " + ec.message());

    std::vector<DatasetSubject> subjects;
    try {
        nlohmann::json index = {{"format", "facestation-sim-dataset-1"},
                                {"seed", o.seed},
                                {"scanner", {{"lens", lens_name(o.scanner.lens)}, {"mode", mode_name(o.scanner.mode)}, {"distance_mm", o.scanner.distance_mm}}},
                                {"subjects", nlohmann::json::array()}};
        for (int k = 0; k < o.subjects; ++k) {
            char name[32];
            std::snprintf(name, sizeof name, "subject_%03d", k);
            const Person person = make_person(model, derive_seed(o.seed, static_cast<std::uint64_t>(k)), o.people);
            const AlbedoTexture albedo = paint_albedo(model, person);
            const fs::path dir = staging / name;
            fs::create_directories(dir / "scans");
            fs::create_directories(dir / "truth");
            write_text(dir / "truth" / "person.json", person_json(model, person).dump(1));
            write_png(dir / "truth" / "albedo.png", to_colour_image(albedo));
            DatasetSubject subject{name, {}};
            for (Pose pose : kAllPoses) {
                const std::string pn(pose_name(pose));
                if (progress) progress(std::string(name) + ": scanning " + pn);
                ScannerOptions so = o.scanner;
                so.seed = derive_seed(o.seed, 100 + static_cast<std::uint64_t>(k));
                const PersonScan ps = scan_person(model, person, albedo, pose, 0, so, o.people);
                OperatorOptions op = o.operator_clicks;
                op.seed = derive_seed(derive_seed(o.seed, 200 + static_cast<std::uint64_t>(k)), seed_index(pose));
                const OperatorClicks clicks = place_landmarks(ps.scan.scan.raw, ps.truth.landmarks, op);
                DatasetScan scan{pn, static_cast<std::size_t>(ps.scan.scan.raw.V.rows()), {}};
                const std::string rel = std::string(name) + "/";
                scan.files = {{"mesh", rel + "scans/" + pn + ".ply"},
                              {"colour", rel + "scans/" + pn + "_colour.png"},
                              {"range", rel + "scans/" + pn + "_range.fsr"},
                              {"landmarks", rel + "scans/" + pn + "_landmarks.json"},
                              {"truth", rel + "truth/" + pn + ".json"},
                              {"truth_vertices", rel + "truth/" + pn + "_vertices.bin"}};
                write_ply(staging / scan.files["mesh"], ps.scan.scan.raw);
                write_png(staging / scan.files["colour"], ps.scan.scan.colour);
                write_range_image(staging / scan.files["range"], ps.scan.scan.range);
                write_text(staging / scan.files["landmarks"], processing::format_landmarks(clicks.landmarks));
                const ScanTruth& t = ps.scan.truth;
                nlohmann::json mistakes = nlohmann::json::array();
                for (const auto& m : clicks.mistakes) mistakes.push_back({{"kind", m.kind}, {"landmark", m.landmark}, {"other", m.other}});
                const nlohmann::json truth = {
                    {"pose", pn},
                    {"expression_weights", weights_json(model, ps.truth.variation.expression_weights)},
                    {"head_offset_model", to_json(ps.truth.variation.head_offset)},
                    {"motion", {{"pose0_model_to_scanner", to_json(t.motion.pose0)}, {"velocity_mm_s", to_json(t.motion.velocity)},
                                {"omega_rad_s", to_json(t.motion.omega)}, {"pivot_mm", to_json(t.motion.pivot)}}},
                    {"row_time_s", t.row_time_s},
                    {"colour_time_s", t.colour_time_s},
                    {"camera", {{"width", t.width}, {"height", t.height}, {"pixel_pitch_mm", t.pixel_pitch_mm}, {"image_distance_mm", t.image_distance_mm}}},
                    {"landmarks_scanner_mm", to_json(ps.truth.landmarks)},
                    {"landmarks_model_mm", to_json(ps.truth.model_landmarks)},
                    {"operator_mistakes", mistakes}};
                write_text(staging / scan.files["truth"], truth.dump(1));
                write_file_atomically(staging / scan.files["truth_vertices"], vertex_truth_bytes(t, ps.scan.scan.raw_pixel));
                subject.scans.push_back(scan);
            }
            index["subjects"].push_back(name);
            subjects.push_back(subject);
        }
        write_text(staging / "dataset.json", index.dump(1));
        if (fs::exists(o.out, ec)) fs::remove(o.out, ec);
        fs::rename(staging, o.out, ec);
        if (ec) throw_error(ErrorCode::kIo, "dataset: cannot move " + staging.string() + " to " + o.out.string() + ": " + ec.message());
    } catch (...) {
        fs::remove_all(staging, ec);
        throw;
    }
    return subjects;
}

void write_contact_sheet(const fs::path& dir, const fs::path& out) {
    fs::path subject = dir;
    std::error_code ec;
    if (!fs::is_directory(dir / "scans", ec)) {
        std::vector<fs::path> subs;
        if (fs::is_directory(dir, ec))
            for (const auto& e : fs::directory_iterator(dir, ec))
                if (fs::is_directory(e.path() / "scans")) subs.push_back(e.path());
        std::sort(subs.begin(), subs.end());
        if (subs.empty()) throw_error(ErrorCode::kNotFound, "contact sheet: no subject with scans/ in " + dir.string());
        subject = subs.front();
    }
    constexpr int kW = 320, kH = 240;
    cv::Mat sheet(2 * kH, kW * static_cast<int>(kAllPoses.size()), CV_8UC3, cv::Scalar(20, 20, 20));
    int drawn = 0;
    for (std::size_t c = 0; c < kAllPoses.size(); ++c) {
        const std::string pn(pose_name(kAllPoses[c]));
        const fs::path range_path = subject / "scans" / (pn + "_range.fsr"), colour_path = subject / "scans" / (pn + "_colour.png");
        if (!fs::exists(range_path) || !fs::exists(colour_path)) continue;
        const RangeImage r = read_range_image(range_path);
        cv::Mat shaded(r.height, r.width, CV_8UC3, cv::Scalar(60, 30, 20));
        const Eigen::Vector3d light = Eigen::Vector3d(0.3, 0.5, 1.0).normalized();
        auto xyz = [&](int y, int x) { const std::size_t p = r.pixel(y, x); return Eigen::Vector3d(r.xyz[3 * p], r.xyz[3 * p + 1], r.xyz[3 * p + 2]); };
        for (int y = 0; y + 1 < r.height; ++y)
            for (int x = 0; x + 1 < r.width; ++x) {
                if (!r.valid[r.pixel(y, x)] || !r.valid[r.pixel(y + 1, x)] || !r.valid[r.pixel(y, x + 1)]) continue;
                // Row y+1 is below row y: (right) x (up) points towards the scanner.
                const Eigen::Vector3d n = (xyz(y, x + 1) - xyz(y, x)).cross(xyz(y, x) - xyz(y + 1, x)).normalized();
                const auto g = static_cast<unsigned char>(std::clamp(30.0 + 225.0 * std::max(0.0, n.dot(light)), 0.0, 255.0));
                shaded.at<cv::Vec3b>(y, x) = cv::Vec3b(g, g, g);
            }
        cv::Mat tile;
        cv::resize(shaded, tile, cv::Size(kW, kH), 0, 0, cv::INTER_AREA);
        tile.copyTo(sheet(cv::Rect(static_cast<int>(c) * kW, 0, kW, kH)));
        const ColourImage col = read_png(colour_path);
        const cv::Mat rgb(col.height, col.width, CV_8UC3, const_cast<std::uint8_t*>(col.rgb.data()));
        cv::resize(rgb, tile, cv::Size(kW, kH), 0, 0, cv::INTER_AREA);
        tile.copyTo(sheet(cv::Rect(static_cast<int>(c) * kW, kH, kW, kH)));
        cv::putText(sheet, pn, cv::Point(static_cast<int>(c) * kW + 8, 22), cv::FONT_HERSHEY_SIMPLEX, 0.7, cv::Scalar(255, 255, 0), 2);
        ++drawn;
    }
    if (drawn == 0) throw_error(ErrorCode::kNotFound, "contact sheet: no scans in " + (subject / "scans").string());
    ColourImage im{sheet.cols, sheet.rows, {}};
    im.rgb.assign(sheet.data, sheet.data + static_cast<std::size_t>(sheet.cols) * static_cast<std::size_t>(sheet.rows) * 3);
    write_png(out, im);
}

}  // namespace facestation::sim
