// Names and sizes of the scanner value types.
#include "facestation/drivers/scan_images.h"

namespace facestation::drivers {

std::string_view lens_name(ScannerLens lens) {
    switch (lens) {
        case ScannerLens::kTele: return "tele";
        case ScannerLens::kMiddle: return "middle";
        case ScannerLens::kWide: return "wide";
    }
    return "middle";
}

std::string_view mode_name(ScanMode mode) { return mode == ScanMode::kFine ? "fine" : "fast"; }

std::optional<ScanMode> parse_scan_mode(std::string_view name) {
    if (name == "fine") return ScanMode::kFine;
    if (name == "fast") return ScanMode::kFast;
    return std::nullopt;
}

int range_width(ScanMode mode) { return mode == ScanMode::kFine ? 640 : 320; }
int range_height(ScanMode mode) { return mode == ScanMode::kFine ? 480 : 240; }

std::size_t ScanImages::payload_bytes() const {
    return range.xyz.size() * sizeof(float) + range.valid.size() + colour.rgb.size();
}

}  // namespace facestation::drivers
