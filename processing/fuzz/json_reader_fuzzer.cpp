// libFuzzer targets for the JSON files operators and scripts hand the station: landmark files and
// animation timelines, built with ASan and UBSan. Arbitrary bytes must give a parsed value or a
// facestation::Error, never a crash, a hang or an allocation beyond the stated limits; a timeline that
// parses must survive a round trip and sampling at its own rate. FACESTATION_FUZZ_TARGET picks the reader.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "facestation/core/error.h"
#include "facestation/processing/animation.h"
#include "facestation/processing/landmark_file.h"

using namespace facestation;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
#if FACESTATION_FUZZ_TARGET == 3
    try {
        const auto positions = processing::parse_landmarks(text, "fuzz");
        if (positions.rows() != 48 || !positions.allFinite()) std::abort();
    } catch (const Error&) {
    }
#elif FACESTATION_FUZZ_TARGET == 4
    try {
        const processing::Timeline t = processing::parse_timeline(text);
        const processing::Timeline back = processing::parse_timeline(processing::timeline_to_json(t));
        if (back.keys.size() != t.keys.size()) std::abort();
        const auto frames = processing::sample_frames(t);
        if (frames.weights.rows() < 1 || frames.weights.rows() > 1 + processing::kMaxTimelineSeconds * processing::kMaxTimelineFps) std::abort();
    } catch (const Error&) {
    }
#else
#error "FACESTATION_FUZZ_TARGET must be 3 (landmarks) or 4 (timeline)"
#endif
    return 0;
}
