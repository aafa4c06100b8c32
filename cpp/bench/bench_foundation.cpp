// Prints the cost of the foundation's hot-loop pieces, in ns per call:
// one RK4 plant step (with and without the eq 8.1 + 8.2 periodic disturbance
// evaluated at the stage times), one Dryden gust sample, one wind-field sample,
// one IMU sample. Each figure is the best of several repetitions of a long
// loop (the least disturbed by the rest of the machine); results feed a checksum
// so the compiler cannot drop the work.
//
//   ./build/<dir>/bench_foundation            (built when QUADROBUST_BUILD_BENCHMARKS=ON)

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>

#include "quadrobust/environment/dryden_turbulence.hpp"
#include "quadrobust/environment/periodic_disturbance.hpp"
#include "quadrobust/environment/wind_field.hpp"
#include "quadrobust/model/quadrotor.hpp"
#include "quadrobust/sensors/imu.hpp"

namespace {

double checksum = 0.0;

double best_ns_per_call(const std::function<void(long)>& loop, long calls, int repetitions = 7) {
  double best = 1e300;
  for (int r = 0; r < repetitions; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    loop(calls);
    const auto t1 = std::chrono::steady_clock::now();
    best = std::min(best, std::chrono::duration<double, std::nano>(t1 - t0).count() / calls);
  }
  return best;
}

}  // namespace

int main() {
  using namespace quadrobust;
  const double dt = 1e-3;
  const long calls = 1'000'000;
  const Quadrotor plant{QuadrotorParams{}};
  PlantInput input;
  input.rotor_speed_command =
      plant.mixer().allocate({plant.params().hover_thrust(), 0.01, -0.01, 0.001}).rotor_speeds;
  input.wind_velocity << 1.0, 0.5, 0.0;

  const double rk4 = best_ns_per_call([&](long n) {
    QuadrotorState s = plant.hover_state({0, 0, 1});
    for (long k = 0; k < n; ++k) s = plant.step(s, input, dt);
    checksum += s.x.sum();
  }, calls);

  const PeriodicDisturbance periodic = PeriodicDisturbance::thesis();
  const double rk4_periodic = best_ns_per_call([&](long n) {
    QuadrotorState s = plant.hover_state({0, 0, 1});
    auto extra = [&](double t) { return periodic.evaluate(t); };
    for (long k = 0; k < n; ++k) s = plant.step(s, input, k * dt, dt, 1, extra);
    checksum += s.x.sum();
  }, calls);

  DrydenTurbulence dryden(DrydenParams::moderate(10.0), 5.0, dt, 1);
  const double gust = best_ns_per_call([&](long n) {
    Eigen::Vector3d acc = Eigen::Vector3d::Zero();
    for (long k = 0; k < n; ++k) acc += dryden.step();
    checksum += acc.sum();
  }, calls);

  WindParams wind_params;
  wind_params.mean_velocity << 4.0, 3.0, 0.0;
  wind_params.turbulence_enabled = true;
  wind_params.turbulence = DrydenParams::moderate(10.0);
  WindField wind(wind_params, dt, 2);
  const double wind_ns = best_ns_per_call([&](long n) {
    Eigen::Vector3d acc = Eigen::Vector3d::Zero();
    for (long k = 0; k < n; ++k) acc += wind.step();
    checksum += acc.sum();
  }, calls);

  Imu imu(ImuParams{}, dt, 3);
  const QuadrotorState hover = plant.hover_state({0, 0, 1});
  const StateVector deriv = plant.derivative(hover.x, input);
  const double imu_ns = best_ns_per_call([&](long n) {
    double acc = 0.0;
    for (long k = 0; k < n; ++k) {
      const ImuMeasurement m = imu.sample(hover, deriv);
      acc += m.accel.z() + m.gyro.x() + m.mag.y() + m.yaw;
    }
    checksum += acc;
  }, calls);

  std::printf("quadrobust foundation benchmark (best of 7 x %ld calls, dt = 1 ms)\n", calls);
  std::printf("  RK4 plant step (1 substep)                 %8.1f ns\n", rk4);
  std::printf("  RK4 plant step + eq 8.1/8.2 at stage times %8.1f ns\n", rk4_periodic);
  std::printf("  Dryden gust sample (u, v, w)               %8.1f ns\n", gust);
  std::printf("  Wind field sample (mean + rotated gust)    %8.1f ns\n", wind_ns);
  std::printf("  IMU sample (accel, gyro, mag, yaw)         %8.1f ns\n", imu_ns);
  std::printf("  (checksum %.6g)\n", checksum);
  return 0;
}
