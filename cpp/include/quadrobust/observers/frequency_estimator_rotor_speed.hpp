#pragma once
// Telemetry-based frequency estimator: w0 = ratio x mean rotor speed, low-pass filtered.
//
// For when the disturbance is locked to the rotors with a known ratio (propeller or
// motor imbalance: ratio 1 per revolution; blade passing: ratio = number of blades).
// This is what ArduPilot's harmonic notch does in its RPM-sensor and ESC-telemetry
// modes: the notch centre follows the measured motor rotation rate times the
// harmonic. The lead chooses the input: the commanded rotor speeds (available with no
// sensor, ahead of the motor lag) or the measured ones (what the rotors really do).
//
//   raw(n)       = ratio * (|W_1| + |W_2| + |W_3| + |W_4|) / 4          [rad/s]
//   filtered(n)  = filtered(n-1) + (1 - exp(-dt/time_constant)) (raw(n) - filtered(n-1))
//   frequency(n) = filtered(n) limited to [min_frequency, max_frequency]
//
// The first-order low-pass is the exact discretisation for a held input; it smooths
// the speed differences of a manoeuvre (the rotors share one fundamental only on
// average) and telemetry noise; time_constant = 0 passes raw through. The first sample
// after reset() initialises the filter (no start-up transient from 0).
//
// Limits: the output is saturated to [min_frequency, max_frequency] so a retuned Q
// never sees a frequency its design rules refuse (rotors stopped: 0 rad/s), and
// in_range() reports whether the filtered value was inside them. That is the guard
// the lead uses to fall back to the classical Q (not a silent clamp: it is reported
// every step, and the user's parameters are validated, never clamped).
// update() allocates nothing.

#include <Eigen/Core>

namespace quadrobust {

struct RotorSpeedFrequencyEstimatorParams {
  double ratio = 1.0;             ///< [-] > 0: w0 / mean rotor speed
  double time_constant = 0.05;    ///< [s] >= 0: low-pass time constant (0 = none)
  double min_frequency = 1.0;     ///< [rad/s] > 0: lower bound of the output
  double max_frequency = 3000.0;  ///< [rad/s] > min_frequency: upper bound of the output

  /// Throws std::invalid_argument naming the first field that breaks its rule.
  void validate() const;
  /// validate() plus dt > 0.
  void validate_sampling(double dt) const;
};

class RotorSpeedFrequencyEstimator {
 public:
  RotorSpeedFrequencyEstimator(const RotorSpeedFrequencyEstimatorParams& params, double dt);

  /// One sample of the four rotor speeds [rad/s] (finite; signs are ignored).
  /// Returns frequency(). Allocates nothing.
  double update(const Eigen::Vector4d& rotor_speeds);
  /// Forget the filter state: the next update starts from its own raw value.
  void reset();
  /// Start the filter at `frequency` [rad/s] (finite, >= 0) instead.
  void reset(double frequency);

  /// ratio x the filtered mean rotor speed, limited to [min_frequency, max_frequency].
  double frequency() const { return frequency_; }
  /// The filtered value before the limits (0 before the first sample).
  double unlimited_frequency() const { return filtered_; }
  /// True when the filtered value lies within the limits (false before the first sample).
  bool in_range() const { return in_range_; }
  const RotorSpeedFrequencyEstimatorParams& params() const { return params_; }
  double dt() const { return dt_; }

 private:
  RotorSpeedFrequencyEstimatorParams params_;
  double dt_;
  double gain_;                 ///< 1 - exp(-dt / time_constant), 1 when time_constant = 0
  bool started_ = false;
  double filtered_ = 0.0;
  double frequency_;
  bool in_range_ = false;
};

}  // namespace quadrobust
