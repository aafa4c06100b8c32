#include "quadrobust/environment/periodic_disturbance.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include "quadrobust/common/fast_sincos.hpp"
#include "quadrobust/common/validation.hpp"

namespace quadrobust {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr const char* kOwner = "PeriodicDisturbance";

/// sum_j (sin_coeff[j] sin((j+1) theta) + cos_coeff[j] cos((j+1) theta)) from
/// s1 = sin(theta), c1 = cos(theta). The harmonics are generated as two interleaved
/// chains, odd (1, 3, 5, ...) and even (2, 4, ...), each advanced by the rotation
/// e^{2 i theta}: the same recurrence as one chain stepping by e^{i theta}, but with two
/// independent dependency chains the CPU can overlap (it is on the simulator's hot path).
double harmonic_sum(double s1, double c1, const double* sin_coeff, const double* cos_coeff,
                    std::size_t count) {
  const double s2 = 2.0 * s1 * c1, c2 = c1 * c1 - s1 * s1;  // e^{2 i theta}
  double so = s1, co = c1;  // harmonic 1, 3, 5, ...
  double se = s2, ce = c2;  // harmonic 2, 4, 6, ...
  double acc_odd = 0.0, acc_even = 0.0;
  std::size_t j = 0;
  for (; j + 1 < count; j += 2) {
    acc_odd += sin_coeff[j] * so + cos_coeff[j] * co;
    acc_even += sin_coeff[j + 1] * se + cos_coeff[j + 1] * ce;
    const double so_next = so * c2 + co * s2, se_next = se * c2 + ce * s2;
    co = co * c2 - so * s2;
    ce = ce * c2 - se * s2;
    so = so_next;
    se = se_next;
  }
  if (j < count) acc_odd += sin_coeff[j] * so + cos_coeff[j] * co;
  return acc_odd + acc_even;
}

void require_channel(int channel) {
  if (channel < 0 || channel > 5) {
    throw_invalid_field(kOwner, "channel", channel,
                        "be within [0, 5] (X, Y, Z, phi, theta, psi)");
  }
}

}  // namespace

// ---------------------------------------------------------------- FundamentalSchedule

const char* to_string(FundamentalKind kind) {
  switch (kind) {
    case FundamentalKind::constant: return "constant";
    case FundamentalKind::ramp: return "ramp";
    case FundamentalKind::steps: return "steps";
    case FundamentalKind::wobble: return "wobble";
    case FundamentalKind::rotor_locked: return "rotor_locked";
  }
  return "unknown";
}

