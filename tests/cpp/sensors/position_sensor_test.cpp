// Tests of the position sensor (cpp/include/quadrobust/sensors/position_sensor.hpp).

#include "quadrobust/sensors/position_sensor.hpp"

#include <gtest/gtest.h>

#include "expect_invalid.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "quadrobust/common/validation.hpp"

namespace quadrobust {
namespace {

using quadrobust::testing::expect_invalid;

constexpr double kSigmas = 4.0;
constexpr Eigen::Index kSamples = 20000;

RowMatrix<16> repeated(const QuadrotorState& s, Eigen::Index n) {
  RowMatrix<16> rows(n, 16);
  rows.rowwise() = s.x.transpose();
  return rows;
}

QuadrotorState at(const Eigen::Vector3d& position) {
  QuadrotorState s;
  s.position() = position;
  s.euler() = Eigen::Vector3d(0.1, -0.2, 0.3);
  return s;
}


TEST(PositionSensorTest, MeanIsPositionPlusBiasAndStdIsNoiseStd) {
  PositionSensorParams p;
  p.noise_std = Eigen::Vector3d(0.01, 0.02, 0.005);
  p.bias = Eigen::Vector3d(0.03, -0.01, 0.02);
  PositionSensor sensor(p, 8);
  const QuadrotorState s = at(Eigen::Vector3d(1.0, 2.0, -3.0));
  const RowMatrix<3> out = sensor.sample_series(repeated(s, kSamples));
  const Eigen::Vector3d mean = out.colwise().mean().transpose();
  const double n = static_cast<double>(kSamples);
  const double rel_tol = kSigmas / std::sqrt(2.0 * (n - 1.0));
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(mean(i), s.position()(i) + p.bias(i), kSigmas * p.noise_std(i) / std::sqrt(n)) << i;
    const double sd = std::sqrt((out.col(i).array() - mean(i)).square().sum() / (n - 1.0));
    EXPECT_NEAR(sd / p.noise_std(i), 1.0, rel_tol) << "axis " << i;
    std::printf("[ figure ] position axis %d: (mean - truth - bias)/SE = %.2f, std/noise_std = %.4f\n",
                i, (mean(i) - s.position()(i) - p.bias(i)) / (p.noise_std(i) / std::sqrt(n)),
                sd / p.noise_std(i));
  }
  EXPECT_EQ(sensor.bias(), p.bias);
}

TEST(PositionSensorTest, NoiseFreeIsTruthPlusBiasAndTruthUntouched) {
  PositionSensorParams p;
  p.noise_std.setZero();
  p.bias = Eigen::Vector3d(0.1, 0.2, 0.3);
  PositionSensor sensor(p, 0);
  const QuadrotorState s = at(Eigen::Vector3d(-1.0, 0.5, 2.0));
  const QuadrotorState before = s;
  EXPECT_EQ(sensor.sample(s), s.position() + p.bias);
  EXPECT_EQ(s.x, before.x);
}

TEST(PositionSensorTest, SameSeedIdenticalDifferentSeedDiffersResetRestarts) {
  const QuadrotorState s = at(Eigen::Vector3d(0.0, 0.0, 1.0));
  const RowMatrix<16> rows = repeated(s, 500);
  PositionSensor a(PositionSensorParams{}, 5), b(PositionSensorParams{}, 5), c(PositionSensorParams{}, 6);
  const RowMatrix<3> ra = a.sample_series(rows);
  EXPECT_EQ(ra, b.sample_series(rows));
  EXPECT_NE(ra, c.sample_series(rows));
  a.reset(5);
  for (Eigen::Index k = 0; k < rows.rows(); ++k) ASSERT_EQ(a.sample(s), ra.row(k).transpose());
}

TEST(PositionSensorParamsTest, DefaultsValid) { EXPECT_NO_THROW(PositionSensorParams{}.validate()); }

TEST(PositionSensorParamsTest, EveryFieldComponentRejectsNaNAndNoiseRejectsNegative) {
  for (int i = 0; i < 3; ++i) {
    const std::string idx = "[" + std::to_string(i) + "]";
    PositionSensorParams p;
    p.noise_std(i) = std::nan("");
    expect_invalid([&] { p.validate(); }, "PositionSensorParams.noise_std" + idx + " (nan)");
    expect_invalid([&] { PositionSensor(p, 0); }, "PositionSensorParams.noise_std" + idx + " (nan)");
    p.noise_std(i) = -0.01;
    expect_invalid([&] { p.validate(); },
                   "PositionSensorParams.noise_std" + idx + " (-0.01) must be finite and >= 0");
    p = PositionSensorParams{};
    p.bias(i) = std::nan("");
    expect_invalid([&] { p.validate(); }, "PositionSensorParams.bias" + idx + " (nan)");
    p.bias(i) = -0.5;  // a negative bias is fine
    EXPECT_NO_THROW(p.validate());
  }
}

}  // namespace
}  // namespace quadrobust
