// How a displacement matrix was made, typed: what its readers use (the neutral capture it is relative
// to, the rigid alignment of its expression scan, whether it was made from the face model), how it was
// made in words, and the processing's measured record for people and reports. The catalogue keeps it
// as one JSON object (the displacements table's provenance_detail column, a subject's archive, the
// processing results sent to a centre); encode_provenance and decode_provenance are that form, called
// only where those are written and read (storage, and the fleet's reader of the centre's copy).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>

#include "facestation/storage/ids.h"

namespace facestation::storage {

struct MatrixProvenance {
    std::optional<CaptureId> neutral_capture;              // the neutral capture the matrix is relative to
    bool artificial = false;                               // made from the face model (a viseme set), not scanned
    std::string method;                                    // how, in words ("base mesh + 2 linear + ...")
    std::optional<Eigen::Matrix4d> expression_to_neutral;  // rigid alignment, expression scan frame -> neutral's, mm
    // The processing's measured record (refinement, alignment figures, capture quality, mesh quality,
    // fill) as a JSON object's text, kept for people and reports; no code reads it. Empty: none.
    std::string record_json;
    // A detail that is not such an object, kept as it was: which base face, or the model or subject a
    // matrix was transferred from (free text). Encoded alone when set.
    std::string note;

    bool operator==(const MatrixProvenance&) const = default;
};

// The stored text: {"neutral_capture": id, "artificial": true, "method": "...", "alignment":
// {"expression_to_neutral": [16 numbers, row-major], <record's alignment figures>}, <record's other
// keys>}, keys present only when set; the note as it is; "" when nothing is set. Throws
// Error(kInvalidArgument) when record_json is not a JSON object.
std::string encode_provenance(const MatrixProvenance& provenance);
// The inverse: a JSON object gives the typed fields and the record (the rest); any other text is a
// note. Never throws: a malformed typed field is left unset (the readers say which matrix lacks it).
MatrixProvenance decode_provenance(const std::string& text);

}  // namespace facestation::storage