namespace {

void validate_schedule(const FundamentalSchedule& s, const std::string& owner) {
  // Every field finite, whichever kind is active (an inactive field is kept, not ignored
  // silently when it is garbage).
  require_finite(owner, "ramp_final", s.ramp_final);
  require_finite(owner, "ramp_start", s.ramp_start);
  require_finite(owner, "ramp_end", s.ramp_end);
  for (std::size_t i = 0; i < s.step_times.size(); ++i) {
    require_finite(owner, "step_times[" + std::to_string(i) + "]", s.step_times[i]);
  }
  for (std::size_t i = 0; i < s.step_values.size(); ++i) {
    require_finite(owner, "step_values[" + std::to_string(i) + "]", s.step_values[i]);
  }
  require_finite(owner, "wobble_amplitude", s.wobble_amplitude);
  require_finite(owner, "wobble_rate", s.wobble_rate);
  require_finite(owner, "wobble_phase", s.wobble_phase);
  require_finite(owner, "rotor_ratio", s.rotor_ratio);
  switch (s.kind) {
    case FundamentalKind::constant:
      break;
    case FundamentalKind::ramp:
      require_positive(owner, "ramp_final", s.ramp_final);
      require_nonnegative(owner, "ramp_start", s.ramp_start);
      require_greater(owner, "ramp_end", s.ramp_end, s.ramp_start, "ramp_start");
      break;
    case FundamentalKind::steps:
      if (s.step_times.empty() || s.step_times.size() != s.step_values.size()) {
        throw std::invalid_argument(owner + ".step_times (size " + std::to_string(s.step_times.size()) +
                                    ") must be non-empty and have the size of step_values (" +
                                    std::to_string(s.step_values.size()) + ")");
      }
      for (std::size_t i = 0; i < s.step_times.size(); ++i) {
        const std::string idx = "[" + std::to_string(i) + "]";
        require_nonnegative(owner, "step_times" + idx, s.step_times[i]);
        if (i > 0 && !(s.step_times[i] > s.step_times[i - 1])) {
          throw_invalid_field(owner, "step_times" + idx, s.step_times[i],
                              "be > step_times[" + std::to_string(i - 1) + "] (" +
                                  format_value(s.step_times[i - 1]) + "): strictly increasing");
        }
        require_positive(owner, "step_values" + idx, s.step_values[i]);
      }
      break;
    case FundamentalKind::wobble:
      require_nonnegative(owner, "wobble_amplitude", s.wobble_amplitude);
      require_positive(owner, "wobble_rate", s.wobble_rate);
      break;
    case FundamentalKind::rotor_locked:
      require_positive(owner, "rotor_ratio", s.rotor_ratio);
      break;
  }
}

[[noreturn]] void refuse_rotor_locked(const char* what) {
  throw std::invalid_argument(
      std::string("FundamentalSchedule.kind (rotor_locked): ") + what +
      " needs the rotor speed, which only the closed loop knows; sample a rotor-locked "
      "disturbance with PeriodicSampler and set_rotor_speed()");
}

/// integral over [u, v] (u <= v) of the ramp's linear piece w(t) = a + slope (t - t0):
/// the trapezoid rule is exact for a linear integrand.
double linear_integral(double a, double slope, double t0, double u, double v) {
  return (v - u) * (a + 0.5 * slope * ((u - t0) + (v - t0)));
}

}  // namespace

void FundamentalSchedule::validate() const { validate_schedule(*this, "FundamentalSchedule"); }

void FundamentalSchedule::validate_for(double base, const std::string& owner) const {
  validate_schedule(*this, owner);
  if (kind == FundamentalKind::wobble && !(wobble_amplitude < base)) {
    throw_invalid_field(owner, "wobble_amplitude", wobble_amplitude,
                        "be < the series' fundamental (" + format_value(base) +
                            " rad/s) so that w0(t) = fundamental + amplitude sin(...) stays > 0");
  }
}

double FundamentalSchedule::fundamental_at(double base, double t) const {
  switch (kind) {
    case FundamentalKind::constant:
      return base;
    case FundamentalKind::ramp:
      if (t <= ramp_start) return base;
      if (t >= ramp_end) return ramp_final;
      return base + (ramp_final - base) * (t - ramp_start) / (ramp_end - ramp_start);
    case FundamentalKind::steps: {
      double w = base;
      for (std::size_t i = 0; i < step_times.size() && step_times[i] <= t; ++i) w = step_values[i];
      return w;
    }
    case FundamentalKind::wobble:
      return base + wobble_amplitude * std::sin(wobble_rate * t + wobble_phase);
    case FundamentalKind::rotor_locked:
      break;
  }
  refuse_rotor_locked("FundamentalSchedule.fundamental_at(t)");
}

