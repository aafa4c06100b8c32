#include "quadrobust/environment/periodic_disturbance.hpp"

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
}

double HarmonicSeries::evaluate(double t) const {
  const double s1 = std::sin(fundamental * t);
  const double c1 = std::cos(fundamental * t);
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
         phases == other.phases;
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

void PeriodicDisturbance::validate_sampling(double spacing) const {
  require_positive(kOwner, "sampling spacing", spacing);
  const double nyquist = kPi / spacing;
  for (std::size_t k = 0; k < series_.size(); ++k) {
    const std::size_t n = series_[k].harmonics();
    if (n == 0) continue;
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
    double s1, c1;
    fast_sincos(s.fundamental * t, s1, c1);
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
