#include "quadrobust/observers/frequency_estimator_signal.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "quadrobust/common/fast_sincos.hpp"
#include "quadrobust/common/validation.hpp"

namespace quadrobust {

namespace {
constexpr const char* kOwner = "SignalFrequencyEstimatorParams";
constexpr double kPi = 3.14159265358979323846;
constexpr double kFloorFraction = 0.1;
}  // namespace

void SignalFrequencyEstimatorParams::validate() const {
  require_positive(kOwner, "min_frequency", min_frequency);
  require_finite(kOwner, "max_frequency", max_frequency);
  if (!(max_frequency > min_frequency)) {
    throw_invalid_field(kOwner, "max_frequency", max_frequency,
                        "be > min_frequency (" + format_value(min_frequency) + ")");
  }
  require_finite(kOwner, "initial_frequency", initial_frequency);
  if (!(initial_frequency >= min_frequency && initial_frequency <= max_frequency)) {
    throw_invalid_field(kOwner, "initial_frequency", initial_frequency,
                        "lie in [min_frequency, max_frequency] = [" + format_value(min_frequency) +
                            ", " + format_value(max_frequency) + "] (it is not clamped)");
  }
  if (n_harmonics < 1 || n_harmonics > kMaxHarmonics) {
    throw_invalid_field(kOwner, "n_harmonics", n_harmonics,
                        "be in [1, " + std::to_string(kMaxHarmonics) + "]");
  }
  if (channels < 1 || channels > kMaxChannels) {
    throw_invalid_field(kOwner, "channels", channels,
                        "be in [1, " + std::to_string(kMaxChannels) + "]");
  }
  require_positive(kOwner, "notch_bandwidth", notch_bandwidth);
  require_positive(kOwner, "adaptation_time", adaptation_time);
  lock.validate();
}

void SignalFrequencyEstimatorParams::validate_sampling(double dt) const {
  validate();
  require_positive("SignalFrequencyEstimator", "dt", dt);
  const double nyquist = kPi / dt;
  const double top = n_harmonics * max_frequency + 0.5 * notch_bandwidth;
  if (!(top < nyquist)) {
    throw_invalid_field(kOwner, "max_frequency", max_frequency,
                        "keep the top notch n_harmonics * max_frequency + notch_bandwidth / 2 (" +
                            format_value(top) + " rad/s) below the Nyquist frequency pi/dt (" +
                            format_value(nyquist) + " rad/s at dt = " + format_value(dt) + " s)");
  }
  lock.validate_sampling(dt);
}

SignalFrequencyEstimator::SignalFrequencyEstimator(const SignalFrequencyEstimatorParams& params,
                                                   double dt)
    : params_(params), dt_(dt), lock_((params.validate_sampling(dt), params.lock), dt) {
  theta_min_ = params_.min_frequency * dt_;
  theta_max_ = params_.max_frequency * dt_;
  const double t = std::tan(0.5 * params_.notch_bandwidth * dt_);
  k1_ = (1.0 - t) / (1.0 + t);
  gradient_scale_ = 0.5 * (1.0 - k1_ * k1_);
  forgetting_ = std::exp(-dt_ / params_.adaptation_time);
  // Input DC blocker: first-order high-pass, corner min_frequency / 2 (matched pole).
  highpass_pole_ = std::exp(-0.5 * params_.min_frequency * dt_);
  // For a sinusoid at the notch of section 1, |psi / u| = (1 + k1) / (1 - k1) =
  // 1 / tan(B dt / 2), at any theta (|D| = (1 - k1) sin theta there); sections k > 1 give k
  // times that, so the floor below is the smallest of them.
  // A tenth of it (file comment): 1e-4 still let the first steps slam theta onto a limit
  // (starts at 10 and 22 rad/s gave identical runs), 1 slowed acquisition from 7 rad/s
  // away beyond 20 s; 1e-2 and 1e-1 behaved alike, 1e-1 is the safer of the two.
  regressor_floor_ = kFloorFraction / (t * t);
  reset();
}

void SignalFrequencyEstimator::reset() { reset(params_.initial_frequency); }

void SignalFrequencyEstimator::reset(double frequency) {
  if (!(std::isfinite(frequency) && frequency >= params_.min_frequency &&
        frequency <= params_.max_frequency)) {
    throw_invalid_field("SignalFrequencyEstimator.reset", "frequency", frequency,
                        "lie in [min_frequency, max_frequency] = [" +
                            format_value(params_.min_frequency) + ", " +
                            format_value(params_.max_frequency) + "]");
  }
  theta_ = frequency * dt_;
  regressor_power_ = 0.0;
  input_power_ = 0.0;
  forgetting_power_ = 1.0;
  for (auto& channel : sections_) channel.fill(Section{});
  highpass_.fill(Highpass{});
  residual_.setZero();
  lock_.reset();
}

double SignalFrequencyEstimator::update(double signal) {
  return update(Eigen::Vector3d(signal, 0.0, 0.0));
}

double SignalFrequencyEstimator::update(const Eigen::Vector3d& signal) {
  const int channels = params_.channels;
  const int harmonics = params_.n_harmonics;
  for (int c = 0; c < channels; ++c) {
    if (!std::isfinite(signal(c))) {
      throw_invalid_field("SignalFrequencyEstimator.update",
                          "signal[" + std::to_string(c) + "]", signal(c), "be finite");
    }
  }
  // cos(k theta), sin(k theta) by complex rotation (one cos/sin per sample).
  std::array<double, SignalFrequencyEstimatorParams::kMaxHarmonics> cos_k{}, sin_k{};
  double s1 = 0.0, c1 = 1.0;
  fast_sincos(theta_, s1, c1);
  cos_k[0] = c1;
  sin_k[0] = s1;
  for (int k = 1; k < harmonics; ++k) {
    cos_k[k] = cos_k[k - 1] * c1 - sin_k[k - 1] * s1;
    sin_k[k] = sin_k[k - 1] * c1 + cos_k[k - 1] * s1;
  }

  const double k1 = k1_;
  double correlation = 0.0;      // sum e psi
  double regressor_square = 0.0; // sum psi^2
  double input_square = 0.0, residual_square = 0.0;
  for (int c = 0; c < channels; ++c) {
    // Remove the constant and slow part first (an offset the DOB also estimates), which
    // would otherwise dominate the input power the lock ratio divides by.
    Highpass& hp = highpass_[static_cast<std::size_t>(c)];
    hp.output = highpass_pole_ * (hp.output + signal(c) - hp.input);
    hp.input = signal(c);
    double x = hp.output;
    input_square += x * x;
    for (int k = 0; k < harmonics; ++k) {
      Section& s = sections_[static_cast<std::size_t>(c)][static_cast<std::size_t>(k)];
      const double k0 = -cos_k[k];
      // Notch lattice: outer stage k1, inner stage k0.
      const double f1 = x - k1 * s.outer;
      const double f0 = f1 - k0 * s.inner;
      const double b1 = k0 * f0 + s.inner;
      const double allpass = k1 * f1 + s.outer;
      const double e = 0.5 * (x + allpass);
      // de/dtheta from the gradient lattice's delay (it holds z^-1 (1 - z^-2)/D^2 x).
      const double psi = gradient_scale_ * (k + 1) * sin_k[k] * s.grad_inner;
      correlation += e * psi;
      regressor_square += psi * psi;
      // Gradient lattice driven by f0(n) - f0(n-2) = (1 - z^-2)/D x.
      const double band = f0 - s.inner_before;
      const double g1 = band - k1 * s.grad_outer;
      const double g0 = g1 - k0 * s.grad_inner;
      s.grad_outer = k0 * g0 + s.grad_inner;
      s.grad_inner = g0;
      s.inner_before = s.inner;
      s.inner = f0;
      s.outer = b1;
      x = e;  // the next section notches what this one left
    }
    residual_(c) = x;
    residual_square += x * x;
  }

  // Normalised Gauss-Newton step with forgetting, then projection onto the limits.
  const double gain = 1.0 - forgetting_;
  regressor_power_ = forgetting_ * regressor_power_ + gain * regressor_square;
  if (forgetting_power_ != 0.0) {
    forgetting_power_ *= forgetting_;
    if (forgetting_power_ < 1e-17) forgetting_power_ = 0.0;
  }
  input_power_ = forgetting_ * input_power_ + gain * input_square;
  const double bias = 1.0 - forgetting_power_;
  // Floor: the regressor power that a sinusoid carrying all the input's power, centred
  // in the notch, would give. Before the gradient lattice has filled (and far from the
  // notch) the measured power is small and a pure Gauss-Newton step e / psi would throw
  // theta onto a limit; the floor keeps the first steps at the converged rate.
  const double power = std::fmax(regressor_power_, regressor_floor_ * input_power_) / bias;
  if (power > 0.0 && std::isfinite(power)) {
    const double step = gain * correlation / power;
    theta_ = std::fmin(std::fmax(theta_ - step, theta_min_), theta_max_);
  }
  lock_.update(input_square, residual_square);
  return frequency();
}

}  // namespace quadrobust
