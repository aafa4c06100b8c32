#include "quadrobust/sim/reference_trajectory.hpp"

#include <cmath>

#include "quadrobust/common/fast_sincos.hpp"
#include "quadrobust/common/validation.hpp"

namespace quadrobust {

void ReferenceParams::validate() const {
  constexpr const char* kOwner = "ReferenceParams";
  require_finite(kOwner, "center", center);
  if (kind == ReferenceKind::helix) {
    require_positive(kOwner, "radius", radius);
    require_finite(kOwner, "angular_rate", angular_rate);
    require_finite(kOwner, "climb_rate", climb_rate);
  }
}

PositionReference evaluate_reference(const ReferenceParams& params, double t) {
  PositionReference ref;
  ref.position = params.center;
  ref.velocity.setZero();
  ref.acceleration.setZero();
  if (params.kind == ReferenceKind::helix) {
    const double w = params.angular_rate, r = params.radius;
    double s, c;
    fast_sincos(w * t, s, c);  // the closed loop evaluates this every step
    ref.position += Eigen::Vector3d(r * c, r * s, params.climb_rate * t);
    ref.velocity << -r * w * s, r * w * c, params.climb_rate;
    ref.acceleration << -r * w * w * c, -r * w * w * s, 0.0;
  }
  return ref;
}

}  // namespace quadrobust
