#pragma once
// Classical fixed-step Runge-Kutta 4 for dx/dt = f(x, u(t)), where u(t) is an
// exogenous forcing (for the plant: the time-dependent disturbance D(t)).
//
// The interval dt is split into `substeps` equal RK4 steps. The forcing is
// evaluated at the stage times t_i, t_i + h/2, t_i + h only: the two middle
// stages share u(t_i + h/2), and a sub-step's end value is the next sub-step's
// start value, so u is called 2 * substeps + 1 times instead of 4 * substeps.
// With fixed-size Eigen vectors every stage lives on the stack: nothing allocates.

#include <utility>

namespace quadrobust {

//
// `first_derivative`, if given, is f(x, u(t)) already computed by the caller (the
// simulator evaluates the plant at the step start anyway); it replaces the first
// stage of the first sub-step.
template <typename Vector, typename Derivative, typename Forcing>
Vector rk4_integrate(Derivative&& f, Forcing&& u, double t, const Vector& x, double dt,
                     int substeps, const Vector* first_derivative = nullptr) {
  const double h = dt / substeps;
  Vector y = x;
  auto u_start = u(t);
  for (int i = 0; i < substeps; ++i) {
    const double t_i = t + i * h;
    const auto u_mid = u(t_i + 0.5 * h);
    const auto u_end = u(t_i + h);
    const Vector k1 = (i == 0 && first_derivative) ? *first_derivative : f(y, u_start);
    const Vector k2 = f(Vector(y + (0.5 * h) * k1), u_mid);
    const Vector k3 = f(Vector(y + (0.5 * h) * k2), u_mid);
    const Vector k4 = f(Vector(y + h * k3), u_end);
    y += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    u_start = std::move(u_end);
  }
  return y;
}

}  // namespace quadrobust
