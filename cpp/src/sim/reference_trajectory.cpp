#include "quadrobust/sim/reference_trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "quadrobust/common/fast_sincos.hpp"
#include "quadrobust/common/validation.hpp"

namespace quadrobust {

namespace {

constexpr const char* kOwner = "ReferenceParams";
constexpr double kPi = 3.14159265358979323846;

[[noreturn]] void throw_shape(const char* field, Eigen::Index rows, const std::string& rule) {
  throw std::invalid_argument(std::string(kOwner) + "." + field + " (" + std::to_string(rows) +
                              " rows) must " + rule);
}

/// True when the samples are consistent enough to build a spline from (the checks of
/// validate() on time and position, without throwing).
bool spline_inputs_ok(const ReferenceParams& p) {
  const Eigen::Index n = p.sample_time.size();
  if (n < 2 || p.sample_position.rows() != n) return false;
  if (!p.sample_time.allFinite() || !p.sample_position.allFinite()) return false;
  for (Eigen::Index i = 0; i + 1 < n; ++i) {
    if (!(p.sample_time[i + 1] > p.sample_time[i])) return false;
  }
  return true;
}

/// Segment index i with t_i <= t <= t_{i+1}, for t inside [t_0, t_{N-1}].
Eigen::Index segment_of(const Eigen::VectorXd& time, double t) {
  const double* begin = time.data();
  const double* end = begin + time.size();
  // first sample strictly after t, minus one; clamped so that t = t_{N-1} uses the last segment
  const auto after = std::upper_bound(begin + 1, end - 1, t);
  return static_cast<Eigen::Index>(after - begin) - 1;
}

}  // namespace

Eigen::MatrixX3d not_a_knot_spline_velocities(const Eigen::VectorXd& time,
                                              const Eigen::MatrixX3d& position) {
  const Eigen::Index N = time.size();
  Eigen::MatrixX3d m(N, 3);
  const Eigen::VectorXd h = time.tail(N - 1) - time.head(N - 1);
  Eigen::MatrixX3d delta(N - 1, 3);  // divided differences (p_{i+1} - p_i) / h_i
  for (Eigen::Index i = 0; i + 1 < N; ++i) delta.row(i) = (position.row(i + 1) - position.row(i)) / h[i];
  if (N == 2) {  // the straight line
    m.row(0) = m.row(1) = delta.row(0);
    return m;
  }
  if (N == 3) {  // not-a-knot with three points: the one parabola through them
    const Eigen::RowVector3d c = (delta.row(1) - delta.row(0)) / (h[0] + h[1]);  // half its p''
    m.row(0) = delta.row(0) - c * h[0];
    m.row(1) = delta.row(0) + c * h[0];
    m.row(2) = delta.row(1) + c * h[1];
    return m;
  }
  // Slope form of the C2 conditions at the interior knots i = 1 .. n-1 (n = N - 1):
  //   h_i m_{i-1} + 2 (h_{i-1} + h_i) m_i + h_{i-1} m_{i+1} = 3 (h_i d_{i-1} + h_{i-1} d_i)
  // and the not-a-knot ends (third derivative continuous at t_1 and t_{n-1}):
  //   h_1 m_0 + (h_0 + h_1) m_1 = ((h_0 + 2 (h_0 + h_1)) h_1 d_0 + h_0^2 d_1) / (h_0 + h_1)
  //   (h_{n-2} + h_{n-1}) m_{n-1} + h_{n-2} m_n
  //       = (h_{n-1}^2 d_{n-2} + (2 (h_{n-2} + h_{n-1}) + h_{n-1}) h_{n-2} d_{n-1}) / (h_{n-2} + h_{n-1}).
  // The end rows are not diagonally dominant; subtracting each from its neighbour row
  // eliminates m_0 and m_n and leaves a diagonally dominant tridiagonal system in
  // m_1 .. m_{n-1}, solved by the Thomas algorithm without pivoting; m_0 and m_n follow.
  const Eigen::Index n = N - 1;
  const double x31 = h[0] + h[1], xn = h[n - 2] + h[n - 1];
  const Eigen::RowVector3d b_first = ((h[0] + 2.0 * x31) * h[1] * delta.row(0) + h[0] * h[0] * delta.row(1)) / x31;
  const Eigen::RowVector3d b_last =
      (h[n - 1] * h[n - 1] * delta.row(n - 2) + (2.0 * xn + h[n - 1]) * h[n - 2] * delta.row(n - 1)) / xn;
  const Eigen::Index k = n - 1;  // unknowns m_1 .. m_{n-1}
  Eigen::VectorXd lower(k), diag(k), upper(k);
  Eigen::MatrixX3d rhs(k, 3);
  for (Eigen::Index j = 0; j < k; ++j) {
    const Eigen::Index i = j + 1;
    lower[j] = h[i];
    diag[j] = 2.0 * (h[i - 1] + h[i]);
    upper[j] = h[i - 1];
    rhs.row(j) = 3.0 * (h[i] * delta.row(i - 1) + h[i - 1] * delta.row(i));
  }
  // row of m_1 minus the first end row (its m_0 coefficient h_1 equals lower[0])
  diag[0] -= x31;
  rhs.row(0) -= b_first;
  lower[0] = 0.0;
  // row of m_{n-1} minus the last end row (its m_n coefficient h_{n-2} equals upper[k-1])
  diag[k - 1] -= xn;
  rhs.row(k - 1) -= b_last;
  upper[k - 1] = 0.0;
  // (for N = 4, k = 2, both corrections hit different rows: 1 and n - 1 = 2)
  for (Eigen::Index j = 1; j < k; ++j) {
    const double w = lower[j] / diag[j - 1];
    diag[j] -= w * upper[j - 1];
    rhs.row(j) -= w * rhs.row(j - 1);
  }
  m.row(k) = rhs.row(k - 1) / diag[k - 1];
  for (Eigen::Index j = k - 2; j >= 0; --j) m.row(j + 1) = (rhs.row(j) - upper[j] * m.row(j + 2)) / diag[j];
  m.row(0) = (b_first - x31 * m.row(1)) / h[1];
  m.row(n) = (b_last - xn * m.row(n - 1)) / h[n - 2];
  return m;
}

void ReferenceParams::update_spline() {
  if (sample_velocity.rows() != 0 || !spline_inputs_ok(*this)) {
    spline_velocity.resize(0, 3);
    return;
  }
  spline_velocity = not_a_knot_spline_velocities(sample_time, sample_position);
}

ReferenceParams ReferenceParams::sampled(const Eigen::VectorXd& time, const Eigen::MatrixX3d& position,
                                         const Eigen::MatrixX3d& velocity,
                                         const Eigen::MatrixX3d& acceleration, const Eigen::VectorXd& yaw) {
  ReferenceParams p;
  p.kind = ReferenceKind::sampled;
  p.sample_time = time;
  p.sample_position = position;
  p.sample_velocity = velocity;
  p.sample_acceleration = acceleration;
  p.sample_yaw = yaw;
  p.update_spline();
  return p;
}

void ReferenceParams::validate() const {
  require_finite(kOwner, "center", center);
  if (kind == ReferenceKind::helix) {
    require_positive(kOwner, "radius", radius);
    require_finite(kOwner, "angular_rate", angular_rate);
    require_finite(kOwner, "climb_rate", climb_rate);
  }
  if (kind == ReferenceKind::lemniscate) {
    require_positive(kOwner, "half_width", half_width);
    require_positive(kOwner, "period", period);
  }
  if (kind != ReferenceKind::sampled) {
    // Samples given to another kind would not be flown: refuse them rather than hover
    // (or circle) while the user thinks the samples fly. The defaults are the "not given".
    const ReferenceParams defaults;
    const auto refuse_unless_default = [&](const char* field, bool is_default) {
      if (!is_default) {
        throw std::invalid_argument(std::string(kOwner) + "." + field +
                                    " must be left at its default unless kind is 'sampled' "
                                    "(samples of another kind are not flown)");
      }
    };
    refuse_unless_default("sample_time", sample_time.size() == defaults.sample_time.size() &&
                                             sample_time == defaults.sample_time);
    refuse_unless_default("sample_position", sample_position.rows() == defaults.sample_position.rows() &&
                                                 sample_position == defaults.sample_position);
    refuse_unless_default("sample_velocity", sample_velocity.rows() == 0);
    refuse_unless_default("sample_acceleration", sample_acceleration.rows() == 0);
    refuse_unless_default("sample_yaw", sample_yaw.size() == 0);
    return;
  }

  const Eigen::Index n = sample_time.size();
  if (n < 2) {
    throw std::invalid_argument(std::string(kOwner) + ".sample_time (" + std::to_string(n) +
                                " samples) must have at least 2 samples");
  }
  // Field names are formatted only for the sample that fails (a long recording is checked
  // at every validate(), i.e. before every run).
  const auto name_of = [](const char* name, Eigen::Index i) { return std::string(name) + "[" + std::to_string(i) + "]"; };
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!std::isfinite(sample_time[i])) require_finite(kOwner, name_of("sample_time", i), sample_time[i]);
    if (i > 0 && !(sample_time[i] > sample_time[i - 1])) {
      throw_invalid_field(kOwner, name_of("sample_time", i), sample_time[i],
                          "be > sample_time[" + std::to_string(i - 1) + "] (" +
                              format_value(sample_time[i - 1]) + "): times strictly increasing");
    }
  }
  const std::string n_rows = "have " + std::to_string(n) + " rows, one per sample_time";
  if (sample_position.rows() != n) throw_shape("sample_position", sample_position.rows(), n_rows);
  const auto require_finite_rows = [](const char* name, const Eigen::MatrixX3d& m) {
    for (Eigen::Index i = 0; i < m.rows(); ++i) {
      for (int j = 0; j < 3; ++j) {
        if (std::isfinite(m(i, j))) continue;
        require_finite(kOwner, std::string(name) + "[" + std::to_string(i) + ", " + std::to_string(j) + "]",
                       m(i, j));
      }
    }
  };
  require_finite_rows("sample_position", sample_position);
  const std::string optional_rows = "have 0 rows (not given) or " + std::to_string(n) + ", one per sample_time";
  if (sample_velocity.rows() != 0 && sample_velocity.rows() != n) {
    throw_shape("sample_velocity", sample_velocity.rows(), optional_rows);
  }
  require_finite_rows("sample_velocity", sample_velocity);
  if (sample_acceleration.rows() != 0 && sample_acceleration.rows() != n) {
    throw_shape("sample_acceleration", sample_acceleration.rows(), optional_rows);
  }
  if (sample_acceleration.rows() != 0 && sample_velocity.rows() == 0) {
    throw_shape("sample_acceleration", sample_acceleration.rows(),
                "be empty when sample_velocity is not given (the quintic Hermite needs both; "
                "positions alone give the cubic spline)");
  }
  require_finite_rows("sample_acceleration", sample_acceleration);
  if (sample_yaw.size() != 0 && sample_yaw.size() != n) {
    throw std::invalid_argument(std::string(kOwner) + ".sample_yaw (" + std::to_string(sample_yaw.size()) +
                                " samples) must have 0 (not given) or " + std::to_string(n) +
                                ", one per sample_time");
  }
  for (Eigen::Index i = 0; i < sample_yaw.size(); ++i) {
    if (!std::isfinite(sample_yaw[i])) require_finite(kOwner, name_of("sample_yaw", i), sample_yaw[i]);
    if (i > 0 && std::abs(sample_yaw[i] - sample_yaw[i - 1]) > kPi) {
      throw_invalid_field(kOwner, name_of("sample_yaw", i), sample_yaw[i],
                          "be within pi of sample_yaw[" + std::to_string(i - 1) + "] (" +
                              format_value(sample_yaw[i - 1]) + "): yaw samples must be unwrapped");
    }
  }
  if (sample_velocity.rows() == 0) {
    // Exact comparison is right: the same deterministic computation on the same inputs.
    if (spline_velocity.rows() != n ||
        spline_velocity != not_a_knot_spline_velocities(sample_time, sample_position)) {
      throw std::invalid_argument(
          std::string(kOwner) +
          ".spline_velocity is missing or stale for these sample_time / sample_position: call "
          "update_spline() after editing the samples in C++ (ReferenceParams::sampled() and the "
          "Python binding do it)");
    }
  }
}

