// R(Theta) is a rotation; T(Theta) maps body rates to the Euler rates that a
// numerical derivative of R gives.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include "quadrobust/model/rotations.hpp"

namespace quadrobust {
namespace {

const Eigen::Vector3d kAngles[] = {{0.0, 0.0, 0.0}, {0.3, -0.2, 1.1}, {-1.0, 0.9, -2.5},
                                   {2.8, 1.3, 0.4}, {0.05, -1.4, 3.0}};

TEST(Rotations, RotationMatrixIsOrthonormalWithUnitDeterminant) {
  for (const auto& e : kAngles) {
    const Eigen::Matrix3d r = rotation_matrix(e);
    EXPECT_LT((r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-14);
    EXPECT_NEAR(r.determinant(), 1.0, 1e-14);
    EXPECT_LT((body_z_axis(e) - r.col(2)).norm(), 1e-15);
  }
}

TEST(Rotations, RotationMatrixIsZYXComposition) {
  for (const auto& e : kAngles) {
    const Eigen::Matrix3d zyx = (Eigen::AngleAxisd(e.z(), Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(e.y(), Eigen::Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(e.x(), Eigen::Vector3d::UnitX()))
                                    .toRotationMatrix();
    EXPECT_LT((rotation_matrix(e) - zyx).cwiseAbs().maxCoeff(), 1e-14);
  }
}

TEST(Rotations, EulerRateMatrixAgreesWithNumericalDerivativeOfR) {
  // Along Theta(t) = Theta0 + t Theta_dot, body rates satisfy S(omega) = R^T dR/dt.
  // T(Theta) omega must give back Theta_dot.
  const Eigen::Vector3d theta_dot(0.7, -0.4, 1.3);
  for (const auto& e : kAngles) {
    const double h = 1e-6;
    const Eigen::Matrix3d rdot =
        (rotation_matrix(e + h * theta_dot) - rotation_matrix(e - h * theta_dot)) / (2 * h);
    const Eigen::Matrix3d s = rotation_matrix(e).transpose() * rdot;
    const Eigen::Vector3d omega(s(2, 1), s(0, 2), s(1, 0));
    EXPECT_LT((s + s.transpose()).cwiseAbs().maxCoeff(), 1e-8);  // skew, as it must be
    EXPECT_LT((euler_rate_matrix(e) * omega - theta_dot).norm(), 1e-7) << e.transpose();
    EXPECT_LT((body_rate_matrix(e) * theta_dot - omega).norm(), 1e-7);
  }
}

TEST(Rotations, BodyRateMatrixInvertsEulerRateMatrix) {
  for (const auto& e : kAngles) {
    EXPECT_LT((body_rate_matrix(e) * euler_rate_matrix(e) - Eigen::Matrix3d::Identity())
                  .cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(Rotations, SkewGivesCrossProduct) {
  const Eigen::Vector3d a(1.0, -2.0, 0.5), b(0.3, 0.7, -1.2);
  EXPECT_LT((skew(a) * b - a.cross(b)).norm(), 1e-15);
}

}  // namespace
}  // namespace quadrobust

namespace quadrobust {
namespace {

TEST(Rotations, EulerAccelerationsAgreeWithNumericalDerivative) {
  // Along omega(t) = omega0 + t omega_dot and Theta(t) with Theta_dot = T omega, the
  // Euler accelerations are d/dt (T(Theta) omega).
  const Eigen::Vector3d omega(0.4, -0.7, 1.1), omega_dot(2.0, -1.5, 0.5);
  for (const auto& e : kAngles) {
    if (std::abs(e.y()) > 1.3) continue;  // keep away from the singularity for the difference
    const EulerTrig trig(e);
    const Eigen::Vector3d e_dot = trig.euler_rates(omega);
    const double h = 1e-6;
    const Eigen::Vector3d numeric =
        (EulerTrig(e + h * e_dot).euler_rates(omega + h * omega_dot) -
         EulerTrig(e - h * e_dot).euler_rates(omega - h * omega_dot)) / (2 * h);
    EXPECT_LT((trig.euler_accelerations(omega, omega_dot) - numeric).norm(), 1e-7) << e.transpose();
  }
}

}  // namespace
}  // namespace quadrobust

namespace quadrobust {
namespace {

TEST(Rotations, ShiftedTrigEqualsFreshTrig) {
  const Eigen::Vector3d deltas[] = {{1e-4, -3e-3, 2e-3}, {0.049, -0.05, 0.0}, {0.2, 0.0, -0.3}};
  for (const auto& e : kAngles) {
    const EulerTrig base(e);
    for (const auto& d : deltas) {
      const EulerTrig a = base.shifted(e, d), b(e + d);
      for (double diff : {a.sf - b.sf, a.cf - b.cf, a.st - b.st, a.ct - b.ct, a.sp - b.sp, a.cp - b.cp}) {
        EXPECT_LT(std::abs(diff), 4e-16) << e.transpose() << " / " << d.transpose();
      }
    }
  }
}

}  // namespace
}  // namespace quadrobust
