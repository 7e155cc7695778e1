// Strict parsing of landmark files: every base landmark exactly once, finite positions, known units.
#include "facestation/processing/landmark_file.h"

#include <Eigen/SVD>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "facestation/core/error.h"
#include "facestation/core/file_read.h"
#include "facestation/processing/base_face.h"
#include "landmark_json.h"

namespace facestation::processing {

namespace {

// A set whose points all lie on one point or one line cannot place a face: the fit has no orientation,
// and correspondence falls back on most vertices. Faces span tens of millimetres in two directions.
void check_geometry(const LandmarkPositions& p, const std::string& source) {
    const BaseFace& face = base_face();
    const auto name = [&](Eigen::Index i) { return "\"" + face.landmarks[static_cast<std::size_t>(i)].name + "\""; };
    const Eigen::RowVector3d mean = p.colwise().mean();
    const Eigen::MatrixXd centred = p.rowwise() - mean;
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(centred, Eigen::ComputeThinV);
    const Eigen::Vector3d spread = svd.singularValues() / std::sqrt(static_cast<double>(p.rows()));  // RMS per axis, mm
    if (spread(1) >= kMinLandmarkSpreadMm) return;
    for (Eigen::Index i = 0; i < p.rows(); ++i)
        for (Eigen::Index j = 0; j < i; ++j)
            if ((p.row(i) - p.row(j)).norm() < 0.01)
                throw_error(ErrorCode::kInvalidArgument, source + ": landmark " + name(i) + " is at the same point as " + name(j) +
                                                             " and the set spans only " + std::to_string(spread(1)) +
                                                             " mm across (degenerate; a face needs " +
                                                             std::to_string(kMinLandmarkSpreadMm) + ")");
    // Collinear: name the landmark farthest from the line, which is still too close to it.
    const Eigen::Vector3d axis = svd.matrixV().col(0);
    Eigen::Index far = 0;
    double far_mm = -1.0;
    for (Eigen::Index i = 0; i < p.rows(); ++i) {
        const Eigen::Vector3d d = centred.row(i).transpose();
        const double off = (d - d.dot(axis) * axis).norm();
        if (off > far_mm) far_mm = off, far = i;
    }
    throw_error(ErrorCode::kInvalidArgument, source + ": the landmarks lie on one line (landmark " + name(far) +
                                                 ", the farthest from it, is " + std::to_string(far_mm) + " mm off; degenerate)");
}

}  // namespace

LandmarkPositions parse_landmarks(const std::string& json_text, const std::string& source_name) {
    const nlohmann::json json = detail::parse_landmark_json(json_text, source_name, kMaxLandmarkFileBytes);
    double scale = 1.0;
    const std::string units = json.value("units", std::string("mm"));
    if (units == "mm") scale = 1.0;
    else if (units == "cm") scale = 10.0;
    else if (units == "m") scale = 1000.0;
    else throw_error(ErrorCode::kInvalidArgument, source_name + ": unknown units \"" + units + "\" (expected mm, cm or m)");

    const BaseFace& face = base_face();
    LandmarkPositions out(BaseFace::kLandmarkCount, 3);
    std::vector<char> seen(BaseFace::kLandmarkCount, 0);
    for (const auto& entry : json["landmarks"]) {
        const auto id = static_cast<Eigen::Index>(detail::landmark_entry_index(entry, face, seen, source_name));
        const std::string name = entry["name"].get<std::string>();
        const auto& pos = entry.value("position", nlohmann::json());
        if (!pos.is_array() || pos.size() != 3 || !pos[0].is_number() || !pos[1].is_number() || !pos[2].is_number())
            throw_error(ErrorCode::kInvalidArgument, source_name + ": landmark \"" + name + "\" needs a position [x, y, z]");
        for (int k = 0; k < 3; ++k) out(id, k) = pos[static_cast<std::size_t>(k)].get<double>() * scale;
        if (!out.row(id).allFinite()) throw_error(ErrorCode::kInvalidArgument, source_name + ": landmark \"" + name + "\" has a non-finite position");
    }
    for (int i = 0; i < BaseFace::kLandmarkCount; ++i)
        if (!seen[static_cast<std::size_t>(i)])
            throw_error(ErrorCode::kInvalidArgument, source_name + ": landmark \"" + face.landmarks[static_cast<std::size_t>(i)].name + "\" is missing");
    check_geometry(out, source_name);
    return out;
}

LandmarkPositions read_landmarks(const std::filesystem::path& path) {
    std::error_code ec;
    const auto size = std::filesystem::file_size(path, ec);
    if (!ec && size > kMaxLandmarkFileBytes)
        throw_error(ErrorCode::kInvalidArgument, path.string() + ": " + std::to_string(size) + " bytes, more than a landmark file's limit of " +
                                                     std::to_string(kMaxLandmarkFileBytes));
    return parse_landmarks(read_whole_file(path, path.string() + ": no such landmark file"), path.string());
}

std::string format_landmarks(const LandmarkPositions& positions) {
    const BaseFace& face = base_face();
    nlohmann::json json;
    json["units"] = "mm";
    json["landmarks"] = nlohmann::json::array();
    for (int i = 0; i < BaseFace::kLandmarkCount; ++i)
        json["landmarks"].push_back({{"name", face.landmarks[static_cast<std::size_t>(i)].name},
                                     {"position", {positions(i, 0), positions(i, 1), positions(i, 2)}}});
    return json.dump(1) + "\n";
}

}  // namespace facestation::processing
