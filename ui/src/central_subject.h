// Internal to ui/: a base subject taken from the fleet's centre instead of the station's catalogue,
// for transfer, animate, blend, export and caricature. A subject named
// "STATION/ID", or any name with --central, is looked up at the centre (the --central URL, else the
// station's fleet.json); anything else stays local, so the commands behave as before without a fleet.
#pragma once

#include <CLI/CLI.hpp>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "facestation/faces/face.h"

namespace facestation::ui {

// The --central URL, --secrets files and --store/--bucket a command was given.
struct CentralArgs {
    std::string central;
    std::vector<std::string> secrets;
    std::string store, bucket;  // empty: the joined fleet's (fleet.json), if any
};
// Adds --central, --secrets, --store and --bucket to `cmd`; `what` names the option(s) they apply to
// ("--base").
void add_central_options(CLI::App* cmd, CentralArgs& a, const std::string& what);

struct CentralSource {
    std::string central;
    std::vector<std::string> secrets;
    std::string store, bucket;  // the object store, known on a joined station (fleet.json): for textures
};
// Where `key` is looked up: the centre given by --central; the joined fleet's centre (DATA/fleet.json)
// for a "STATION/ID" key; nullopt (the local catalogue) otherwise. The object store for textures:
// --store (and --bucket), else the joined fleet's when the centre is the fleet's own. Throws Error(kNotFound) for a
// "STATION/ID" key on a station that has not joined a fleet and was given no --central.
std::optional<CentralSource> central_source(const CentralArgs& args, const std::filesystem::path& data_dir, const std::string& key);

// The centre's subject as a Face, verified (fleet/central_fetch.h), with face.origin set; with
// `with_texture` and a known object store, textured from its neutral's colour image read (and verified
// by its SHA-256) from the store, as a local subject is.
faces::Face load_central_face(const CentralSource& source, const std::string& key, bool require_matrices, bool with_texture, bool quiet = false);

// {"station", "id", "central"}: a result's provenance for a subject from the centre.
nlohmann::json fleet_origin_json(const faces::FleetOrigin& origin);

}  // namespace facestation::ui
