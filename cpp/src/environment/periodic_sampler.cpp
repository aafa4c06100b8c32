#include "quadrobust/environment/periodic_sampler.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "quadrobust/common/fast_sincos.hpp"
#include "quadrobust/common/validation.hpp"

namespace quadrobust {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;
constexpr double kTwoPiLow = 2.4492935982947064e-16;  // 2 pi - kTwoPi
constexpr const char* kOwner = "PeriodicSampler";
}  // namespace

PeriodicSampler::PeriodicSampler(const PeriodicDisturbance& disturbance, double spacing,
                                 double max_rotor_speed)
    : disturbance_(disturbance), spacing_(spacing) {
  require_positive(kOwner, "spacing", spacing);
  disturbance.validate_sampling(spacing, max_rotor_speed);
  nyquist_ = kPi / spacing;
  const std::size_t n = disturbance.series().size();
  kind_.resize(n);
  fundamental_.resize(n);
  sin_.resize(n);
  cos_.resize(n);
  sin_step_.assign(n, 0.0);
  cos_step_.assign(n, 1.0);
  sin_chirp_.assign(n, 0.0);
  cos_chirp_.assign(n, 1.0);
  break_begin_.resize(n);
  break_end_.resize(n);
  next_break_.resize(n);
  locked_fundamental_.assign(n, std::numeric_limits<double>::quiet_NaN());
  locked_increment_.assign(n, 0.0);
  locked_phase_.assign(n, 0.0);
  locked_phase_low_.assign(n, 0.0);
  for (std::size_t k = 0; k < n; ++k) {
    const HarmonicSeries& series = disturbance.series()[k];
    const FundamentalSchedule& schedule = series.schedule;
    kind_[k] = schedule.kind;
    fundamental_[k] = series.fundamental;
    if (kind_[k] == FundamentalKind::constant) {
      fast_sincos(fundamental_[k] * spacing, sin_step_[k], cos_step_[k]);
    } else if (kind_[k] == FundamentalKind::ramp) {
      // Dtheta_{n+1} - Dtheta_n = slope h^2 on the ramp: the rotation turns by that angle.
      const double slope = (schedule.ramp_final - series.fundamental) /
                           (schedule.ramp_end - schedule.ramp_start);
      fast_sincos(slope * spacing * spacing, sin_chirp_[k], cos_chirp_[k]);
    } else if (kind_[k] == FundamentalKind::rotor_locked) {
      needs_rotor_speed_ = true;
    }
    break_begin_[k] = breaks_.size();
    for (double b : schedule.breakpoints()) breaks_.push_back(b);
    break_end_[k] = breaks_.size();
    next_break_[k] = break_begin_[k];
  }
  anchor();
}

void PeriodicSampler::exact_rotation(std::size_t k, double t) {
  // The rotation over [t_n, t_n+1]. Inside one piece of w0(t) (constant or linear) the
  // integral is exactly h w0(t_n + h/2), with h the nominal spacing: the grid the sampler
  // walks is n h, and the difference of the rounded times t_n+1 - t_n would carry their
  // rounding (~ulp(t), a relative 1e-12 at t = 200 s) into every later rotation. An
  // interval holding a breakpoint gets the piecewise integral between the two times (its
  // rounding then enters once, not per point).
  const double t_next = static_cast<double>(index_ + 1) * spacing_;
  const FundamentalSchedule& schedule = disturbance_.series()[k].schedule;
  bool split = false;
  for (std::size_t j = next_break_[k]; j < break_end_[k] && breaks_[j] < t_next; ++j) {
    split = split || breaks_[j] > t;
  }
  const double increment = split ? schedule.phase_increment(fundamental_[k], t, t_next)
                                 : spacing_ * schedule.fundamental_at(fundamental_[k], t + 0.5 * spacing_);
  fast_sincos(increment, sin_step_[k], cos_step_[k]);
}

void PeriodicSampler::prepare_rotation(std::size_t k) {
  // Sets the rotation over [t_n, t_n+1] from the one over [t_n-1, t_n]. Both intervals
  // lie in one piece of w0(t) unless a breakpoint falls strictly inside (t_n-1, t_n+1);
  // then the rotation is recomputed.
  const double t_prev = static_cast<double>(index_ - 1) * spacing_;
  const double t_next = static_cast<double>(index_ + 1) * spacing_;
  std::size_t& nb = next_break_[k];
  while (nb < break_end_[k] && breaks_[nb] <= t_prev) ++nb;
  if (nb < break_end_[k] && breaks_[nb] < t_next) {
    exact_rotation(k, time());
    return;
  }
  // Past the ramp's start and before its end: the increment grows by slope h^2. The
  // rotation of a rotation drifts quadratically in the number of points (its rounding
  // error grows linearly and the phasor integrates it): recomputed every
  // kRampRotationRefresh points that keeps the phasor's drift at the 1e-13 rad level.
  if (kind_[k] == FundamentalKind::ramp && nb - break_begin_[k] == 1) {
    if (index_ % kRampRotationRefresh == 0) {
      exact_rotation(k, time());
      return;
    }
    const double s = sin_step_[k] * cos_chirp_[k] + cos_step_[k] * sin_chirp_[k];
    const double c = cos_step_[k] * cos_chirp_[k] - sin_step_[k] * sin_chirp_[k];
    // Back onto the unit circle to first order (1 - e)^(-1/2) ~ 1 + e/2: the tiny chirp's
    // cosine, 1 - 2e-13 rounded, is off the circle by 1e-16 each time, and the phasor
    // integrates a rotation's magnitude error into its amplitude (2e-11 at harmonic 10).
    const double g = 1.5 - 0.5 * (s * s + c * c);
    sin_step_[k] = s * g;
    cos_step_[k] = c * g;
  }
  // Otherwise (a constant piece of a ramp or a step segment) the rotation stays.
}

