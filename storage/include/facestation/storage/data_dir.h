// Where the station's data directory is when the command line does not say: $FACESTATION_DATA, else
// $XDG_DATA_HOME/facestation, else ~/.local/share/facestation (XDG base directory specification).
#pragma once

#include <filesystem>

namespace facestation::storage {

// Throws Error(kInvalidArgument) when none of FACESTATION_DATA, XDG_DATA_HOME and HOME is set.
std::filesystem::path default_data_dir();

}  // namespace facestation::storage
