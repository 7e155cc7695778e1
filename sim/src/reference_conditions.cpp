// The method's reference conditions (see reference_conditions.h).
#include "facestation/sim/reference_conditions.h"

namespace facestation::sim {

PersonOptions plain_expression_options() {
    PersonOptions o;
    o.intensity_sigma = o.term_jitter_sigma = o.balance_sigma = o.extra_shape_max = 0.0;
    o.field_amplitude = o.micro_sigma = o.scan_intensity_sigma = 0.0;
    return o;
}

ScannerOptions reference_scanner_options() {
    ScannerOptions o;
    o.precision_mm = 0.0;
    o.colour_noise = 0.0;
    o.drift_speed_mm_s = o.drift_rotation_deg_s = 0.0;
    return o;
}

}  // namespace facestation::sim