void PeriodicSampler::anchor() {
  const double t = time();
  const double t_prev = static_cast<double>(index_ - 1) * spacing_;
  for (std::size_t k = 0; k < kind_.size(); ++k) {
    const FundamentalSchedule& schedule = disturbance_.series()[k].schedule;
    switch (kind_[k]) {
      case FundamentalKind::constant:
        fast_sincos(fundamental_[k] * t, sin_[k], cos_[k]);
        break;
      case FundamentalKind::ramp:
      case FundamentalKind::steps: {
        fast_sincos(schedule.phase_at(fundamental_[k], t), sin_[k], cos_[k]);
        std::size_t& nb = next_break_[k];
        while (nb < break_end_[k] && breaks_[nb] <= t_prev) ++nb;
        exact_rotation(k, t);
        break;
      }
      case FundamentalKind::wobble:
        fast_sincos(schedule.phase_at(fundamental_[k], t), sin_[k], cos_[k]);
        break;
      case FundamentalKind::rotor_locked:
        fast_sincos(locked_phase_[k] + locked_phase_low_[k], sin_[k], cos_[k]);
        break;
    }
  }
  value_ = disturbance_.evaluate_at_phases(sin_.data(), cos_.data());
}

void PeriodicSampler::set_rotor_speed(double mean_rotor_speed) {
  require_nonnegative(kOwner, "rotor_speed", mean_rotor_speed);
  for (std::size_t k = 0; k < kind_.size(); ++k) {
    if (kind_[k] != FundamentalKind::rotor_locked) continue;
    const HarmonicSeries& series = disturbance_.series()[k];
    const double w = series.schedule.rotor_ratio * mean_rotor_speed;
    const double top = static_cast<double>(series.harmonics()) * w;
    if (!(top < nyquist_)) {
      throw_invalid_field(kOwner, "rotor_speed", mean_rotor_speed,
                          "keep series[" + std::to_string(k) + "]'s highest harmonic " +
                              std::to_string(series.harmonics()) + " x rotor_ratio x speed = " +
                              format_value(top) + " rad/s below the grid's Nyquist frequency " +
                              format_value(nyquist_) + " rad/s");
    }
  }
  rotor_speed_ = mean_rotor_speed;
  for (std::size_t k = 0; k < kind_.size(); ++k) {
    if (kind_[k] != FundamentalKind::rotor_locked) continue;
    const double w = disturbance_.series()[k].schedule.rotor_ratio * mean_rotor_speed;
    locked_fundamental_[k] = w;
    locked_increment_[k] = w * spacing_;
    fast_sincos(locked_increment_[k], sin_step_[k], cos_step_[k]);
  }
}

void PeriodicSampler::accumulate_locked_phase(std::size_t k) {
  // Compensated (two-sum) accumulation of w0 h: adding the same increment over and over
  // rounds the same way each time, and a plain sum drifted by 1e-11 rad per 100 s.
  // The phase is kept in (-pi, pi]: a subtraction of 2 pi from a value in (pi, 2 pi) is
  // exact (Sterbenz), and 2 pi's rounding is carried in the low part.
  const double y = locked_increment_[k] + locked_phase_low_[k];
  const double hi = locked_phase_[k];
  const double sum = hi + y;
  const double b = sum - hi;
  locked_phase_low_[k] = (hi - (sum - b)) + (y - b);
  locked_phase_[k] = sum;
  if (locked_phase_[k] > kPi) {
    locked_phase_[k] -= kTwoPi;
    locked_phase_low_[k] -= kTwoPiLow;
  }
}

const Vector6d& PeriodicSampler::advance() {
  if (needs_rotor_speed_ && std::isnan(rotor_speed_)) {
    throw std::logic_error(
        "PeriodicSampler.advance: a series is rotor_locked but no rotor speed was given; "
        "call set_rotor_speed() first (the closed loop does it once per control step)");
  }
  ++index_;
  for (std::size_t k = 0; k < kind_.size(); ++k) {
    if (kind_[k] == FundamentalKind::rotor_locked) accumulate_locked_phase(k);
  }
  if (index_ % kAnchorInterval == 0) {
    anchor();
    return value_;
  }
  for (std::size_t k = 0; k < kind_.size(); ++k) {
    if (kind_[k] == FundamentalKind::wobble) {
      fast_sincos(disturbance_.series()[k].schedule.phase_at(fundamental_[k], time()), sin_[k],
                  cos_[k]);
      continue;
    }
    const double s = sin_[k] * cos_step_[k] + cos_[k] * sin_step_[k];
    cos_[k] = cos_[k] * cos_step_[k] - sin_[k] * sin_step_[k];
    sin_[k] = s;
    if (kind_[k] == FundamentalKind::ramp || kind_[k] == FundamentalKind::steps) prepare_rotation(k);
  }
  value_ = disturbance_.evaluate_at_phases(sin_.data(), cos_.data());
  return value_;
}

double PeriodicSampler::fundamental(std::size_t k) const {
  if (k >= kind_.size()) {
    throw std::out_of_range("PeriodicSampler.fundamental: series index " + std::to_string(k) +
                            " out of range (" + std::to_string(kind_.size()) + " series)");
  }
  switch (kind_[k]) {
    case FundamentalKind::constant:
      return fundamental_[k];
    case FundamentalKind::rotor_locked:
      return locked_fundamental_[k];
    default:
      return disturbance_.series()[k].schedule.fundamental_at(fundamental_[k], time());
  }
}

}  // namespace quadrobust
