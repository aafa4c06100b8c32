#pragma once
// Periodic disturbances D(t) on the six channels of eq 3.26:
// [D_X, D_Y, D_Z] [m/s^2] (world) and [D_phi, D_theta, D_psi] [rad/s^2] (body).
//
// Building block: a harmonic series  s(t) = sum_{j=1..N} a_j sin(j w0 t + phi_j).
// Evaluation costs one sin and one cos of w0 t per series; the higher harmonics
// follow by complex rotation, e^{i j w0 t} = e^{i (j-1) w0 t} e^{i w0 t}, and
// sin(j theta + phi) = sin(j theta) cos(phi) + cos(j theta) sin(phi) with
// a cos(phi), a sin(phi) precomputed. (Complex rotation rather than the Chebyshev
// three-term recurrence: its rounding error grows only linearly in j and does not
// blow up near theta = 0 or pi.)
//
// A PeriodicDisturbance is S series, a 6 x S gain matrix mapping the series values
// onto the channels and a constant offset per channel, so a series shared by
// several channels (eq 8.1 acts identically on X, Y, Z) is evaluated once:
//   D(t) = offset + gains * [s_1(t), ..., s_S(t)]'.
// The thesis presets:
//   eq 8.1: D_{X,Y,Z}         = sum_{j=1..10} sin(15 j t)          [m/s^2], w0 = 15 rad/s
//   eq 8.2: D_{phi,theta,psi} = sum_{j=1..5} 2 sin(2 pi 15 j t)    [rad/s^2], w0 = 30 pi rad/s
//
// A drifting fundamental (FundamentalSchedule): w0 may move with time (a ramp, steps, a
// sinusoidal wobble, or locked to the rotor speed). Every harmonic then keeps its phase
// continuous: the series is s(t) = sum_j a_j sin(j theta(t) + phi_j) with the phase
// theta(t) = integral_0^t w0(tau) dtau, never w0(t) t (which would jump, and whose
// derivative is not w0). For the ramp, the steps and the wobble theta(t) has a closed form,
// so evaluate(t) stays exact; for rotor_locked w0 depends on the flight, which only the
// closed loop knows: evaluate(t) refuses it and PeriodicSampler integrates the phase from
// the rotor speed the loop supplies (PeriodicSampler::set_rotor_speed).

#include <Eigen/Core>
#include <cstddef>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "quadrobust/common/eigen_types.hpp"

namespace quadrobust {


/// How a series' fundamental w0(t) moves. `base` below is the series' `fundamental`.
enum class FundamentalKind {
  constant,     ///< w0 = base (eq 8.1/8.2)
  ramp,         ///< base until ramp_start, linear to ramp_final at ramp_end, ramp_final after
  steps,        ///< base until step_times[0], then step_values[i] from step_times[i] on
  wobble,       ///< base + wobble_amplitude sin(wobble_rate t + wobble_phase)
  rotor_locked  ///< rotor_ratio x the mean true rotor speed, supplied by the closed loop
};

/// The time law of a series' fundamental. Only the fields of `kind` are used; the others
/// must still be finite (they are kept, so switching kind back restores them).
struct FundamentalSchedule {
  FundamentalKind kind = FundamentalKind::constant;
  double ramp_final = 0.0;          ///< ramp: w0 at and after ramp_end [rad/s] > 0
  double ramp_start = 0.0;          ///< ramp: [s] >= 0, where w0 leaves base
  double ramp_end = 0.0;            ///< ramp: [s] > ramp_start, where w0 reaches ramp_final
  std::vector<double> step_times;   ///< steps: [s] >= 0, strictly increasing, at least one
  std::vector<double> step_values;  ///< steps: w0 [rad/s] > 0 from step_times[i] on (same size)
  double wobble_amplitude = 0.0;    ///< wobble: A [rad/s], 0 <= A < base (w0 stays > 0)
  double wobble_rate = 0.0;         ///< wobble: [rad/s] > 0
  double wobble_phase = 0.0;        ///< wobble: [rad]
  double rotor_ratio = 1.0;         ///< rotor_locked: w0 / mean rotor speed, > 0

  /// The rules above that do not involve base. Throws std::invalid_argument naming
  /// FundamentalSchedule.<field>, its value and the rule.
  void validate() const;
  /// validate() plus the rules involving base (> 0; wobble: amplitude < base), errors
  /// named <owner>.<field>.
  void validate_for(double base, const std::string& owner) const;

