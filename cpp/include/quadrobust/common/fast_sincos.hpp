#pragma once
// sin and cos of one angle together, for the simulator's hot loop.
//
// Why not std::sin/std::cos: a closed-loop step needs about 30 of them (Euler-angle
// trigonometry at every RK4 stage, the periodic disturbance), about a fifth of the
// step. Here the argument is reduced to r in [-pi/4, pi/4] by a three-part
// Cody-Waite subtraction of k pi/2 (constants of fdlibm's __ieee754_rem_pio2), and
// sin r, cos r come from their Taylor polynomials to r^15 / r^16, whose truncation
// error (< 5e-17) is below the rounding of the result. Accurate to a few ulp for
// |x| < 1e6 rad; larger arguments fall back to the standard library. The result is
// the same on every platform with IEEE doubles (no libm dependence).

#include <cmath>

namespace quadrobust {

inline void fast_sincos(double x, double& sin_x, double& cos_x) {
  if (!(std::abs(x) < 1e6)) {  // also NaN and infinities
    sin_x = std::sin(x);
    cos_x = std::cos(x);
    return;
  }
  constexpr double kTwoOverPi = 6.36619772367581382433e-01;
  constexpr double kPio2Part1 = 1.57079632673412561417e+00;   // first 33 bits of pi/2
  constexpr double kPio2Part2 = 6.07710050630396597660e-11;   // next 33 bits
  constexpr double kPio2Part3 = 2.02226624879595063154e-21;   // pi/2 - part1 - part2
  // Round x 2/pi to the nearest integer by adding and subtracting 1.5 * 2^52 (exact for
  // |x 2/pi| < 2^51): std::nearbyint is a library call on baseline x86-64 (no SSE4.1).
  constexpr double kRoundMagic = 6755399441055744.0;
  const double shifted = x * kTwoOverPi + kRoundMagic;  // IEEE: not reassociated without -ffast-math
  const double k = shifted - kRoundMagic;
  const double r = ((x - k * kPio2Part1) - k * kPio2Part2) - k * kPio2Part3;
  const double r2 = r * r;
  // sin r = r (1 - r^2/3! + r^4/5! - ... - r^14/15!), cos r = 1 - r^2/2! + ... + r^16/16!
  const double s =
      r + r * r2 *
              (-1.0 / 6.0 +
               r2 * (1.0 / 120.0 +
                     r2 * (-1.0 / 5040.0 +
                           r2 * (1.0 / 362880.0 +
                                 r2 * (-1.0 / 39916800.0 +
                                       r2 * (1.0 / 6227020800.0 + r2 * (-1.0 / 1307674368000.0)))))));
  const double c =
      1.0 + r2 * (-0.5 +
                  r2 * (1.0 / 24.0 +
                        r2 * (-1.0 / 720.0 +
                              r2 * (1.0 / 40320.0 +
                                    r2 * (-1.0 / 3628800.0 +
                                          r2 * (1.0 / 479001600.0 +
                                                r2 * (-1.0 / 87178291200.0 +
                                                      r2 * (1.0 / 20922789888000.0))))))));
  switch (static_cast<long long>(k) & 3) {
    case 0: sin_x = s; cos_x = c; break;
    case 1: sin_x = c; cos_x = -s; break;
    case 2: sin_x = -s; cos_x = -c; break;
    default: sin_x = -c; cos_x = s; break;
  }
}

}  // namespace quadrobust
