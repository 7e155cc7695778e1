// central_source() and load_central_face() (central_subject.h).
#include "central_subject.h"

#include <algorithm>

#include "facestation/core/error.h"
#include "facestation/core/pose.h"
#include "facestation/faces/catalogue_faces.h"
#include "facestation/core/image_io.h"
#include "facestation/core/range_image_io.h"
#include "facestation/fleet/central_fetch.h"
#include "facestation/fleet/fleet_sync.h"
#include "facestation/fleet/object_store.h"
#include "facestation/processing/animation.h"
#include "facestation/ui/cli_support.h"

namespace facestation::ui {

namespace fs = std::filesystem;

void add_central_options(CLI::App* cmd, CentralArgs& a, const std::string& what) {
    cmd->add_option("--central", a.central,
                    "take " + what + " from the fleet's central catalogue at this PostgreSQL URL (no password in it); "
                    "STATION/ID or a pseudonym. Default for STATION/ID: the joined fleet's centre");
    cmd->add_option("--secrets", a.secrets,
                    "KEY=VALUE file with PGPASSFILE or PGPASSWORD for --central, FACESTATION_S3_ACCESS_KEY/SECRET_KEY for --store "
                    "(repeatable)");
    cmd->add_option("--store", a.store,
                    "the fleet's object store (S3 endpoint, http://HOST:PORT) for the textures of " + what +
                        " from the centre (default: the joined fleet's)");
    cmd->add_option("--bucket", a.bucket, "the object store's bucket (default: the joined fleet's, else facestation)");
}

namespace {
bool is_station_key(const std::string& key) {
    const auto slash = key.find('/');
    return slash != std::string::npos && slash > 0 && slash + 1 < key.size() &&
           key.find_first_not_of("0123456789", slash + 1) == std::string::npos;
}
}  // namespace

std::optional<CentralSource> central_source(const CentralArgs& args, const fs::path& data_dir, const std::string& key) {
    std::error_code ec;
    const bool joined = fs::exists(fleet::fleet_config_path(data_dir), ec);
    if (args.central.empty() && !is_station_key(key)) return std::nullopt;
    if (args.central.empty() && !joined)
        throw_error(ErrorCode::kNotFound, key + " names a fleet subject but this station has not joined a fleet: give --central URL");
    if (!args.store.empty() && args.store.rfind("http://", 0) != 0 && args.store.rfind("https://", 0) != 0)
        throw_error(ErrorCode::kInvalidArgument, "--store must be an http:// or https:// URL");
    CentralSource source{args.central, args.secrets, args.store, args.bucket};
    if (joined) {
        const auto config = fleet::load_fleet_config(data_dir);
        if (source.central.empty()) source.central = config.central;
        // The joined fleet's store serves textures when the centre is the fleet's own.
        if (source.central == config.central) {
            if (source.store.empty()) source.store = config.store;
            if (source.bucket.empty()) source.bucket = config.bucket;
            source.secrets.insert(source.secrets.end(), config.secrets.begin(), config.secrets.end());
        }
    }
    if (source.bucket.empty()) source.bucket = fleet::ObjectStoreConfig{}.bucket;
    return source;
}

nlohmann::json fleet_origin_json(const faces::FleetOrigin& origin) {
    return {{"station", origin.station}, {"id", origin.id}, {"central", origin.central}};
}

faces::Face load_central_face(const CentralSource& source, const std::string& key, bool require_matrices, bool with_texture, bool quiet) {
    fleet::CentralFetchOptions o;
    o.require_matrices = require_matrices;
    auto c = fleet::fetch_central_face(source.central, source.secrets, key, o);
    faces::Face face;
    face.subject.id = storage::SubjectId(c.id);
    face.subject.pseudonym = c.pseudonym;
    for (const auto k : {storage::SubjectKind::kScanned, storage::SubjectKind::kReconstructed, storage::SubjectKind::kArtificial})
        if (storage::to_string(k) == c.kind) face.subject.kind = k;
    face.neutral_capture = storage::CaptureId(c.neutral_capture);
    face.mesh = std::move(c.neutral);
    face.basis.neutral = face.mesh.V;
    // The order the station's own loader gives (faces/catalogue_faces.h): enrolment order, then by name.
    std::stable_sort(c.matrices.begin(), c.matrices.end(), [](const auto& a, const auto& b) {
        const int ra = pose_rank(a.pose), rb = pose_rank(b.pose);
        return ra != rb ? ra < rb : a.pose < b.pose;
    });
    for (const auto& m : c.matrices) {
        face.basis.names.push_back(m.pose);
        face.basis.displacements.emplace_back(m.D.cast<double>());
    }
    processing::validate_pose_basis(face.basis);
    face.origin = faces::FleetOrigin{c.station, c.id, c.central};
    if (!with_texture) return face;
    const auto range = c.neutral_files.find("range"), colour = c.neutral_files.find("colour");
    if (source.store.empty() || colour == c.neutral_files.end()) {
        progress("no texture for " + c.pseudonym + (source.store.empty() ? ": give --store (the object store is known on a joined station)"
                                                                          : ": its neutral has no colour image at the centre"),
                 quiet);
        return face;
    }
    progress("fetching the neutral's images of " + c.pseudonym + " from the object store", quiet);
    fleet::ObjectStoreConfig sc;
    sc.endpoint = source.store;
    sc.bucket = source.bucket;
    sc.credentials = fleet::s3_credentials_from();  // the secrets files are applied by the fetch above
    const fleet::ObjectStore store(sc);
    const std::string what = c.pseudonym + " (" + c.station + "/" + std::to_string(c.id) + ")";
    ColourImage image = decode_png(store.get(colour->second), what + " colour");  // get() verifies the SHA-256
    if (face.mesh.uv.rows() == face.mesh.V.rows() && face.mesh.V.rows() > 0) {
        // The uv came with the corresponded mesh (or a face from a photo carries its own).
        face.texture = std::move(image);
        return face;
    }
    if (range == c.neutral_files.end()) return face;
    faces::add_texture_from_scan(face, decode_range_image(store.get(range->second), what + " range"), std::move(image));
    return face;
}

}  // namespace facestation::ui
