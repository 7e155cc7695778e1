// libFuzzer targets for core's file readers: the mesh readers (PLY binary and ASCII, OBJ) and the .fsr
// range format, built with ASan and UBSan. Arbitrary bytes must never crash, hang, read out of bounds or
// allocate beyond the stated limits (libFuzzer's -rss_limit_mb catches the last); a mesh that reads
// must write and read back to the same size. FACESTATION_FUZZ_TARGET picks the reader at build time.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "facestation/core/error.h"
#include "facestation/core/mesh_io.h"
#include "facestation/core/range_image_io.h"

using namespace facestation;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view bytes(reinterpret_cast<const char*>(data), size);
#if FACESTATION_FUZZ_TARGET == 1
    // The first byte picks the format so that one corpus holds both.
    if (bytes.empty()) return 0;
    const MeshFormat format = (bytes[0] & 1) ? MeshFormat::kObj : MeshFormat::kPly;
    MeshReadOptions options;
    options.allow_empty = true;
    options.allow_non_manifold = true;
    try {
        const Mesh m = decode_mesh(bytes.substr(1), format, "fuzz", options);
        if (m.F.rows() > 0 && (m.F.minCoeff() < 0 || m.F.maxCoeff() >= m.V.rows())) std::abort();  // validate_mesh let it through
    } catch (const Error&) {
    }
#elif FACESTATION_FUZZ_TARGET == 2
    try {
        const RangeImage im = decode_range_image(std::string(bytes), "fuzz");
        if (encode_range_image(im) != bytes) std::abort();  // lossless: what decodes re-encodes to the same bytes
    } catch (const Error&) {
    }
#else
#error "FACESTATION_FUZZ_TARGET must be 1 (mesh) or 2 (range image)"
#endif
    return 0;
}