double FundamentalSchedule::phase_increment(double base, double t_begin, double t_end) const {
  if (t_end < t_begin) return -phase_increment(base, t_end, t_begin);
  switch (kind) {
    case FundamentalKind::constant:
      return base * (t_end - t_begin);
    case FundamentalKind::ramp: {
      // Three pieces: base on (-inf, start], the line on [start, end], final on [end, inf).
      const double slope = (ramp_final - base) / (ramp_end - ramp_start);
      double sum = 0.0;
      if (t_begin < ramp_start) sum += base * (std::min(t_end, ramp_start) - t_begin);
      const double u = std::max(t_begin, ramp_start), v = std::min(t_end, ramp_end);
      if (u < v) sum += linear_integral(base, slope, ramp_start, u, v);
      if (t_end > ramp_end) sum += ramp_final * (t_end - std::max(t_begin, ramp_end));
      return sum;
    }
    case FundamentalKind::steps: {
      // Segment i (0..n) holds value_i on [start_i, end_i): start_0 = -inf, value_0 = base.
      double sum = 0.0;
      const std::size_t n = step_times.size();
      for (std::size_t i = 0; i <= n; ++i) {
        const double start = i == 0 ? t_begin : std::max(t_begin, step_times[i - 1]);
        const double end = i == n ? t_end : std::min(t_end, step_times[i]);
        if (start < end) sum += (i == 0 ? base : step_values[i - 1]) * (end - start);
      }
      return sum;
    }
    case FundamentalKind::wobble: {
      // integral of A sin(r t + p) over [t0, t1] = (A / r) (cos(r t0 + p) - cos(r t1 + p))
      //   = (2 A / r) sin(r (t1 - t0) / 2) sin(r (t0 + t1) / 2 + p)   (no cancellation)
      const double half = 0.5 * wobble_rate * (t_end - t_begin);
      const double mid = 0.5 * wobble_rate * (t_begin + t_end) + wobble_phase;
      double s_half, c_half, s_mid, c_mid;
      fast_sincos(half, s_half, c_half);
      fast_sincos(mid, s_mid, c_mid);
      return base * (t_end - t_begin) + 2.0 * wobble_amplitude / wobble_rate * s_half * s_mid;
    }
    case FundamentalKind::rotor_locked:
      break;
  }
  refuse_rotor_locked("FundamentalSchedule.phase_increment");
}

double FundamentalSchedule::phase_at(double base, double t) const {
  if (kind == FundamentalKind::rotor_locked) refuse_rotor_locked("FundamentalSchedule.phase_at(t)");
  return phase_increment(base, 0.0, t);
}

double FundamentalSchedule::max_fundamental(double base, double max_rotor_speed) const {
  switch (kind) {
    case FundamentalKind::constant:
      return base;
    case FundamentalKind::ramp:
      return std::max(base, ramp_final);
    case FundamentalKind::steps: {
      double w = base;
      for (double v : step_values) w = std::max(w, v);
      return w;
    }
    case FundamentalKind::wobble:
      return base + wobble_amplitude;
    case FundamentalKind::rotor_locked:
      return rotor_ratio * max_rotor_speed;
  }
  return base;
}

std::vector<double> FundamentalSchedule::breakpoints() const {
  if (kind == FundamentalKind::ramp) return {ramp_start, ramp_end};
  if (kind == FundamentalKind::steps) return step_times;
  return {};
}

FundamentalSchedule FundamentalSchedule::ramp(double final_fundamental, double start, double end) {
  FundamentalSchedule s;
  s.kind = FundamentalKind::ramp;
  s.ramp_final = final_fundamental;
  s.ramp_start = start;
  s.ramp_end = end;
  s.validate();
  return s;
}

FundamentalSchedule FundamentalSchedule::steps(std::vector<double> times, std::vector<double> values) {
  FundamentalSchedule s;
  s.kind = FundamentalKind::steps;
  s.step_times = std::move(times);
  s.step_values = std::move(values);
  s.validate();
  return s;
}

FundamentalSchedule FundamentalSchedule::wobble(double amplitude, double rate, double phase) {
  FundamentalSchedule s;
  s.kind = FundamentalKind::wobble;
  s.wobble_amplitude = amplitude;
  s.wobble_rate = rate;
  s.wobble_phase = phase;
  s.validate();
  return s;
}

