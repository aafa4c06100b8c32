#pragma once
// Signal-based frequency estimator: the fundamental w0 of a periodic signal (in the
// loop, the DOB's disturbance estimate), by an adaptive lattice notch filter.
//
// Method. P. A. Regalia, "An improved lattice-based adaptive IIR notch filter",
// IEEE Trans. Signal Processing 39(9):2124-2128, 1991. The notch is
//
//   H(z) = (1 + A(z)) / 2,  A(z) = (k1 + k0 (1 + k1) z^-1 + z^-2) / (1 + k0 (1 + k1) z^-1 + k1 z^-2)
//
// with the all-pass A realised as a two-stage one-multiplier lattice (inner stage k0,
// outer stage k1). Its zeros sit on the unit circle at cos(w dt) = -k0, whatever k1,
// and k1 = (1 - tan(B dt/2)) / (1 + tan(B dt/2)) sets the -3 dB width B [rad/s]
// alone: frequency and width are decoupled, so the width stays what the user chose
// while the frequency adapts. We adapt theta = w0 dt and set k0 = -cos(theta).
//
// Why this method (rather than the two others the issue names):
//   - It is discrete-time at the control period as it stands, costs O(1) per sample,
//     and its output e is the residual the lock detector needs anyway.
//   - The lattice is well conditioned with poles close to z = 1: at 1 kHz,
//     w0 dt = 0.015 rad for 15 rad/s, where a direct-form notch's coefficient
//     -2 cos(w0 dt) sits 2e-4 from its limit -2.
//   - Hsu, Ortega & Damm (IEEE TAC 44(4), 1999) is a continuous-time estimator whose
//     rate scales with the amplitude squared (it must be discretised and normalised);
//     a sliding-DFT peak tracker resolves 2 pi / (N dt): 0.1 rad/s needs a 63 s window
//     at any rate, far too slow for w0 ~ 15 rad/s (2.4 Hz) drifting in seconds.
//
// Gradient. Minimising the mean residual power, e = H u. We use the exact gradient,
// derived from the lattice: with D(z) = 1 + k0 (1 + k1) z^-1 + k1 z^-2,
//   de/dk0 = (1 - k1^2)/2 * z^-1 (1 - z^-2) / D(z)^2 u,
// obtained by passing f0(n) - f0(n-2) (f0 = u / D, the inner lattice node) through a
// second copy of the lattice, whose inner delay then holds the gradient signal; and
// dk0/dtheta = sin(theta). The simplified gradient (1 + k1) f0(n-1), its value at the
// notch frequency, which we tried first, is cheaper but correlates with components away
// from the notch: in our first (Python) prototype (3 equal harmonics of 15 rad/s, white
// noise std 0.5, B = 10 rad/s) it settled at 16.95 rad/s, the exact gradient at 15.39
// (and at 15.04 with B = 5).
//
// Update: normalised (recursive Gauss-Newton / prediction-error form, Ljung &
// Soderstrom 1983) with forgetting factor lambda = exp(-dt / adaptation_time):
//   P <- lambda P + (1 - lambda) sum psi^2   (psi = de/dtheta; P bias-corrected)
//   theta <- Proj[ theta - (1 - lambda) sum e psi / max(P, P_floor) ]
// P_floor = 0.1 <sum u^2> / tan(B dt/2)^2 is a tenth of the regressor power a sinusoid
// carrying all the input's power would give in the notch (|psi/u| = 1/tan(B dt/2)
// there, whatever theta). Without it the first steps, taken before the gradient lattice has filled,
// are e/psi with psi ~ 0 and throw theta onto a limit (what we first observed: every
// start converged from the same bound); with it the step is never faster than the
// converged Gauss-Newton rate. It also slows adaptation when noise dominates the input.
// so the step does not depend on the signal's amplitude (m/s^2 or rad/s^2 alike) and
// the estimate forgets with the time constant adaptation_time. Chosen once:
// adaptation_time = 0.5 s, notch_bandwidth = 5 rad/s (defaults).
//
// Limits. Proj is the projection of the adaptation onto [min_frequency,
// max_frequency] dt (the standard parameter projection of adaptive control): theta
// never leaves the interval, and at_limit() says when it rests on a bound. This is
// not a clamp of user input: an initial_frequency (or reset frequency) outside the
// limits is rejected with an error.
//
// Harmonics. n_harmonics = H > 1 cascades H notches at k theta, k = 1..H, all driven
// by the one theta (the idea of Nehorai & Porat's adaptive comb filter, IEEE Trans.
// ASSP 34(5), 1986, here with Regalia sections); section k contributes its own
// gradient times k sin(k theta). A comb at w0/2 also removes w0, 2 w0, ...: with
// H > 1 keep max_frequency < 2 min_frequency, or the estimate may settle on a
// sub-harmonic. With H = 1 a signal rich in harmonics still gives the fundamental if
// the limits exclude 2 w0, but the lock ratio then only counts the fundamental's share.
// Rule for harmonic-rich signals, whatever H: max_frequency <= 2 min_frequency, so no
// harmonic (H = 1) or sub-harmonic (H > 1) of an admissible fundamental is admissible
// (the defaults [10, 20] rad/s around eq 8.1's 15 rad/s obey it). Not enforced: a pure
// sinusoid may use wider limits.
//
// Channels. Up to three channels (the three axes of the position or attitude DOB
// estimate) share ONE frequency: a periodic disturbance from the rotors has one
// fundamental on every axis, so the channels' gradient terms and regressor powers are
// summed (a least-squares combination weighted by each channel's power) and each
// channel has its own notch states. With equal SNR this is up to 3x the data per
// step; a channel carrying only noise adds noise in proportion to its power, so feed
// only the channels where the disturbance acts (channels = 1 for one signal).
//
// Input DC blocker. Each channel first passes a first-order high-pass with its corner
// at min_frequency / 2, y(n) = p (y(n-1) + u(n) - u(n-1)), p = exp(-min_frequency dt / 2)
// (-1 dB at min_frequency). Found on the simulator's own DOB estimate (hover preset):
// offsets of 1.5 m/s^2 on X and Z made up 95 % of the input power, so the lock ratio
// stayed near 0.1 whatever the notch did, and the regressor floor (scaled by the input
// power) slowed the adaptation. A narrow band-pass around [min, max] was tried and
// dropped: it leaves noise only in a band twice the notch's width, and white noise then
// gave lock ratios near 0.5.
//
// Lock. A FrequencyLockDetector (frequency_lock_detector.hpp) compares the power of
// the input with that of the cascade's residual, summed over channels. locked() is its
// verdict AND not at_limit(): an estimate resting on a bound is the projection talking,
// the true frequency may lie beyond it.
//
// Measured (cpp/bench/bench_frequency.cpp; defaults, dt = 1 ms, one channel):
//   - sin(15t) + 0.5 sin(30t+1) + 0.25 sin(45t+2) + white noise std 0.1 .. 1.0, from 11
//     or 19 rad/s, 10 seeds: within 5 % for good after <= 2.5 s; steady RMS error
//     0.13 .. 0.17 rad/s (mostly the ripple the unnotched 2nd harmonic causes), bias +0.007;
//   - ramp 0.4 rad/s^2: lag = adaptation_time (0.52 s at 0.5 s), max error 0.30 rad/s;
//   - acquisition from 15 rad/s: 8 .. 22 rad/s within 2 s, 26 in 5.7 s, 30 in 17 s
//     (the range scales with notch_bandwidth; with H sections it shrinks about H-fold);
//   - sinusoid in white noise (SNR over 0 .. pi/dt): locks at SNR >= +2 dB (the lock
//     thresholds), estimate RMS error 0.07 rad/s at 0 dB, <= 0.19 rad/s down to -16 dB;
//   - on the simulator's classical-DOB estimate (hover preset, eq 8.1): n_harmonics 3
//     gives RMS error 0.10 rad/s and lock; the thesis bank's estimate is too rich in
//     harmonics and noise to lock (ratio <= 0.46) (tests/tools/frequency_on_dob_estimate.py);
//   - update(): 47 ns (1 channel, H = 1) .. 127 ns (3 channels, H = 5).
// update() allocates nothing (fixed-size state).

