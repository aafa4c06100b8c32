#pragma once
// A PeriodicDisturbance sampled on a uniform time grid t_n = n * spacing, as the
// closed loop needs it (the RK4 stage times of fixed control steps). Each series'
// fundamental phasor e^{i theta(t_n)}, theta = integral_0^t w0, is advanced by one
// complex rotation e^{i Dtheta_n} per grid point instead of a new sincos, where
// Dtheta_n = integral over [t_n, t_n+1] of w0 exactly:
//   constant       the rotation is fixed (as before the drifting kinds existed);
//   steps          fixed within a step segment; the interval that holds a step time gets
//                  its exact integral (one sincos) and the next segment's rotation too;
//   ramp           Dtheta_n grows linearly along the ramp (by slope h^2 per point), so the
//                  rotation is itself rotated by the constant e^{i slope h^2} (and
//                  recomputed exactly every kRampRotationRefresh points); the intervals at
//                  the ramp's start and end get their exact integral;
//   wobble         the increment is itself a sinusoid of t: no cheaper recurrence, so the
//                  phasor is the closed form theta(t_n) (three sincos per point), equal to
//                  PeriodicDisturbance::evaluate to the last bit;
//   rotor_locked   w0 = rotor_ratio x the mean rotor speed the loop supplies with
//                  set_rotor_speed(), held until the next call; the rotation is recomputed
//                  at each call and the phase is also summed (compensated, modulo 2 pi) for
//                  re-anchoring.
// Every kAnchorInterval points each phasor (and a ramp's rotation) is re-anchored to the
// closed form (rotor_locked: to the summed phase), so rounding cannot accumulate.

#include <cstddef>
#include <limits>
#include <vector>

#include "quadrobust/environment/periodic_disturbance.hpp"

namespace quadrobust {

class PeriodicSampler {
 public:
  static constexpr long kAnchorInterval = 1024;
  /// A ramp's rotation is recomputed exactly this often (one sincos per 16 points).
  static constexpr long kRampRotationRefresh = 16;

  /// spacing [s] > 0; disturbance.validate_sampling(spacing, max_rotor_speed) must hold
  /// (max_rotor_speed [rad/s]: the vehicle's QuadrotorParams::rotor_speed_max, needed only
  /// when a series is rotor_locked). Keeps a reference to `disturbance`, which must outlive
  /// the sampler and not change while it is used.
  PeriodicSampler(const PeriodicDisturbance& disturbance, double spacing,
                  double max_rotor_speed = std::numeric_limits<double>::quiet_NaN());

  /// D at the current grid point t_n.
  const Vector6d& value() const { return value_; }
  /// Index n and time n * spacing of the current grid point.
  long index() const { return index_; }
  double time() const { return static_cast<double>(index_) * spacing_; }
  double spacing() const { return spacing_; }
  /// Moves to t_{n+1} and returns D there. Allocates nothing. Throws std::logic_error if
  /// a series is rotor_locked and set_rotor_speed() was never called.
  const Vector6d& advance();

  /// True if a series is rotor_locked: call set_rotor_speed() before advancing.
  bool needs_rotor_speed() const { return needs_rotor_speed_; }
  /// The mean true rotor speed [rad/s] (finite, >= 0) to hold over the grid intervals
  /// advanced from now on: w0 = rotor_ratio x speed for every rotor_locked series (others
  /// ignore it). The closed loop calls it once per control step, before that step's
  /// advance() calls. One sincos per rotor_locked series; allocates nothing. Throws
  /// std::invalid_argument if the speed is negative or non-finite, or puts a series'
  /// highest harmonic at or above the grid's Nyquist frequency.
  void set_rotor_speed(double mean_rotor_speed);
  /// The last speed given to set_rotor_speed (NaN before the first call).
  double rotor_speed() const { return rotor_speed_; }

  /// Number of series (in the disturbance's series() order).
  std::size_t series_count() const { return kind_.size(); }
  /// The true fundamental w0 [rad/s] of series k at the current grid point (rotor_locked:
  /// rotor_ratio x the held rotor speed, NaN before set_rotor_speed). For logging against
  /// a frequency estimate; allocates nothing. k out of range: std::out_of_range.
  double fundamental(std::size_t k) const;

 private:
  void anchor();
  void exact_rotation(std::size_t k, double t);
  void prepare_rotation(std::size_t k);
  void accumulate_locked_phase(std::size_t k);

  const PeriodicDisturbance& disturbance_;
  double spacing_;
  double nyquist_;
  long index_ = 0;
  bool needs_rotor_speed_ = false;
  double rotor_speed_ = std::numeric_limits<double>::quiet_NaN();
  // Per series: kind, base fundamental, phasor, rotation over the next interval.
  std::vector<FundamentalKind> kind_;
  std::vector<double> fundamental_, sin_, cos_, sin_step_, cos_step_;
  // ramp: rotation of the rotation, e^{i slope h^2}.
  std::vector<double> sin_chirp_, cos_chirp_;
  // ramp and steps: breakpoints of series k are breaks_[break_begin_[k] .. break_end_[k]),
  // next_break_[k] the first one after t_{n-1}.
  std::vector<double> breaks_;
  std::vector<std::size_t> break_begin_, break_end_, next_break_;
  // rotor_locked: w0, its increment w0 h and the phase summed modulo 2 pi, compensated
  // (value = locked_phase_ + locked_phase_low_).
  std::vector<double> locked_fundamental_, locked_increment_, locked_phase_, locked_phase_low_;
  Vector6d value_;
};

}  // namespace quadrobust
