#pragma once
// Classical fixed-step Runge-Kutta 4 for any Eigen vector type.
//
// `f(t, x)` returns dx/dt. Fixed-size vectors keep every stage on the stack, so
// a step allocates nothing. rk4_integrate() splits one interval into
// `substeps` equal RK4 steps (the plant is usually integrated finer than the
// controller runs).

#include <stdexcept>
#include <string>

namespace quadrobust {

template <typename Vector, typename Derivative>
Vector rk4_step(Derivative&& f, double t, const Vector& x, double h) {
  const Vector k1 = f(t, x);
  const Vector k2 = f(t + 0.5 * h, Vector(x + (0.5 * h) * k1));
  const Vector k3 = f(t + 0.5 * h, Vector(x + (0.5 * h) * k2));
  const Vector k4 = f(t + h, Vector(x + h * k3));
  return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

template <typename Vector, typename Derivative>
Vector rk4_integrate(Derivative&& f, double t, const Vector& x, double dt, int substeps) {
  if (!(dt > 0.0)) {
    throw std::invalid_argument("rk4_integrate: dt (" + std::to_string(dt) + ") must be > 0");
  }
  if (substeps < 1) {
    throw std::invalid_argument("rk4_integrate: substeps (" + std::to_string(substeps) +
                                ") must be >= 1");
  }
  const double h = dt / substeps;
  Vector y = x;
  for (int i = 0; i < substeps; ++i) y = rk4_step(f, t + i * h, y, h);
  return y;
}

}  // namespace quadrobust