FundamentalSchedule FundamentalSchedule::rotor_locked(double ratio) {
  FundamentalSchedule s;
  s.kind = FundamentalKind::rotor_locked;
  s.rotor_ratio = ratio;
  s.validate();
  return s;
}

bool FundamentalSchedule::operator==(const FundamentalSchedule& o) const {
  return kind == o.kind && ramp_final == o.ramp_final && ramp_start == o.ramp_start &&
         ramp_end == o.ramp_end && step_times == o.step_times && step_values == o.step_values &&
         wobble_amplitude == o.wobble_amplitude && wobble_rate == o.wobble_rate &&
         wobble_phase == o.wobble_phase && rotor_ratio == o.rotor_ratio;
}

// ---------------------------------------------------------------- HarmonicSeries

void HarmonicSeries::validate() const {
  constexpr const char* owner = "HarmonicSeries";
  require_positive(owner, "fundamental", fundamental);
  for (std::size_t j = 0; j < amplitudes.size(); ++j) {
    require_finite(owner, "amplitudes[" + std::to_string(j) + "]", amplitudes[j]);
  }
  if (!phases.empty() && phases.size() != amplitudes.size()) {
    throw std::invalid_argument("HarmonicSeries.phases (size " + std::to_string(phases.size()) +
                                ") must be empty or have the size of amplitudes (" +
                                std::to_string(amplitudes.size()) + ")");
  }
  for (std::size_t j = 0; j < phases.size(); ++j) {
    require_finite(owner, "phases[" + std::to_string(j) + "]", phases[j]);
  }
  schedule.validate_for(fundamental, "HarmonicSeries.schedule");
}

double HarmonicSeries::evaluate(double t) const {
  // The constant kind keeps its historical expression w0 t (bit-identical results).
  const double theta = schedule.kind == FundamentalKind::constant ? fundamental * t
                                                                   : schedule.phase_at(fundamental, t);
  const double s1 = std::sin(theta);
  const double c1 = std::cos(theta);
  double s = s1;
  double c = c1;
  double acc = 0.0;
  for (std::size_t j = 0; j < amplitudes.size(); ++j) {
    const double phase = phases.empty() ? 0.0 : phases[j];
    acc += amplitudes[j] * (std::cos(phase) * s + std::sin(phase) * c);
    const double s_next = s * c1 + c * s1;
    c = c * c1 - s * s1;
    s = s_next;
  }
  return acc;
}

HarmonicSeries HarmonicSeries::sine(double amplitude, double frequency, double phase) {
  HarmonicSeries s{frequency, {amplitude}, {phase}};
  s.validate();
  return s;
}

bool HarmonicSeries::operator==(const HarmonicSeries& other) const {
  return fundamental == other.fundamental && amplitudes == other.amplitudes &&
         phases == other.phases && schedule == other.schedule;
}

PeriodicDisturbance::PeriodicDisturbance() : gains_(6, 0) {}

PeriodicDisturbance::PeriodicDisturbance(std::vector<HarmonicSeries> series,
                                         const GainMatrix& gains, const Vector6d& offset)
    : series_(std::move(series)), gains_(gains), offset_(offset) {
  for (std::size_t i = 0; i < series_.size(); ++i) {
    try {
      series_[i].validate();
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string(kOwner) + ".series[" + std::to_string(i) +
                                  "]: " + e.what());
    }
  }
  if (static_cast<std::size_t>(gains_.cols()) != series_.size()) {
    throw std::invalid_argument(std::string(kOwner) + ".gains (6 x " +
                                std::to_string(gains_.cols()) +
                                ") must have one column per series (" +
                                std::to_string(series_.size()) + ")");
  }
  for (Eigen::Index c = 0; c < gains_.cols(); ++c) {
    for (Eigen::Index r = 0; r < 6; ++r) {
      require_finite(kOwner, "gains(" + std::to_string(r) + ", " + std::to_string(c) + ")",
                     gains_(r, c));
    }
  }
  require_finite(kOwner, "offset", offset_);
  compile();
}

