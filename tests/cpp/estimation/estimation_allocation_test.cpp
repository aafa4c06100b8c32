// CascadeEstimator::update / update_attitude / update_magnetometer (and so the EKF and
// the rate KF steps) allocate nothing. This file replaces (counting_allocator.hpp) the global operator new/delete
// of the estimation test executable with counting versions (one executable per area, so
// no other area is affected; the other estimation tests only see a counter).
#include <gtest/gtest.h>

#include <cmath>

#include "counting_allocator.hpp"
#include "quadrobust/estimation/cascade_estimator.hpp"

namespace {
using quadrobust::testing::g_allocations;
}  // namespace

namespace quadrobust {
namespace {

TEST(EstimationAllocation, CascadeUpdatesAllocateNothing) {
  CascadeEstimatorParams params;
  params.ekf.accel_lowpass_cutoff = 5.0;
  params.ekf.accel_gate_mode = AccelGateMode::inflate;
  CascadeEstimator est(params, 1e-3);  // construction may allocate
  double sink = 0.0;
  const long before = g_allocations.load();
  for (int k = 0; k < 5000; ++k) {
    ImuMeasurement m;
    m.gyro = Eigen::Vector3d(0.1 * std::sin(0.01 * k), 0.05, -0.02);
    m.accel = Eigen::Vector3d(0.2, -0.1, 9.8 + std::sin(0.3 * k));
    m.mag = Eigen::Vector3d(0.25, 0.01, -0.43);
    m.yaw = 0.01;
    sink += est.update(m, Eigen::Vector3d(0, 0, 1)).euler_accelerations.sum();
    sink += est.update_attitude(m.gyro, m.accel, 1.1e-3).euler.sum();
    sink += est.update_magnetometer(m.mag) ? 1.0 : 0.0;
    sink += est.ekf_covariance_diagonal().sum() + est.rate_covariance_diagonal().sum();
  }
  est.reset(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d(0.1, 0, 0));
  EXPECT_EQ(g_allocations.load(), before);
  EXPECT_TRUE(std::isfinite(sink));
}

}  // namespace
}  // namespace quadrobust

#include "quadrobust/estimation/bias_augmented_ekf.hpp"

namespace quadrobust {
namespace {

TEST(EstimationAllocation, BiasAugmentedEkfUpdatesAllocateNothing) {
  BiasAugmentedEkfParams params;
  params.aiding_timeout = 0.05;  // both the aided and the unaided paths
  BiasAugmentedEkf ekf(params);  // construction may allocate
  ekf.reset(Eigen::Vector3d(0.1, -0.05, 0.3), Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 1));
  double sink = 0.0;
  const long before = quadrobust::testing::g_allocations.load();
  for (int k = 0; k < 5000; ++k) {
    const Eigen::Vector3d w(0.1 * std::sin(0.01 * k), 0.05, -0.02), f(0.2, -0.1, 9.8 + std::sin(0.3 * k));
    ekf.predict(w, f, 5e-3);
    if ((k / 100) % 2 == 0 && k % 20 == 0) {
      sink += ekf.update_velocity(Eigen::Vector3d(0.01, 0.0, 0.0));
      sink += ekf.update_position(Eigen::Vector3d(0.0, 0.0, 1.0));
    }
    if (k % 10 == 0) sink += ekf.update_magnetometer(Eigen::Vector3d(0.25, 0.01, -0.43)) ? 1.0 : 0.0;
    sink += ekf.euler().sum() + ekf.covariance_diagonal().sum() + ekf.accel_bias().sum();
  }
  EXPECT_GT(ekf.unaided_steps(), 0u);
  EXPECT_EQ(quadrobust::testing::g_allocations.load(), before);
  EXPECT_TRUE(std::isfinite(sink));
}

}  // namespace
}  // namespace quadrobust