#include <Eigen/Core>
#include <array>

#include "quadrobust/observers/frequency_lock_detector.hpp"

namespace quadrobust {

struct SignalFrequencyEstimatorParams {
  static constexpr int kMaxHarmonics = 8;
  static constexpr int kMaxChannels = 3;

  double initial_frequency = 15.0;  ///< [rad/s] in [min_frequency, max_frequency]: start (and reset) value
  double min_frequency = 10.0;      ///< [rad/s] > 0: lower bound of the estimate
  double max_frequency = 20.0;      ///< [rad/s] > min_frequency: upper bound (<= 2 min_frequency keeps 2 w0 out)
  int n_harmonics = 1;              ///< H in [1, kMaxHarmonics]: notches at k w0, k = 1..H
  int channels = 3;                 ///< in [1, kMaxChannels]: entries of the input used
  double notch_bandwidth = 5.0;     ///< B [rad/s] > 0: -3 dB width of every notch
  double adaptation_time = 0.5;     ///< [s] > 0: forgetting time constant of the adaptation
  FrequencyLockDetectorParams lock{};  ///< lock detector on input vs residual power

  /// Throws std::invalid_argument naming the first field that breaks its rule.
  void validate() const;
  /// validate() plus, for sample time dt [s] > 0: the top notch n_harmonics *
  /// max_frequency + notch_bandwidth / 2 below the Nyquist frequency pi/dt.
  void validate_sampling(double dt) const;
};

class SignalFrequencyEstimator {
 public:
  /// Validates params for the sample time dt [s] (validate_sampling).
  SignalFrequencyEstimator(const SignalFrequencyEstimatorParams& params, double dt);

