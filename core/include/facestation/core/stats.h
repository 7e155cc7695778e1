// Summary statistics of a set of distances (mm), as every accuracy report in the station prints them.
#pragma once

#include <vector>

namespace facestation {

struct DistanceStats {
    double mean = 0.0;
    double p95 = 0.0;
    double max = 0.0;
    std::size_t count = 0;
};

// Mean, 95th percentile (nearest rank) and maximum; all zero for an empty set.
DistanceStats summarise(std::vector<double> values);

}  // namespace facestation
