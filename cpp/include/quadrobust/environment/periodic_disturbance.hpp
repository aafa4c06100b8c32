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

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "quadrobust/common/eigen_types.hpp"

namespace quadrobust {


/// sum_{j=1..N} a_j sin(j w0 t + phi_j).
struct HarmonicSeries {
  double fundamental = 1.0;        ///< w0 [rad/s], finite and > 0
  std::vector<double> amplitudes;  ///< a_j, j = 1..N [unit of the channel it drives], finite
  std::vector<double> phases;      ///< phi_j [rad], finite; empty = all zero, else size N

  /// Throws std::invalid_argument naming the field, its value and the rule.
  void validate() const;
  /// Number of harmonics N.
  std::size_t harmonics() const { return amplitudes.size(); }
  /// s(t), by the same recurrence. Convenience only: it recomputes cos/sin of the
  /// phases on each call; PeriodicDisturbance precomputes them for the hot loop.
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

  /// D(t): 6 channels. One sin/cos per series; allocates nothing.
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
  void validate_sampling(double spacing) const;

  /// D at the time where series k's fundamental phase w0_k t has sine sin_fundamental[k]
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
