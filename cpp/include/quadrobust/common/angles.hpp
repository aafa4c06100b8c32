#pragma once
// Angle wrapping shared by the estimators, controllers and sensors.

#include <cmath>

namespace quadrobust {

/// angle wrapped to (-pi, pi]. Angles already inside (the common case in the loop) are
/// returned as they are; others go through std::remainder, which is exact.
inline double wrap_angle(double angle) {
  constexpr double kPi = 3.141592653589793238462643383;
  constexpr double kTwoPi = 6.283185307179586476925286767;
  if (angle > -kPi && angle <= kPi) return angle;
  double wrapped = std::remainder(angle, kTwoPi);  // [-pi, pi]
  if (wrapped <= -kPi) wrapped += kTwoPi;
  return wrapped;
}

}  // namespace quadrobust
