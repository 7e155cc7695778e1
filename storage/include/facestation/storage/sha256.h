// SHA-256 of a byte string as 64 lowercase hex digits: the content address of the file store and the
// checksums of export manifests.
#pragma once

#include <string>
#include <string_view>

namespace facestation::storage {

std::string sha256_hex(std::string_view bytes);

// True for exactly 64 lowercase hex digits.
bool is_sha256_hex(std::string_view text);

}  // namespace facestation::storage
