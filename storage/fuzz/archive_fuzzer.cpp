// libFuzzer target for the subject-archive reader (decode_subject_archive: the manifest, and the
// meshes, landmark files and matrices it names), built with ASan and UBSan. Arbitrary bytes (an export
// folder packed as archive_pack.h says) must give a decoded archive or a facestation::Error, never a
// crash, a hang or an allocation beyond the readers' limits; what decodes must be fit to store.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "archive_pack.h"
#include "facestation/core/error.h"
#include "facestation/storage/subject_archive.h"

using namespace facestation;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const auto [manifest, files] =
        storage::fuzz::unpack_archive(std::string_view(reinterpret_cast<const char*>(data), size));
    try {
        const storage::SubjectArchive a = storage::decode_subject_archive(manifest, files);
        for (const auto& s : a.sessions)
            for (const auto& c : s.captures) {
                for (const auto& l : c.landmarks)
                    if (l.positions.rows() != static_cast<Eigen::Index>(l.names.size())) std::abort();
                for (const auto& [level, m] : c.meshes)
                    if (m.F.rows() > 0 && (m.F.minCoeff() < 0 || m.F.maxCoeff() >= m.V.rows())) std::abort();
            }
        for (const auto& d : a.displacements)
            if (d.displacements.D.cols() != 3) std::abort();
    } catch (const Error&) {
    }
    return 0;
}
