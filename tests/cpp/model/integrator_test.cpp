// rk4_integrate on a forced linear ODE with a closed-form solution:
// x' = -a x + sin(w t), x(0) = x0.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>

#include "quadrobust/model/integrator.hpp"

namespace quadrobust {
namespace {

using V1 = Eigen::Matrix<double, 1, 1>;
constexpr double kA = 2.0, kW = 5.0, kX0 = 1.0;

double exact(double t) {
  const double c = kX0 + kW / (kA * kA + kW * kW);
  return c * std::exp(-kA * t) + (kA * std::sin(kW * t) - kW * std::cos(kW * t)) / (kA * kA + kW * kW);
}

double integrate(double dt, int substeps, int* forcing_calls) {
  auto f = [](const V1& x, double u) { return V1(-kA * x(0) + u); };
  auto u = [forcing_calls](double t) {
    ++*forcing_calls;
    return std::sin(kW * t);
  };
  V1 x(kX0);
  const int n = static_cast<int>(std::lround(2.0 / dt));
  for (int k = 0; k < n; ++k) x = rk4_integrate(f, u, k * dt, x, dt, substeps);
  return x(0);
}

TEST(Rk4Integrate, FourthOrderWithTimeDependentForcing) {
  int calls = 0;
  double previous = 0.0;
  for (double dt : {0.04, 0.02, 0.01}) {  // w dt <= 0.2: the asymptotic range
    const double error = std::abs(integrate(dt, 1, &calls) - exact(2.0));
    if (previous > 0.0) {
      EXPECT_NEAR(std::log2(previous / error), 4.0, 0.25) << dt;
    }
    previous = error;
  }
}

TEST(Rk4Integrate, SubstepsEqualFinerStepsAndReuseForcing) {
  int calls_coarse = 0, calls_fine = 0;
  const double coarse = integrate(0.1, 4, &calls_coarse);
  const double fine = integrate(0.025, 1, &calls_fine);
  EXPECT_NEAR(coarse, fine, 1e-14);
  EXPECT_EQ(calls_coarse, 20 * (2 * 4 + 1));  // 2 substeps+1 per call, 20 calls
  EXPECT_EQ(calls_fine, 80 * 3);
}

}  // namespace
}  // namespace quadrobust
