#include "quadrobust/sim/simulation_log.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <utility>

namespace quadrobust {
namespace {

SimulationLog filled_log(long n) {
  SimulationLog log;
  log.allocate(n);
  for (long k = 0; k < n; ++k) {
    log.time(k) = 0.001 * static_cast<double>(k);
    log.position.row(k) << 1.0 * k, 2.0 * k, 3.0 * k;
    log.attitude_command.row(k).setConstant(-1.0 * k);
    log.status(k) = static_cast<int>(k % 3);
    log.steps = k + 1;
  }
  log.message = "filled";
  return log;
}

TEST(SimulationLog, AllocateGivesSeriesOfNRowsThatDoNotOverlap) {
  SimulationLog log;
  log.allocate(5000);  // ~2.9 MB: the huge-page path
  EXPECT_EQ(log.rows(), 5000);
  EXPECT_EQ(log.steps, 0);
  EXPECT_EQ(log.position.rows(), 5000);
  EXPECT_EQ(log.rate_covariance.cols(), 6);
  EXPECT_EQ(log.status.rows(), 5000);
  // Writing every series with a distinct value and reading them back finds no overlap.
  log.reference_position.setConstant(9.0);
  log.time.setConstant(1.0);
  log.position.setConstant(2.0);
  log.velocity.setConstant(3.0);
  log.gyro_bias_estimate.setConstant(4.0);
  log.controls.setConstant(5.0);
  log.attitude_command.setConstant(6.0);
  log.allocation_iterations.setConstant(7);
  log.status.setConstant(8);
  EXPECT_EQ(log.time.minCoeff(), 1.0);
  EXPECT_EQ(log.position.maxCoeff(), 2.0);
  EXPECT_EQ(log.velocity.minCoeff(), 3.0);
  EXPECT_EQ(log.gyro_bias_estimate.maxCoeff(), 4.0);
  EXPECT_EQ(log.controls.minCoeff(), 5.0);
  EXPECT_EQ(log.attitude_command.maxCoeff(), 6.0);
  EXPECT_EQ(log.allocation_iterations.minCoeff(), 7);
  EXPECT_EQ(log.status.maxCoeff(), 8);
  EXPECT_EQ(log.reference_position.minCoeff(), 9.0);
}

TEST(SimulationLog, NegativeRowCountIsRejected) {
  SimulationLog log;
  EXPECT_THROW(log.allocate(-1), std::invalid_argument);
  log.allocate(0);
  EXPECT_EQ(log.rows(), 0);
}

TEST(SimulationLog, TruncateKeepsTheFilledRows) {
  SimulationLog log = filled_log(100);
  log.steps = 40;
  log.truncate(log.steps);
  EXPECT_EQ(log.rows(), 40);
  EXPECT_EQ(log.position.rows(), 40);
  EXPECT_EQ(log.position(39, 2), 3.0 * 39);
  EXPECT_EQ(log.status(39), 0);
}

TEST(SimulationLog, CopiesAreDeepAndMovesHandTheBlockOver) {
  SimulationLog original = filled_log(3000);
  original.steps = 2500;
  original.truncate(original.steps);
  SimulationLog copy = original;
  EXPECT_NE(copy.position.data(), original.position.data());
  EXPECT_EQ(copy.rows(), 2500);
  EXPECT_EQ(copy.message, "filled");
  EXPECT_TRUE(copy.position == original.position);
  EXPECT_TRUE(copy.status == original.status);
  copy.position(0, 0) = 99.0;
  EXPECT_EQ(original.position(0, 0), 0.0);

  const double* const block = original.position.data();
  SimulationLog moved = std::move(original);
  EXPECT_EQ(moved.position.data(), block);
  EXPECT_EQ(moved.rows(), 2500);
  EXPECT_EQ(moved.attitude_command(2499, 3), -2499.0);
  EXPECT_EQ(original.rows(), 0);  // NOLINT(bugprone-use-after-move): documented state

  copy = moved;  // copy assignment over a log that owned a block
  EXPECT_EQ(copy.position(0, 0), 0.0);
  EXPECT_EQ(copy.steps, 2500);
}

}  // namespace
}  // namespace quadrobust
