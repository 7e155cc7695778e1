// Internal to ui/: a base subject taken from the fleet's centre instead of the station's catalogue
// (issue 13 item 5), for transfer, animate, blend, export and caricature. A subject named
// "STATION/ID", or any name with --central, is looked up at the centre (the --central URL, else the
// station's fleet.json); anything else stays local, so the commands behave as before without a fleet.
#pragma once

#include <CLI/CLI.hpp>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "animation_io.h"

namespace facestation::ui {

// The --central URL and --secrets files a command was given.
struct CentralArgs {
    std::string central;
    std::vector<std::string> secrets;
};
// Adds --central and --secrets to `cmd`; `what` names the option(s) they apply to ("--base").
void add_central_options(CLI::App* cmd, CentralArgs& a, const std::string& what);

struct CentralSource {
    std::string central;
    std::vector<std::string> secrets;
};
// Where `key` is looked up: the centre given by --central; the joined fleet's centre (DATA/fleet.json)
// for a "STATION/ID" key; nullopt (the local catalogue) otherwise. Throws Error(kNotFound) for a
// "STATION/ID" key on a station that has not joined a fleet and was given no --central.
std::optional<CentralSource> central_source(const CentralArgs& args, const std::filesystem::path& data_dir, const std::string& key);

// The centre's subject as the animation functions want it (no texture: its images stay in the object
// store), verified (storage/central_fetch.h). `origin` receives {"station", "id", "central"}.
SubjectFace load_central_face(const CentralSource& source, const std::string& key, bool require_matrices, nlohmann::json& origin);

}  // namespace facestation::ui
