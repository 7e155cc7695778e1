// place_landmarks(): true position + view-plane click error, snapped to the scan's surface.
#include "facestation/sim/simulated_operator.h"

#include "facestation/core/error.h"
#include "facestation/processing/surface_query.h"
#include "facestation/sim/random.h"

namespace facestation::sim {

OperatorClicks place_landmarks(const Mesh& scan, const Positions& truth, const OperatorOptions& o) {
    if (scan.V.rows() == 0 || scan.F.rows() == 0) throw_error(ErrorCode::kInvalidArgument, "operator: empty scan");
    if (truth.rows() != 48) throw_error(ErrorCode::kInvalidArgument, "operator: expected 48 true landmarks");
    if (!(o.click_sigma_mm >= 0) || !(o.mistake_rate >= 0 && o.mistake_rate <= 1) || !(o.misplace_mm >= 0))
        throw_error(ErrorCode::kInvalidArgument, "operator: click sigma and misplacement must be >= 0, mistake rate in [0, 1]");
    const processing::SurfaceQuery query(scan.V, scan.F);
    Random r(o.seed);
    OperatorClicks out;
    Positions target = truth;
    if (o.mistake_rate > 0 && r.uniform() < o.mistake_rate) {
        OperatorMistake m;
        m.landmark = r.index(48);
        if (r.uniform() < 0.5) {
            m.kind = "swap";
            do { m.other = r.index(48); } while (m.other == m.landmark);
            target.row(m.landmark) = truth.row(m.other);
            target.row(m.other) = truth.row(m.landmark);
        } else {
            m.kind = "misplace";
            const double a = r.uniform(0.0, 2.0 * 3.14159265358979323846);
            target(m.landmark, 0) += o.misplace_mm * std::cos(a);
            target(m.landmark, 1) += o.misplace_mm * std::sin(a);
        }
        out.mistakes.push_back(m);
    }
    out.landmarks.resize(48, 3);
    for (int i = 0; i < 48; ++i) {
        // The operator clicks on a frontal view: the error lies in the view plane (x, y).
        const Eigen::Vector3d p = target.row(i).transpose() + Eigen::Vector3d(o.click_sigma_mm * r.normal(), o.click_sigma_mm * r.normal(), 0.0);
        const auto hit = query.closest_point(p);
        out.landmarks.row(i) = (hit ? hit->point : p).transpose();
    }
    return out;
}

}  // namespace facestation::sim