namespace {

/// The schedule field that sets a drifting series' largest w0 (for the Nyquist message).
std::string peak_field(const FundamentalSchedule& s, double base) {
  switch (s.kind) {
    case FundamentalKind::ramp:
      return s.ramp_final > base ? "schedule.ramp_final" : "fundamental";
    case FundamentalKind::steps: {
      std::string field = "fundamental";
      double w = base;
      for (std::size_t i = 0; i < s.step_values.size(); ++i) {
        if (s.step_values[i] > w) {
          w = s.step_values[i];
          field = "schedule.step_values[" + std::to_string(i) + "]";
        }
      }
      return field;
    }
    case FundamentalKind::wobble:
      return "schedule.wobble_amplitude";
    case FundamentalKind::rotor_locked:
      return "schedule.rotor_ratio";
    case FundamentalKind::constant:
      break;
  }
  return "fundamental";
}

}  // namespace

bool PeriodicDisturbance::needs_rotor_speed() const {
  for (const auto& s : series_) {
    if (s.schedule.kind == FundamentalKind::rotor_locked) return true;
  }
  return false;
}

void PeriodicDisturbance::validate_sampling(double spacing, double max_rotor_speed) const {
  require_positive(kOwner, "sampling spacing", spacing);
  const double nyquist = kPi / spacing;
  for (std::size_t k = 0; k < series_.size(); ++k) {
    const std::size_t n = series_[k].harmonics();
    if (n == 0) continue;
    const HarmonicSeries& series = series_[k];
    const std::string owner = std::string(kOwner) + ".series[" + std::to_string(k) + "]";
    if (series.schedule.kind != FundamentalKind::constant) {
      if (series.schedule.kind == FundamentalKind::rotor_locked && !(max_rotor_speed > 0.0)) {
        throw_invalid_field(owner, "schedule.rotor_ratio", series.schedule.rotor_ratio,
                            "be checked against the vehicle's maximum rotor speed, which was not given (" +
                                format_value(max_rotor_speed) +
                                "): pass QuadrotorParams.rotor_speed_max to validate_sampling / "
                                "PeriodicSampler for a rotor_locked series");
      }
      const double peak = series.schedule.max_fundamental(series.fundamental, max_rotor_speed);
      const double top = static_cast<double>(n) * peak;
      if (!(top < nyquist)) {
        const std::string field = peak_field(series.schedule, series.fundamental);
        const double value = field == "fundamental" ? series.fundamental
                             : field == "schedule.ramp_final" ? series.schedule.ramp_final
                             : field == "schedule.wobble_amplitude" ? series.schedule.wobble_amplitude
                             : field == "schedule.rotor_ratio"
                                 ? series.schedule.rotor_ratio
                                 : peak;  // a step value
        throw_invalid_field(
            owner, field, value,
            "keep the highest harmonic " + std::to_string(n) + " x the largest w0 the " +
                to_string(series.schedule.kind) + " schedule reaches (" + format_value(peak) +
                " rad/s" +
                (series.schedule.kind == FundamentalKind::rotor_locked
                     ? " = rotor_ratio x max rotor speed " + format_value(max_rotor_speed)
                     : std::string()) +
                ") = " + format_value(top) + " rad/s below the Nyquist frequency pi / spacing = " +
                format_value(nyquist) + " rad/s of the RK4 stage grid (spacing dt / (2 substeps) = " +
                format_value(spacing) + " s): a faster harmonic is aliased (raise substeps or lower dt)");
      }
      continue;
    }
    const double top = static_cast<double>(n) * series_[k].fundamental;
    if (!(top < nyquist)) {
      throw_invalid_field(
          std::string(kOwner) + ".series[" + std::to_string(k) + "]", "fundamental",
          series_[k].fundamental,
          "keep its highest harmonic " + std::to_string(n) + " w0 = " + format_value(top) +
              " rad/s below the Nyquist frequency pi / spacing = " + format_value(nyquist) +
              " rad/s of the RK4 stage grid (spacing dt / (2 substeps) = " + format_value(spacing) +
              " s): a faster harmonic is aliased (raise substeps or lower dt)");
    }
  }
}

