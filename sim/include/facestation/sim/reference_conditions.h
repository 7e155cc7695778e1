// The method's reference conditions: what an independent implementation of the paper's method was
// measured in, so that the station's bare correspondence can be compared with it (eval-correspondence
// --reference): a scanner without depth or colour noise and a head held still during the sweep, people
// with the model's plain expressions, and (the caller's part) exact landmarks.
#pragma once

#include "facestation/sim/person.h"
#include "facestation/sim/scanner.h"

namespace facestation::sim {

// People whose expressions are the model's plain recipes, differing between people by face size
// alone (the axis scale S of person.h): no per-pose intensity, jitter, balance, extra shape,
// deformation field or per-scan micro-variation.
PersonOptions plain_expression_options();

// The default scanner with no depth noise, no colour sensor noise and no head drift in the sweep.
ScannerOptions reference_scanner_options();

}  // namespace facestation::sim
