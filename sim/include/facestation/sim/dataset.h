// A simulated dataset on disk, as `facestation sim dataset` writes it (layout in sim/README.md): per
// person the raw scans of the neutral, the six expressions and eyes closed (binary PLY with colour and
// uv, PNG colour image, .fsr range image), the simulated operator's landmark files, and, apart under
// truth/, the ground truth. Written into a staging folder renamed into place at the end, so a failure
// leaves nothing half-written. Also the contact sheet of one person's scans.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "facestation/processing/face_model.h"
#include "facestation/sim/person.h"
#include "facestation/sim/scanner.h"
#include "facestation/sim/simulated_operator.h"

namespace facestation::sim {

struct DatasetOptions {
    int subjects = 1;
    std::uint64_t seed = 1;
    std::filesystem::path out;
    ScannerOptions scanner;
    PersonOptions people;
    OperatorOptions operator_clicks;
};

struct DatasetScan {
    std::string pose;
    std::size_t valid_vertices = 0;            // raw mesh vertices
    std::map<std::string, std::string> files;  // role -> path relative to the dataset folder
};

struct DatasetSubject {
    std::string id;
    std::vector<DatasetScan> scans;
};

// Validates everything first (subjects >= 1, scanner options, output folder absent or empty and its
// parent writable), then writes. Throws Error(kInvalidArgument) or Error(kIo) with the reason;
// nothing is left behind on failure. `progress` gets one line per scan.
std::vector<DatasetSubject> write_dataset(const processing::FaceModel& model, const DatasetOptions& options,
                                          const std::function<void(const std::string&)>& progress = {});

// Draws one person's scans (shaded range above, colour below, one column per pose) into a PNG.
// `dir` is a dataset folder (its first subject is drawn) or a subject folder. Throws Error(kNotFound)
// when no scans are there, Error(kIo) when the sheet cannot be written.
void write_contact_sheet(const std::filesystem::path& dir, const std::filesystem::path& out);

}  // namespace facestation::sim