void PeriodicDisturbance::compile() {
  compiled_.clear();
  sin_coeff_.clear();
  cos_coeff_.clear();
  for (const auto& s : series_) {
    compiled_.push_back({s.fundamental, sin_coeff_.size(), s.amplitudes.size()});
    for (std::size_t j = 0; j < s.amplitudes.size(); ++j) {
      const double phase = s.phases.empty() ? 0.0 : s.phases[j];
      sin_coeff_.push_back(s.amplitudes[j] * std::cos(phase));
      cos_coeff_.push_back(s.amplitudes[j] * std::sin(phase));
    }
  }
}

void PeriodicDisturbance::append(const HarmonicSeries& series, const Vector6d& gains) {
  series.validate();
  require_finite(kOwner, "gains", gains);
  series_.push_back(series);
  gains_.conservativeResize(6, gains_.cols() + 1);
  gains_.col(gains_.cols() - 1) = gains;
  compile();
}

Vector6d PeriodicDisturbance::evaluate(double t) const {
  Vector6d d = offset_;
  for (std::size_t k = 0; k < compiled_.size(); ++k) {
    const Compiled& s = compiled_[k];
    const FundamentalSchedule& schedule = series_[k].schedule;
    if (schedule.kind == FundamentalKind::rotor_locked) {
      throw std::invalid_argument(std::string(kOwner) + ".series[" + std::to_string(k) +
                                  "].schedule.kind (rotor_locked): evaluate(t) cannot know the "
                                  "rotor speed that sets w0; sample the disturbance with "
                                  "PeriodicSampler and set_rotor_speed() (the closed loop does)");
    }
    // The constant kind keeps its historical argument w0 t (bit-identical results).
    const double theta = schedule.kind == FundamentalKind::constant
                             ? s.fundamental * t
                             : schedule.phase_at(s.fundamental, t);
    double s1, c1;
    fast_sincos(theta, s1, c1);
    const double value = harmonic_sum(s1, c1, sin_coeff_.data() + s.begin,
                                      cos_coeff_.data() + s.begin, s.count);
    d += gains_.col(static_cast<Eigen::Index>(k)) * value;
  }
  return d;
}

Vector6d PeriodicDisturbance::evaluate_at_phases(const double* sin_fundamental,
                                                 const double* cos_fundamental) const {
  Vector6d d = offset_;
  for (std::size_t k = 0; k < compiled_.size(); ++k) {
    const Compiled& s = compiled_[k];
    const double value = harmonic_sum(sin_fundamental[k], cos_fundamental[k],
                                      sin_coeff_.data() + s.begin, cos_coeff_.data() + s.begin,
                                      s.count);
    d += gains_.col(static_cast<Eigen::Index>(k)) * value;
  }
  return d;
}

RowMatrix<6> PeriodicDisturbance::evaluate_series(
    const Eigen::Ref<const Eigen::VectorXd>& times) const {
  RowMatrix<6> out(times.size(), 6);
  for (Eigen::Index k = 0; k < times.size(); ++k) out.row(k) = evaluate(times(k)).transpose();
  return out;
}

PeriodicDisturbance& PeriodicDisturbance::add_series(int channel, const HarmonicSeries& series,
                                                     double gain) {
  require_channel(channel);
  require_finite(kOwner, "gain", gain);
  Vector6d g = Vector6d::Zero();
  g(channel) = gain;
  append(series, g);
  return *this;
}

PeriodicDisturbance& PeriodicDisturbance::add_series(const HarmonicSeries& series,
                                                     const Vector6d& gains) {
  append(series, gains);
  return *this;
}

