// What a range scanner hands to the host: an organized range image and the registered colour image,
// plus the scanner's configuration and identity. Plain value types, shared by every scanner backend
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

// width x height samples; xyz is width x height x 3 float (mm, scanner frame), 0 where invalid;
// valid is width x height, 1 = measured.
struct RangeGrid {
    int width = 0;
    int height = 0;
    std::vector<float> xyz;
    std::vector<std::uint8_t> valid;

    std::size_t valid_count() const;
};

// width x height x 3 bytes, row-major RGB, row 0 at the top.
struct RgbImage {
    int width = 0;
    int height = 0;
    std::vector<std::uint8_t> rgb;
};

struct ScanImages {
    RangeGrid range;
    RgbImage colour;

    // Bytes of image data (what the scan is for): xyz + validity + colour.
    std::size_t payload_bytes() const;
};

}  // namespace facestation::drivers
