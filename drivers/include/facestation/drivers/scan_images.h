// What a range scanner hands to the host: an organized range image and the registered colour image
// (core's RangeImage and ColourImage), plus the scanner's configuration and identity. Plain value types, shared by every scanner backend
// (hardware, simulated, replayed) and by the wire protocol (scanner_protocol.h), so that capture never
// sees which backend produced a scan.
//
// Scanner frame (mm): camera pinhole at the origin looking along -z, +x to the image's right, +y up;
// image row 0 is the top row (the same frame as sim/scan.h).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <optional>
#include <vector>

#include "facestation/core/range_image.h"

namespace facestation::drivers {

enum class ScannerLens : std::uint8_t { kTele = 0, kMiddle = 1, kWide = 2 };  // f = 25, 14, 8 mm
enum class ScanMode : std::uint8_t { kFine = 0, kFast = 1 };                  // 640 x 480 / 320 x 240 range

std::string_view lens_name(ScannerLens lens);  // "tele", "middle", "wide"
std::string_view mode_name(ScanMode mode);     // "fine", "fast"
std::optional<ScanMode> parse_scan_mode(std::string_view name);
int range_width(ScanMode mode);   // 640 FINE, 320 FAST
int range_height(ScanMode mode);  // 480 FINE, 240 FAST

struct ScannerConfig {
    ScannerLens lens = ScannerLens::kMiddle;
    ScanMode mode = ScanMode::kFine;
    int laser_power = 160;        // 0-255, 0 = laser off (the VIVID 910 specification)
    bool auto_focus = true;
    int focus_distance_mm = 1200; // 500-2500; the focus when auto_focus is off, the AF result otherwise

    bool operator==(const ScannerConfig&) const = default;
};

struct ScannerIdentity {
    std::string model;     // "VIVID-910 (simulated)"
    std::string serial;
    std::string firmware;  // "1.4.0"
};

// Core's image types (range_image.h), so that a scan reaches processing and storage as it came.
struct ScanImages {
    RangeImage range;    // xyz in mm, scanner frame, 0 where invalid; valid: 1 = measured
    ColourImage colour;  // row-major RGB, row 0 at the top

    // Bytes of image data (what the scan is for): xyz + validity + colour.
    std::size_t payload_bytes() const;
};

}  // namespace facestation::drivers
