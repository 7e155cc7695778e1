// RangeImage helpers.
#include "facestation/core/range_image.h"

#include <algorithm>

namespace facestation {

std::size_t RangeImage::valid_count() const {
    return static_cast<std::size_t>(std::count(valid.begin(), valid.end(), std::uint8_t{1}));
}

}  // namespace facestation