PeriodicDisturbance& PeriodicDisturbance::add_sine(int channel, double amplitude,
                                                   double frequency, double phase) {
  require_channel(channel);
  require_finite(kOwner, "amplitude", amplitude);
  require_positive(kOwner, "frequency", frequency);
  require_finite(kOwner, "phase", phase);
  return add_series(channel, HarmonicSeries{frequency, {amplitude}, {phase}});
}

PeriodicDisturbance& PeriodicDisturbance::add_offset(const Vector6d& offset) {
  require_finite(kOwner, "offset", offset);
  offset_ += offset;
  return *this;
}

PeriodicDisturbance PeriodicDisturbance::sum_of_sines(int channel,
                                                      const std::vector<double>& amplitudes,
                                                      const std::vector<double>& frequencies,
                                                      const std::vector<double>& phases) {
  require_channel(channel);
  if (frequencies.size() != amplitudes.size()) {
    throw std::invalid_argument(std::string(kOwner) + ".frequencies (size " +
                                std::to_string(frequencies.size()) +
                                ") must have the size of amplitudes (" +
                                std::to_string(amplitudes.size()) + ")");
  }
  if (!phases.empty() && phases.size() != amplitudes.size()) {
    throw std::invalid_argument(std::string(kOwner) + ".phases (size " +
                                std::to_string(phases.size()) +
                                ") must be empty or have the size of amplitudes (" +
                                std::to_string(amplitudes.size()) + ")");
  }
  PeriodicDisturbance d;
  for (std::size_t i = 0; i < amplitudes.size(); ++i) {
    const std::string idx = "[" + std::to_string(i) + "]";
    require_finite(kOwner, "amplitudes" + idx, amplitudes[i]);
    require_positive(kOwner, "frequencies" + idx, frequencies[i]);
    if (!phases.empty()) require_finite(kOwner, "phases" + idx, phases[i]);
    d.add_sine(channel, amplitudes[i], frequencies[i], phases.empty() ? 0.0 : phases[i]);
  }
  return d;
}

PeriodicDisturbance PeriodicDisturbance::thesis_position() {
  Vector6d g;
  g << 1.0, 1.0, 1.0, 0.0, 0.0, 0.0;
  PeriodicDisturbance d;
  d.add_series(HarmonicSeries{15.0, std::vector<double>(10, 1.0), {}}, g);
  return d;
}

PeriodicDisturbance PeriodicDisturbance::thesis_attitude() {
  Vector6d g;
  g << 0.0, 0.0, 0.0, 1.0, 1.0, 1.0;
  PeriodicDisturbance d;
  d.add_series(HarmonicSeries{2.0 * kPi * 15.0, std::vector<double>(5, 2.0), {}}, g);
  return d;
}

PeriodicDisturbance PeriodicDisturbance::thesis() { return thesis_position() + thesis_attitude(); }

PeriodicDisturbance PeriodicDisturbance::constant(const Vector6d& offset) {
  PeriodicDisturbance d;
  d.add_offset(offset);
  return d;
}

PeriodicDisturbance& PeriodicDisturbance::operator+=(const PeriodicDisturbance& other) {
  if (&other == this) return *this += PeriodicDisturbance(other);
  const Eigen::Index cols = gains_.cols();
  series_.insert(series_.end(), other.series_.begin(), other.series_.end());
  gains_.conservativeResize(6, cols + other.gains_.cols());
  gains_.rightCols(other.gains_.cols()) = other.gains_;
  offset_ += other.offset_;
  compile();
  return *this;
}

bool PeriodicDisturbance::operator==(const PeriodicDisturbance& other) const {
  return series_ == other.series_ && gains_.cols() == other.gains_.cols() &&
         gains_ == other.gains_ && offset_ == other.offset_;
}

}  // namespace quadrobust