  /// w0(t) [rad/s]. rotor_locked: std::invalid_argument (the rotor speed is the loop's).
  double fundamental_at(double base, double t) const;
  /// theta(t) = integral_0^t w0 [rad], closed form. rotor_locked: std::invalid_argument.
  double phase_at(double base, double t) const;
  /// integral_{t_begin}^{t_end} w0 [rad], computed piecewise (not as a difference of two
  /// phase_at values, which would cost the rounding of theta ~ w0 t on a small increment).
  double phase_increment(double base, double t_begin, double t_end) const;
  /// The largest w0 the schedule reaches [rad/s]; rotor_locked: rotor_ratio x
  /// max_rotor_speed (NaN if max_rotor_speed is NaN: unknown).
  double max_fundamental(double base, double max_rotor_speed) const;
  /// Times where w0(t) is not smooth (ramp: start, end; steps: step_times), ascending.
  std::vector<double> breakpoints() const;

  static FundamentalSchedule ramp(double final_fundamental, double start, double end);
  static FundamentalSchedule steps(std::vector<double> times, std::vector<double> values);
  static FundamentalSchedule wobble(double amplitude, double rate, double phase = 0.0);
  static FundamentalSchedule rotor_locked(double ratio);

  bool operator==(const FundamentalSchedule& other) const;
  bool operator!=(const FundamentalSchedule& other) const { return !(*this == other); }
};

/// Name of a FundamentalKind ("constant", "ramp", ...).
const char* to_string(FundamentalKind kind);

/// sum_{j=1..N} a_j sin(j theta(t) + phi_j), theta(t) = integral_0^t w0 (= w0 t when the
/// schedule is constant).
struct HarmonicSeries {
  double fundamental = 1.0;        ///< w0 [rad/s], finite and > 0 (the schedule's base; unused by rotor_locked)
  std::vector<double> amplitudes;  ///< a_j, j = 1..N [unit of the channel it drives], finite
  std::vector<double> phases;      ///< phi_j [rad], finite; empty = all zero, else size N
  FundamentalSchedule schedule;    ///< how w0 moves; default constant = fundamental

  HarmonicSeries() = default;
  /// HarmonicSeries{w0, amplitudes, phases} as before schedules existed (constant w0).
  HarmonicSeries(double fundamental_, std::vector<double> amplitudes_, std::vector<double> phases_ = {},
                 FundamentalSchedule schedule_ = {})
      : fundamental(fundamental_),
        amplitudes(std::move(amplitudes_)),
        phases(std::move(phases_)),
        schedule(std::move(schedule_)) {}

  /// Throws std::invalid_argument naming the field, its value and the rule.
  void validate() const;
  /// Number of harmonics N.
  std::size_t harmonics() const { return amplitudes.size(); }
  /// s(t), by the same recurrence. Convenience only: it recomputes cos/sin of the
  /// phases on each call; PeriodicDisturbance precomputes them for the hot loop.
  /// rotor_locked: std::invalid_argument.
  double evaluate(double t) const;
  /// One sine a sin(w t + phi): a series with one term and w0 = w.
  static HarmonicSeries sine(double amplitude, double frequency, double phase = 0.0);

  bool operator==(const HarmonicSeries& other) const;
  bool operator!=(const HarmonicSeries& other) const { return !(*this == other); }
};

class PeriodicDisturbance {
 public:
  using GainMatrix = Eigen::Matrix<double, 6, Eigen::Dynamic>;

  /// D(t) = 0.
  PeriodicDisturbance();
  /// gains is 6 x series.size(); offset is added to every sample. All validated.
  PeriodicDisturbance(std::vector<HarmonicSeries> series, const GainMatrix& gains,
                      const Vector6d& offset = Vector6d::Zero());

  /// D(t): 6 channels. One sin/cos per series (a wobble: three); allocates nothing.
  /// Throws std::invalid_argument if a series is rotor_locked (sample it with
  /// PeriodicSampler, which is given the rotor speed).
  Vector6d evaluate(double t) const;
  /// D at each of `times` [s] as an (n, 6) matrix.
  RowMatrix<6> evaluate_series(const Eigen::Ref<const Eigen::VectorXd>& times) const;

