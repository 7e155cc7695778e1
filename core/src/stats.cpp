// summarise(): mean, nearest-rank p95 and max of a sample.
#include "facestation/core/stats.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace facestation {

DistanceStats summarise(std::vector<double> values) {
    DistanceStats s;
    s.count = values.size();
    if (values.empty()) return s;
    std::sort(values.begin(), values.end());
    s.mean = std::accumulate(values.begin(), values.end(), 0.0) / static_cast<double>(values.size());
    const auto rank = static_cast<std::size_t>(std::ceil(0.95 * static_cast<double>(values.size())));
    s.p95 = values[std::min(values.size() - 1, rank == 0 ? 0 : rank - 1)];
    s.max = values.back();
    return s;
}

}  // namespace facestation
