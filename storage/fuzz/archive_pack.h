// The subject-archive fuzzer's input format: an export folder as one byte string, the manifest's text
// first, then each file behind a line naming its path:
//   <manifest.json>\n--8<-- <path>\n<bytes>\n--8<-- <path>\n<bytes>...
// (a file's bytes end where the next marker starts). The committed seeds are real exports in this
// form; the subject-archive test decodes them, so they stay valid as the format moves on.
#pragma once

#include <map>
#include <string>
#include <string_view>
#include <utility>

namespace facestation::storage::fuzz {

inline constexpr std::string_view kPackMarker = "\n--8<-- ";

// The manifest's text and the files by path; a marker line without a newline ends the input.
inline std::pair<std::string_view, std::map<std::string, std::string>> unpack_archive(std::string_view bytes) {
    std::map<std::string, std::string> files;
    std::size_t at = bytes.find(kPackMarker);
    const std::string_view manifest = bytes.substr(0, at);
    while (at != std::string_view::npos) {
        const std::size_t name_start = at + kPackMarker.size();
        const std::size_t name_end = bytes.find('\n', name_start);
        if (name_end == std::string_view::npos) break;
        const std::size_t next = bytes.find(kPackMarker, name_end);
        const std::size_t body_end = next == std::string_view::npos ? bytes.size() : next;
        files[std::string(bytes.substr(name_start, name_end - name_start))] =
            std::string(bytes.substr(name_end + 1, body_end - name_end - 1));
        at = next;
    }
    return {manifest, std::move(files)};
}

}  // namespace facestation::storage::fuzz