PositionReference evaluate_reference(const ReferenceParams& params, double t) {
  PositionReference ref;
  ref.position = params.center;
  ref.velocity.setZero();
  ref.acceleration.setZero();
  switch (params.kind) {
    case ReferenceKind::hover:
      break;
    case ReferenceKind::helix: {
      const double w = params.angular_rate, r = params.radius;
      double s, c;
      fast_sincos(w * t, s, c);  // the closed loop evaluates this every step
      ref.position += Eigen::Vector3d(r * c, r * s, params.climb_rate * t);
      ref.velocity << -r * w * s, r * w * c, params.climb_rate;
      ref.acceleration << -r * w * w * c, -r * w * w * s, 0.0;
      break;
    }
    case ReferenceKind::lemniscate: {
      const double a = params.half_width, w = 2.0 * kPi / params.period;
      double s, c;
      fast_sincos(w * t, s, c);
      const double s2 = 2.0 * s * c, c2 = c * c - s * s;  // sin 2th, cos 2th
      ref.position += Eigen::Vector3d(a * s, 0.5 * a * s2, 0.0);
      ref.velocity << a * w * c, a * w * c2, 0.0;
      ref.acceleration << -a * w * w * s, -2.0 * a * w * w * s2, 0.0;
      break;
    }
    case ReferenceKind::sampled: {
      const Eigen::VectorXd& time = params.sample_time;
      const Eigen::Index n = time.size();
      if (!(t >= time[0])) {  // before the first sample (and NaN): hold it
        ref.position = params.sample_position.row(0).transpose();
        break;
      }
      if (t > time[n - 1]) {
        ref.position = params.sample_position.row(n - 1).transpose();
        break;
      }
      const bool velocity_given = params.sample_velocity.rows() != 0;
      const Eigen::MatrixX3d& knot_velocity = velocity_given ? params.sample_velocity : params.spline_velocity;
      if (knot_velocity.rows() != n) {
        throw std::logic_error(
            "evaluate_reference: sampled reference without its spline (call "
            "ReferenceParams::update_spline() and validate() first)");
      }
      const Eigen::Index i = segment_of(time, t);
      const double h = time[i + 1] - time[i], s = (t - time[i]) / h;
      const Eigen::Vector3d p0 = params.sample_position.row(i).transpose();
      const Eigen::Vector3d p1 = params.sample_position.row(i + 1).transpose();
      const Eigen::Vector3d c1 = h * knot_velocity.row(i).transpose();
      const Eigen::Vector3d e1 = h * knot_velocity.row(i + 1).transpose();  // h v_{i+1}
      // p(s) = p0 + c1 s + c2 s^2 + c3 s^3 + c4 s^4 + c5 s^5 (c4 = c5 = 0 for the cubic)
      Eigen::Vector3d c2, c3, c4 = Eigen::Vector3d::Zero(), c5 = Eigen::Vector3d::Zero();
      if (params.sample_acceleration.rows() != 0) {
        // quintic Hermite: with D = p1 - p0 - c1 - c2, E = h v1 - c1 - 2 c2,
        // F = h^2 a1 - 2 c2, the end conditions give c3 = 10D - 4E + F/2,
        // c4 = -15D + 7E - F, c5 = 6D - 3E + F/2.
        c2 = 0.5 * h * h * params.sample_acceleration.row(i).transpose();
        const Eigen::Vector3d D = p1 - p0 - c1 - c2, E = e1 - c1 - 2.0 * c2,
                              F = h * h * params.sample_acceleration.row(i + 1).transpose() - 2.0 * c2;
        c3 = 10.0 * D - 4.0 * E + 0.5 * F;
        c4 = -15.0 * D + 7.0 * E - F;
        c5 = 6.0 * D - 3.0 * E + 0.5 * F;
      } else {  // cubic Hermite
        c2 = 3.0 * (p1 - p0) - 2.0 * c1 - e1;
        c3 = 2.0 * (p0 - p1) + c1 + e1;
      }
      ref.position = p0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))));
      ref.velocity = (c1 + s * (2.0 * c2 + s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5)))) / h;
      ref.acceleration = (2.0 * c2 + s * (6.0 * c3 + s * (12.0 * c4 + s * 20.0 * c5))) / (h * h);
      break;
    }
  }
  return ref;
}

std::optional<double> evaluate_reference_yaw(const ReferenceParams& params, double t) {
  if (params.kind != ReferenceKind::sampled || params.sample_yaw.size() == 0) return std::nullopt;
  const Eigen::VectorXd& time = params.sample_time;
  const Eigen::Index n = time.size();
  if (!(t >= time[0])) return params.sample_yaw[0];
  if (t > time[n - 1]) return params.sample_yaw[n - 1];
  const Eigen::Index i = segment_of(time, t);
  const double s = (t - time[i]) / (time[i + 1] - time[i]);
  return params.sample_yaw[i] + s * (params.sample_yaw[i + 1] - params.sample_yaw[i]);
}

}  // namespace quadrobust
