// ScanTruthRecord: the compact truth of scan_truth_record.h, as JSON.
#include "facestation/sim/scan_truth_record.h"

#include <fstream>
#include <sstream>

#include "facestation/core/atomic_file.h"
#include "facestation/core/error.h"
#include "facestation/core/file_read.h"

namespace facestation::sim {
namespace {

nlohmann::json vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
Eigen::Vector3d vec3(const nlohmann::json& j) { return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()}; }

nlohmann::json matrix(const Eigen::Matrix4d& m) {
    nlohmann::json rows = nlohmann::json::array();
    for (int r = 0; r < 4; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
    return rows;
}

}  // namespace

ScanTruthRecord make_truth_record(const PersonScan& scan, std::uint64_t person_seed, int attempt, const std::string& behaviour) {
    ScanTruthRecord r;
    r.person_seed = person_seed;
    r.pose = std::string(pose_name(scan.truth.variation.pose));
    r.attempt = attempt;
    r.behaviour = behaviour;
    r.expression_weights = scan.truth.variation.expression_weights;
    const ScanTruth& t = scan.scan.truth;
    r.camera.motion = t.motion;
    r.camera.row_time_s = t.row_time_s;
    r.camera.colour_time_s = t.colour_time_s;
    r.camera.pixel_pitch_mm = t.pixel_pitch_mm;
    r.camera.image_distance_mm = t.image_distance_mm;
    r.camera.width = t.width;
    r.camera.height = t.height;
    r.landmarks = scan.truth.landmarks;
    return r;
}

nlohmann::json to_json(const ScanTruthRecord& r) {
    nlohmann::json j;
    j["format"] = "facestation-scan-truth-1";
    j["person_seed"] = r.person_seed;
    j["pose"] = r.pose;
    j["attempt"] = r.attempt;
    j["behaviour"] = r.behaviour;
    j["expression_weights"] = std::vector<double>(r.expression_weights.data(), r.expression_weights.data() + r.expression_weights.size());
    const HeadMotion& m = r.camera.motion;
    j["motion"] = {{"pose0", matrix(m.pose0.matrix())}, {"velocity", vec(m.velocity)}, {"omega", vec(m.omega)}, {"pivot", vec(m.pivot)}};
    j["camera"] = {{"row_time_s", r.camera.row_time_s},         {"colour_time_s", r.camera.colour_time_s},
                   {"pixel_pitch_mm", r.camera.pixel_pitch_mm}, {"image_distance_mm", r.camera.image_distance_mm},
                   {"width", r.camera.width},                   {"height", r.camera.height}};
    nlohmann::json lm = nlohmann::json::array();
    for (Eigen::Index i = 0; i < r.landmarks.rows(); ++i) lm.push_back(vec(r.landmarks.row(i).transpose()));
    j["landmarks"] = lm;
    return j;
}

ScanTruthRecord truth_record_from_json(const nlohmann::json& j) {
    try {
        if (j.at("format").get<std::string>() != "facestation-scan-truth-1")
            throw_error(ErrorCode::kCorrupt, "scan truth: unknown format " + j.at("format").get<std::string>());
        ScanTruthRecord r;
        r.person_seed = j.at("person_seed").get<std::uint64_t>();
        r.pose = j.at("pose").get<std::string>();
        r.attempt = j.at("attempt").get<int>();
        r.behaviour = j.at("behaviour").get<std::string>();
        const auto w = j.at("expression_weights").get<std::vector<double>>();
        r.expression_weights = Eigen::Map<const Eigen::VectorXd>(w.data(), static_cast<Eigen::Index>(w.size()));
        const auto& m = j.at("motion");
        Eigen::Matrix4d pose0;
        for (int row = 0; row < 4; ++row)
            for (int col = 0; col < 4; ++col) pose0(row, col) = m.at("pose0").at(row).at(col).get<double>();
        r.camera.motion.pose0.matrix() = pose0;
        r.camera.motion.velocity = vec3(m.at("velocity"));
        r.camera.motion.omega = vec3(m.at("omega"));
        r.camera.motion.pivot = vec3(m.at("pivot"));
        const auto& c = j.at("camera");
        r.camera.row_time_s = c.at("row_time_s").get<double>();
        r.camera.colour_time_s = c.at("colour_time_s").get<double>();
        r.camera.pixel_pitch_mm = c.at("pixel_pitch_mm").get<double>();
        r.camera.image_distance_mm = c.at("image_distance_mm").get<double>();
        r.camera.width = c.at("width").get<int>();
        r.camera.height = c.at("height").get<int>();
        const auto& lm = j.at("landmarks");
        r.landmarks.resize(static_cast<Eigen::Index>(lm.size()), 3);
        for (std::size_t i = 0; i < lm.size(); ++i) r.landmarks.row(static_cast<Eigen::Index>(i)) = vec3(lm.at(i)).transpose();
        return r;
    } catch (const nlohmann::json::exception& e) {
        throw_error(ErrorCode::kCorrupt, std::string("scan truth: ") + e.what());
    }
}

void write_truth_record(const std::filesystem::path& path, const ScanTruthRecord& record) {
    write_file_atomically(path, to_json(record).dump(1) + "\n");
}

ScanTruthRecord read_truth_record(const std::filesystem::path& path) {
    const std::string text = read_whole_file(path, "scan truth: cannot open " + path.string());
    try {
        return truth_record_from_json(nlohmann::json::parse(text));
    } catch (const nlohmann::json::exception& e) {
        throw_error(ErrorCode::kCorrupt, path.string() + ": " + e.what());
    } catch (const Error& e) {
        throw_error(ErrorCode::kCorrupt, path.string() + ": " + e.what());
    }
}

Positions record_face_vertices(const processing::FaceModel& model, const ScanTruthRecord& record) {
    return person_vertices(model, make_person(model, record.person_seed), record.expression_weights);
}

}  // namespace facestation::sim
