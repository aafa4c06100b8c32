#pragma once
// Lock detector of a notch-based frequency estimate: is the estimate trustworthy?
//
// Rule. A notch centred on the disturbance removes its periodic part, so the power it
// takes out of its input is a direct measure of how well the estimate explains the
// signal. Over a sliding exponential window (time constant window_time) we average the
// input power P_in = <u^2> and the power left after the notch P_out = <e^2> (summed over
// channels) and form the removed fraction
//
//   rho = 1 - P_out / P_in        (0: the notch removes nothing, 1: everything).
//
// For a sinusoid of power S in noise of power N (both as seen at the notch's input),
// a converged notch leaves about N, so rho ~ S / (S + N) = SNR / (1 + SNR). Broadband
// noise alone gives rho ~ the fraction of the noise band the notch covers: for white
// noise at dt = 1 ms and a 5 rad/s notch about bandwidth dt / pi = 0.2 % (measured max
// 0.6 % over 60 s); for noise low-passed like the DOB's estimate (first order, 10 rad/s)
// the adaptive notch parks where the noise is strongest and rho averages ~0.23, with a
// measured max of 0.44 over 60 s: below the lock threshold. Noise
// shaped by a narrow band-pass (a thesis-bank Q's bands) looks more like a sinusoid;
// the detector cannot tell a band narrower than the notch from a sinusoid.
//
// Hysteresis: `locked` turns true when rho >= lock_ratio and false when rho <
// unlock_ratio (lock_ratio > unlock_ratio), so it does not chatter around one threshold.
// Defaults 0.6 / 0.4: lock needs SNR >= 1.5 (1.8 dB) in the notch input, lock is kept
// down to SNR = 0.4/0.6 (-1.8 dB). Chosen above the worst noise-only ratio we measured
// (0.44, low-passed noise below) with margin; 0.5 / 0.3 left too little. Two more conditions hold the detector unlocked:
//   - warm-up: no lock until one window_time has elapsed since reset() (the averages
//     are not yet representative);
//   - an input power at or below min_input_power (bias-corrected average): no signal,
//     nothing to lock on (0/0 is never read as a lock).
// Whoever uses the estimate (the DOB retuning its Q filter) falls back to its classical
// design while locked() is false.
//
// update() is a handful of multiply-adds; no allocation.

namespace quadrobust {

struct FrequencyLockDetectorParams {
  double window_time = 1.0;       ///< [s] > 0: time constant of the power averages
  double lock_ratio = 0.6;        ///< in (unlock_ratio, 1]: lock when rho >= this
  double unlock_ratio = 0.4;      ///< in [0, lock_ratio): unlock when rho < this
  double min_input_power = 0.0;   ///< [input unit^2] >= 0: no lock while P_in <= this

  /// Throws std::invalid_argument naming the first field that breaks its rule.
  void validate() const;
  /// validate() plus dt > 0 (window_time may be shorter than dt: then the averages are
  /// the last sample's powers).
  void validate_sampling(double dt) const;
};

class FrequencyLockDetector {
 public:
  /// Validates params for the sample time dt [s].
  FrequencyLockDetector(const FrequencyLockDetectorParams& params, double dt);

  /// One sample: input_square = sum over channels of u^2 (what the notch receives),
  /// residual_square = sum of e^2 (what it lets through). Both must be finite and >= 0.
  /// Returns locked().
  bool update(double input_square, double residual_square);
  /// Empty averages, unlocked, warm-up restarted.
  void reset();

  bool locked() const { return locked_; }
  /// rho = 1 - P_out / P_in (0 while P_in is 0).
  double ratio() const { return ratio_; }
  /// Bias-corrected window averages (0 before the first sample).
  double input_power() const;
  double residual_power() const;
  const FrequencyLockDetectorParams& params() const { return params_; }
  double dt() const { return dt_; }

 private:
  FrequencyLockDetectorParams params_;
  double dt_;
  double decay_;               ///< exp(-dt / window_time)
  long warmup_samples_;        ///< samples in one window_time (at least 1)
  long samples_ = 0;
  double decay_power_ = 1.0;   ///< decay^samples, for the bias correction
  double input_average_ = 0.0;
  double residual_average_ = 0.0;
  double ratio_ = 0.0;
  bool locked_ = false;
};

}  // namespace quadrobust
