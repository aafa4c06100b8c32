#include "quadrobust/model/rotations.hpp"

#include <cmath>

#include "quadrobust/common/fast_sincos.hpp"

namespace quadrobust {

EulerTrig::EulerTrig(const Eigen::Vector3d& euler) {
  fast_sincos(euler.x(), sf, cf);
  fast_sincos(euler.y(), st, ct);
  fast_sincos(euler.z(), sp, cp);
}

namespace {

/// sin and cos of a small angle d (|d| <= 0.05): Taylor to d^7 and d^8.
inline void small_sincos(double d, double& s, double& c) {
  const double d2 = d * d;
  s = d * (1.0 + d2 * (-1.0 / 6.0 + d2 * (1.0 / 120.0 + d2 * (-1.0 / 5040.0))));
  c = 1.0 + d2 * (-0.5 + d2 * (1.0 / 24.0 + d2 * (-1.0 / 720.0 + d2 * (1.0 / 40320.0))));
}

inline void add_angle(double& s, double& c, double d) {
  double sd, cd;
  small_sincos(d, sd, cd);
  const double s_new = s * cd + c * sd;
  c = c * cd - s * sd;
  s = s_new;
}

}  // namespace

EulerTrig EulerTrig::shifted(const Eigen::Vector3d& euler, const Eigen::Vector3d& delta) const {
  constexpr double kSmall = 0.05;
  if (!(delta.cwiseAbs().maxCoeff() <= kSmall)) return EulerTrig(euler + delta);
  EulerTrig t = *this;
  add_angle(t.sf, t.cf, delta.x());
  add_angle(t.st, t.ct, delta.y());
  add_angle(t.sp, t.cp, delta.z());
  return t;
}

Eigen::Matrix3d EulerTrig::rotation() const {
  Eigen::Matrix3d r;
  r << cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf,
       sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf,
       -st,     ct * sf,                ct * cf;
  return r;
}

Eigen::Matrix3d rotation_matrix(const Eigen::Vector3d& euler) { return EulerTrig(euler).rotation(); }

Eigen::Vector3d body_z_axis(const Eigen::Vector3d& euler) { return EulerTrig(euler).body_z(); }

Eigen::Matrix3d euler_rate_matrix(const Eigen::Vector3d& euler) {
  const double cf = std::cos(euler.x()), sf = std::sin(euler.x());
  const double ct = std::cos(euler.y()), tt = std::tan(euler.y());
  Eigen::Matrix3d t;
  t << 1.0, sf * tt, cf * tt,
       0.0, cf,      -sf,
       0.0, sf / ct, cf / ct;
  return t;
}

Eigen::Matrix3d body_rate_matrix(const Eigen::Vector3d& euler) {
  const double cf = std::cos(euler.x()), sf = std::sin(euler.x());
  const double ct = std::cos(euler.y()), st = std::sin(euler.y());
  Eigen::Matrix3d w;
  w << 1.0, 0.0, -st,
       0.0, cf,  sf * ct,
       0.0, -sf, cf * ct;
  return w;
}

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0.0, -v.z(), v.y(),
       v.z(), 0.0, -v.x(),
       -v.y(), v.x(), 0.0;
  return s;
}

}  // namespace quadrobust
