// The landmark file exchanged by operators, the simulator and `facestation correspond`:
//   {"units":"mm","landmarks":[{"name":"nose_tip","position":[x,y,z]}, ...]}
// holding exactly the 48 base-face landmarks, each once. Units "mm", "cm" or "m" (converted to mm).
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>

#include "facestation/core/mesh.h"

namespace facestation::processing {

// The 48 landmark positions in base-face order (48 x 3, mm).
using LandmarkPositions = Positions;

// A landmark file is a few kilobytes; anything above this is refused unread.
inline constexpr std::size_t kMaxLandmarkFileBytes = std::size_t{1} << 20;
// The least RMS extent (mm) of the landmarks in their second direction: below it the set is one point or
// one line (a face's landmarks span about 30 mm and more in two directions).
inline constexpr double kMinLandmarkSpreadMm = 5.0;

// Parses a landmark file's text. Throws Error(kCorrupt) for malformed JSON, Error(kInvalidArgument)
// naming the landmark for a missing, duplicated or unknown one, a bad position, unknown units, a file
// above the size limit, or a degenerate set (all on one point or one line, a coincident landmark named).
LandmarkPositions parse_landmarks(const std::string& json_text, const std::string& source_name);

// Reads and parses a landmark file. Also throws Error(kNotFound) when the file is missing.
LandmarkPositions read_landmarks(const std::filesystem::path& path);

// The file text for 48 landmarks in base-face order (mm).
std::string format_landmarks(const LandmarkPositions& positions);

}  // namespace facestation::processing