  /// Builders (return *this for chaining). channel in 0..5 = X, Y, Z, phi, theta, psi.
  /// Adds `series` scaled by `gain` on one channel.
  PeriodicDisturbance& add_series(int channel, const HarmonicSeries& series, double gain = 1.0);
  /// Adds `series` on all six channels with per-channel gains.
  PeriodicDisturbance& add_series(const HarmonicSeries& series, const Vector6d& gains);
  /// Adds amplitude sin(frequency t + phase) on one channel (frequency [rad/s] > 0).
  PeriodicDisturbance& add_sine(int channel, double amplitude, double frequency,
                                double phase = 0.0);
  /// Adds a constant to the offsets.
  PeriodicDisturbance& add_offset(const Vector6d& offset);

  /// Sum of sines on one channel: sum_i amplitudes[i] sin(frequencies[i] t + phases[i])
  /// (phases empty = zero). Each sine costs one sin/cos; for harmonics of one
  /// fundamental a HarmonicSeries is cheaper.
  static PeriodicDisturbance sum_of_sines(int channel, const std::vector<double>& amplitudes,
                                          const std::vector<double>& frequencies,
                                          const std::vector<double>& phases = {});
  /// Eq 8.1 on D_X, D_Y, D_Z.
  static PeriodicDisturbance thesis_position();
  /// Eq 8.2 on D_phi, D_theta, D_psi.
  static PeriodicDisturbance thesis_attitude();
  /// Eq 8.1 + eq 8.2.
  static PeriodicDisturbance thesis();
  /// D(t) = offset.
  static PeriodicDisturbance constant(const Vector6d& offset);

  /// Both disturbances summed (series concatenated, offsets added).
  PeriodicDisturbance& operator+=(const PeriodicDisturbance& other);
  friend PeriodicDisturbance operator+(PeriodicDisturbance a, const PeriodicDisturbance& b) {
    a += b;
    return a;
  }
  bool operator==(const PeriodicDisturbance& other) const;
  bool operator!=(const PeriodicDisturbance& other) const { return !(*this == other); }

  /// The rule for sampling D on a grid of the given spacing [s] > 0 (the closed loop's
  /// RK4 stage times, spacing dt / (2 substeps)): every harmonic j w0 of every series must
  /// lie below the grid's Nyquist frequency pi / spacing. RK4 integrates D(t) through
  /// Simpson's rule on that grid; a faster harmonic is aliased onto a slower one (or, far
  /// above, onto an arbitrary value), so the run would fly a different disturbance than
  /// the one asked for. Throws std::invalid_argument naming the series and its fundamental.
  /// A drifting series is checked at the largest w0 its schedule reaches (the field that
  /// sets it is named); a rotor_locked one at rotor_ratio x max_rotor_speed (the vehicle's
  /// QuadrotorParams::rotor_speed_max), and is refused if max_rotor_speed is NaN (unknown).
  void validate_sampling(double spacing,
                         double max_rotor_speed = std::numeric_limits<double>::quiet_NaN()) const;
  /// True if a series is rotor_locked (evaluate() refuses it; a sampler needs the speed).
  bool needs_rotor_speed() const;

  /// D at the time where series k's fundamental phase theta_k(t) has sine sin_fundamental[k]
  /// and cosine cos_fundamental[k] (one pair per series, in series() order): evaluate()
  /// without its sincos, for callers that advance the phases themselves (PeriodicSampler).
  Vector6d evaluate_at_phases(const double* sin_fundamental, const double* cos_fundamental) const;

  const std::vector<HarmonicSeries>& series() const { return series_; }
  const GainMatrix& gains() const { return gains_; }
  const Vector6d& offset() const { return offset_; }

 private:
  struct Compiled {
    double fundamental;
    std::size_t begin;
    std::size_t count;
  };
  void append(const HarmonicSeries& series, const Vector6d& gains);
  void compile();

  std::vector<HarmonicSeries> series_;
  GainMatrix gains_;
  Vector6d offset_ = Vector6d::Zero();
  // Precomputed for evaluate(): per series its range in the coefficient arrays.
  std::vector<Compiled> compiled_;
  std::vector<double> sin_coeff_;  ///< a_j cos(phi_j): multiplies sin(j theta)
  std::vector<double> cos_coeff_;  ///< a_j sin(phi_j): multiplies cos(j theta)
};

}  // namespace quadrobust