  /// One sample of the signal (its first `channels` entries are used; each finite).
  /// Returns the new estimate w0 [rad/s]. Allocates nothing.
  double update(const Eigen::Vector3d& signal);
  /// One-channel form: channel 0 gets `signal`, the others 0 (they then contribute nothing).
  double update(double signal);

  /// Restart at initial_frequency: notch states zero, adaptation and lock detector restarted.
  void reset();
  /// Restart at `frequency` [rad/s], which must lie in [min_frequency, max_frequency].
  void reset(double frequency);

  /// Current estimate w0 [rad/s], always within the limits.
  double frequency() const { return theta_ / dt_; }
  /// Trust frequency() only while this is true: the lock detector's verdict and the
  /// estimate off the limits.
  bool locked() const { return lock_.locked() && !at_limit(); }
  /// Removed power fraction rho (frequency_lock_detector.hpp).
  double lock_ratio() const { return lock_.ratio(); }
  /// True when the estimate rests on min_frequency or max_frequency.
  bool at_limit() const { return theta_ <= theta_min_ || theta_ >= theta_max_; }
  /// Output of the notch cascade at the last sample, per channel (0 beyond `channels`).
  const Eigen::Vector3d& residual() const { return residual_; }
  const FrequencyLockDetector& lock_detector() const { return lock_; }
  const SignalFrequencyEstimatorParams& params() const { return params_; }
  double dt() const { return dt_; }

 private:
  /// One Regalia section plus its gradient lattice.
  struct Section {
    double inner = 0.0;          ///< f0(n-1): inner delay of the notch lattice
    double outer = 0.0;          ///< b1(n-1): outer delay
    double inner_before = 0.0;   ///< f0(n-2)
    double grad_inner = 0.0;     ///< inner delay of the gradient lattice: de/dk0 / ((1-k1^2)/2)
    double grad_outer = 0.0;     ///< outer delay of the gradient lattice
  };

  /// State of the input DC blocker, per channel.
  struct Highpass {
    double input = 0.0;   ///< previous raw sample
    double output = 0.0;  ///< previous filtered sample
  };

  SignalFrequencyEstimatorParams params_;
  double dt_;
  double highpass_pole_;      ///< exp(-min_frequency dt / 2)
  double theta_min_, theta_max_;
  double k1_;                 ///< width coefficient of every section
  double gradient_scale_;     ///< (1 - k1^2) / 2
  double forgetting_;         ///< lambda = exp(-dt / adaptation_time)
  double theta_ = 0.0;
  double regressor_floor_;    ///< (psi / u)^2 of a sinusoid at the notch: 1 / tan(B dt / 2)^2
  double regressor_power_ = 0.0;   ///< P before bias correction
  double input_power_ = 0.0;       ///< average of sum u^2 (same forgetting), before bias correction
  double forgetting_power_ = 1.0;  ///< lambda^n, for the bias correction
  std::array<std::array<Section, SignalFrequencyEstimatorParams::kMaxHarmonics>,
             SignalFrequencyEstimatorParams::kMaxChannels>
      sections_{};
  std::array<Highpass, SignalFrequencyEstimatorParams::kMaxChannels> highpass_{};
  Eigen::Vector3d residual_ = Eigen::Vector3d::Zero();
  FrequencyLockDetector lock_;
};

}  // namespace quadrobust
