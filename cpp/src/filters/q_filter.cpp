#include "quadrobust/filters/q_filter.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <list>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <utility>

#include "quadrobust/common/validation.hpp"
#include "quadrobust/filters/transfer_function.hpp"

namespace quadrobust {

namespace {

using cd = std::complex<double>;

constexpr double kPi = 3.14159265358979323846;
constexpr const char* kOwner = "QFilterParams";

/// Lower corner of band i (thesis kind): max(i w0 - sigma, floor).
double lower_corner(const QFilterParams& p, int i) {
  return std::max(i * p.fundamental - p.sigma(), p.lower_corner_floor);
}
double upper_corner(const QFilterParams& p, int i) { return i * p.fundamental + p.sigma(); }

/// e^x - 1 for complex x without cancellation near 0.
cd expm1c(cd x) {
  const double b = x.imag();
  const double sh = std::sin(0.5 * b);
  const double em1 = std::expm1(x.real());
  // e^a cos b - 1 = expm1(a) cos b + (cos b - 1), cos b - 1 = -2 sin^2(b/2).
  return {em1 * std::cos(b) - 2.0 * sh * sh, (em1 + 1.0) * std::sin(b)};
}

// Series terms at most kNegligible times a partial sum cannot change it: below half
// its rounding step, also when the sum is a power of two (step 2^-53 below it).
constexpr double kNegligible = 0x1p-56;

/// E1(x) = (e^x - 1)/x and E2(x) = (e^x - 1 - x)/x^2, accurate for every x.
void phi_functions(cd x, cd& e1, cd& e2) {
  if (std::abs(x) < 0.25) {
    // Taylor series: E1 = sum x^j/(j+1)!, E2 = sum x^j/(j+2)!; 18 terms reach
    // 0.25^18/20! ~ 1e-29 relative. Stopping once a term cannot change any part of
    // either sum gives the bits of all 18: every later term is smaller (|x|/(j+2) <
    // 1/8), so none of them changes a sum either.
    cd term1 = 1.0;  // x^j/(j+1)!
    cd term2 = 0.5;  // x^j/(j+2)!
    e1 = 0.0;
    e2 = 0.0;
    // |re| + |im| bounds the modulus, which bounds either part of every later term.
    const auto size = [](cd z) { return std::abs(z.real()) + std::abs(z.imag()); };
    const auto smaller_part = [](cd z) { return std::min(std::abs(z.real()), std::abs(z.imag())); };
    for (int j = 0; j < 18; ++j) {
      if (size(term1) <= kNegligible * smaller_part(e1) && size(term2) <= kNegligible * smaller_part(e2)) break;
      e1 += term1;
      e2 += term2;
      term1 *= x / static_cast<double>(j + 2);
      term2 *= x / static_cast<double>(j + 3);
    }
    return;
  }
  const cd em1 = expm1c(x);
  e1 = em1 / x;
  e2 = (em1 - x) / (x * x);
}

/// phi_functions for a real x in real arithmetic (the real modes: the retune cost).
/// Same bits as phi_functions(cd(x)): with zero imaginary parts every complex operation
/// there reduces to the real one here (no FMA contraction in ISO C++ mode; the complex
/// division of a real by a real is that quotient).
void phi_functions(double x, double& e1, double& e2) {
  if (std::abs(x) < 0.25) {
    double term1 = 1.0;
    double term2 = 0.5;
    e1 = 0.0;
    e2 = 0.0;
    // x / (j + 3), term 2's factor, is term 1's factor one step later: one division each.
    double factor = x / 2.0;
    for (int j = 0; j < 18; ++j) {
      // Checked every other term from the sixth on (stopping later is as exact; fewer
      // checks, a shorter loop).
      if (j >= 6 && (j & 1) == 0 && std::abs(term1) <= kNegligible * std::abs(e1) &&
          std::abs(term2) <= kNegligible * std::abs(e2)) {
        break;
      }
      e1 += term1;
      e2 += term2;
      const double next = x / static_cast<double>(j + 3);
      term1 *= factor;
      term2 *= next;
      factor = next;
    }
    return;
  }
  const double em1 = std::expm1(x);
  e1 = em1 / x;
  e2 = (em1 - x) / (x * x);
}

/// e^{-x} sum_{j >= m} x^j / j! * weight(j), summed until the terms are negligible.
/// With weight 1 this is the regularised lower incomplete gamma function P(m, x).
template <typename Weight>
double poisson_tail(int m, double x, Weight weight) {
  double term = std::exp(-x);  // e^{-x} x^j / j!, starting at j = 0
  for (int j = 1; j <= m; ++j) term *= x / j;
  double sum = 0.0;
  for (int j = m; j < m + 200; ++j) {
    const double add = term * weight(j);
    sum += add;
    if (j > m && std::abs(add) <= 1e-18 * std::abs(sum)) break;
    term *= x / (j + 1);
  }
  return sum;
}

long double binomial_coefficient(int n, int k) {
  long double c = 1.0L;
  for (int i = 1; i <= k; ++i) c = c * (n - k + i) / i;
  return c;
}

}  // namespace

// ---------------------------------------------------------------- params

std::string_view to_string(QFilterKind kind) {
  switch (kind) {
    case QFilterKind::thesis: return "thesis";
    case QFilterKind::notch: return "notch";
    case QFilterKind::binomial: return "binomial";
    case QFilterKind::transfer_function: return "transfer_function";
  }
  return "unknown";
}

QFilterKind q_filter_kind_from_string(std::string_view name) {
  if (name == "thesis") return QFilterKind::thesis;
  if (name == "notch") return QFilterKind::notch;
  if (name == "binomial") return QFilterKind::binomial;
  if (name == "transfer_function") return QFilterKind::transfer_function;
  throw std::invalid_argument("QFilterParams.kind ('" + std::string(name) +
                              "') must be one of 'thesis', 'notch', 'binomial', 'transfer_function'");
}

namespace {

std::string format_coefficients(const std::vector<double>& c) {
  std::string out = "[";
  for (std::size_t i = 0; i < c.size(); ++i) out += (i ? ", " : "") + format_value(c[i]);
  return out + "]";
}

[[noreturn]] void throw_coefficients(const char* field, const std::vector<double>& c,
                                     const std::string& rule) {
  throw std::invalid_argument(std::string(kOwner) + "." + field + " (" + format_coefficients(c) +
                              ") must " + rule);
}

/// The rules of the transfer_function kind (q_filter.hpp).
void validate_transfer_function(const QFilterParams& p) {
  for (const auto& [field, c] : {std::pair<const char*, const std::vector<double>*>{"numerator", &p.numerator},
                                 {"denominator", &p.denominator}}) {
    for (double v : *c) {
      if (!std::isfinite(v)) throw_coefficients(field, *c, "have finite coefficients");
    }
  }
  if (p.denominator.size() < 2 || p.denominator.front() == 0.0) {
    throw_coefficients("denominator", p.denominator,
                       "have a non-zero leading coefficient and degree >= 1 (coefficients in "
                       "descending powers of s)");
  }
  const int order = static_cast<int>(p.denominator.size()) - 1;
  if (order > kMaxTransferFunctionOrder) {
    throw_coefficients("denominator", p.denominator,
                       "have degree <= " + std::to_string(kMaxTransferFunctionOrder) + " (it has " +
                           std::to_string(order) + ")");
  }
  const std::vector<double> num = trim_leading_zeros(p.numerator);
  if (num.empty()) throw_coefficients("numerator", p.numerator, "have a non-zero coefficient");
  if (num.size() >= p.denominator.size()) {
    throw_coefficients("numerator", p.numerator,
                       "have a lower degree than the denominator (" + std::to_string(order) +
                           "): Q must be strictly proper, since the velocity DOB realises s Q and a "
                           "feedthrough of Q closes an algebraic loop through the observer");
  }
  for (const std::complex<double>& pole : polynomial_roots(p.denominator, "QFilterParams.denominator")) {
    if (!(pole.real() < 0.0)) {
      throw_coefficients("denominator", p.denominator,
                         "have every root in the open left half-plane (a stable Q): it has a pole at " +
                             format_value(pole.real()) + (pole.imag() < 0 ? " - " : " + ") +
                             format_value(std::abs(pole.imag())) + "j");
    }
  }
  const double dc = num.back() / p.denominator.back();
  if (!(std::abs(dc - 1.0) <= 1e-9)) {
    throw_coefficients("numerator", p.numerator,
                       "give Q(0) = numerator[-1] / denominator[-1] = 1 within 1e-9 (it is " +
                           format_value(dc) +
                           "): a DOB with Q(0) != 1 leaves part of a constant disturbance; scale "
                           "the numerator yourself if that is what you mean");
  }
  partial_fractions(p.numerator, p.denominator);  // throws if the poles cannot be separated
}

}  // namespace

void QFilterParams::validate() const {
  if (kind != QFilterKind::thesis && kind != QFilterKind::notch && kind != QFilterKind::binomial &&
      kind != QFilterKind::transfer_function) {
    throw_invalid_field(kOwner, "kind", static_cast<double>(static_cast<int>(kind)),
                        "be thesis, notch, binomial or transfer_function");
  }
  if (kind == QFilterKind::transfer_function) {
    validate_transfer_function(*this);
  } else {
    if (!numerator.empty()) throw_coefficients("numerator", numerator, "be empty unless kind is 'transfer_function'");
    if (!denominator.empty()) throw_coefficients("denominator", denominator, "be empty unless kind is 'transfer_function'");
  }
  require_positive(kOwner, "cutoff", cutoff);
  require_positive(kOwner, "fundamental", fundamental);
  if (n_bandpass < 0) throw_invalid_field(kOwner, "n_bandpass", n_bandpass, "be >= 0");
  if (n_bandpass > kMaxBands) {
    // A cost bound, not an accuracy one (q_filter.hpp): building is O(N^2).
    throw_invalid_field(kOwner, "n_bandpass", n_bandpass,
                        "be <= " + std::to_string(kMaxBands) +
                            ": building the bank costs O(n_bandpass^2) (0.1 s at 1000, 8 s at "
                            "10 000) and every update O(n_bandpass)");
  }
  require_positive(kOwner, "bandwidth", bandwidth);
  if (order < 1) throw_invalid_field(kOwner, "order", order, "be >= 1");
  if (order > kMaxBinomialOrder) {
    throw_invalid_field(kOwner, "order", order,
                        "be <= " + std::to_string(kMaxBinomialOrder) +
                            ": the binomial Q = sum_m C(k,m) (-1)^(m+1) (g/(s+g))^m cancels "
                            "coefficients of size 2^k: from k = 31 the discrete s Q (from 46 the "
                            "discrete Q) is no longer within 1 % of the analytic response");
  }
  require_nonnegative(kOwner, "lower_corner_floor", lower_corner_floor);

  if (n_bandpass == 0 || kind == QFilterKind::transfer_function) return;
  const double s = sigma();
  if (kind == QFilterKind::thesis) {
    if (lower_corner_floor == 0.0 && !(fundamental - s > 0.0)) {
      throw_invalid_field(
          kOwner, "bandwidth", bandwidth,
          "be < 2 * fundamental (" + format_value(2.0 * fundamental) +
              ") so every band's lower corner i*fundamental - bandwidth/2 is > 0 (band 1: " +
              format_value(fundamental - s) + "), or set lower_corner_floor > 0");
    }
    if (!(lower_corner_floor < fundamental + s)) {
      throw_invalid_field(kOwner, "lower_corner_floor", lower_corner_floor,
                          "be < fundamental + bandwidth/2 (" + format_value(fundamental + s) +
                              "), the upper corner of band 1");
    }
  } else if (kind == QFilterKind::notch) {
    if (!(s < fundamental)) {
      throw_invalid_field(kOwner, "bandwidth", bandwidth,
                          "be < 2 * fundamental (" + format_value(2.0 * fundamental) +
                              ") for kind notch, so every pole pair is complex "
                              "(zeta_i = bandwidth / (2 i fundamental) < 1)");
    }
  }
}

void QFilterParams::validate_sampling(double dt) const {
  validate();
  require_positive("QFilter", "dt", dt);
  const double nyquist = kPi / dt;
  if (kind == QFilterKind::transfer_function) {
    for (const std::complex<double>& pole : polynomial_roots(denominator, "QFilterParams.denominator")) {
      const std::string where = format_value(pole.real()) + (pole.imag() < 0 ? " - " : " + ") +
                                format_value(std::abs(pole.imag())) + "j";
      if (!(std::abs(pole) < 0.5 * nyquist)) {
        throw_coefficients("denominator", denominator,
                           "have every pole below half the Nyquist frequency, pi/(2 dt) = " +
                               format_value(0.5 * nyquist) + " rad/s at dt = " + format_value(dt) +
                               " s: the pole " + where + " has |p| = " + format_value(std::abs(pole)));
      }
      if (!(-pole.real() * dt >= kMinPoleDt)) {
        throw_coefficients("denominator", denominator,
                           "have every pole resolvable at dt = " + format_value(dt) +
                               " s (|Re p| dt >= 1e-10): the pole " + where +
                               " is not resolved from z = 1 in double precision");
      }
    }
    return;
  }
  if (!(cutoff < nyquist)) {
    throw_invalid_field(kOwner, "cutoff", cutoff,
                        "be < the Nyquist frequency pi/dt (" + format_value(nyquist) + ")");
  }
  // Every mode must be resolvable at dt (header): the slowest real pole (thesis: the
  // lowest corner; notch: the pairs' damping sigma) times dt at least kMinPoleDt.
  const auto require_resolved = [&](const char* field, double value, double pole, const char* what) {
    if (!(pole * dt >= kMinPoleDt)) {
      throw_invalid_field(kOwner, field, value,
                          std::string("make the ") + what + " (" + format_value(pole) +
                              " rad/s) at least 1e-10 / dt = " + format_value(kMinPoleDt / dt) +
                              " rad/s: a slower mode's pole e^{p dt} is not resolved from z = 1 in "
                              "double precision");
    }
  };
  require_resolved("cutoff", cutoff, cutoff, "cutoff");
  if (kind == QFilterKind::thesis && n_bandpass > 0) {
    // Lower corners grow with i, so band 1's is the lowest (floored or not).
    const double lowest = lower_corner(*this, 1);
    const bool floored = lower_corner_floor > 0.0 && lowest == lower_corner_floor;
    require_resolved(floored ? "lower_corner_floor" : "bandwidth", floored ? lower_corner_floor : bandwidth,
                     lowest, "lowest band corner max(fundamental - bandwidth/2, lower_corner_floor)");
  }
  if (kind == QFilterKind::notch && n_bandpass > 0) {
    require_resolved("bandwidth", bandwidth, sigma(), "notch damping bandwidth/2");
  }
  if (kind != QFilterKind::binomial && n_bandpass > 0) {
    const double top = n_bandpass * fundamental + sigma();
    if (!(top < nyquist)) {
      throw_invalid_field(kOwner, "n_bandpass", n_bandpass,
                          "keep n_bandpass * fundamental + bandwidth/2 (" + format_value(top) +
                              ") below the Nyquist frequency pi/dt (" + format_value(nyquist) +
                              ") (harmonics above Nyquist)");
    }
  }
}

// ---------------------------------------------------------------- analytic response

std::complex<double> q_filter_sensitivity(const QFilterParams& p, double omega) {
  const cd s(0.0, omega);
  switch (p.kind) {
    case QFilterKind::thesis: return 1.0 - q_filter_response(p, omega);
    case QFilterKind::notch: {
      cd h = s / (s + p.cutoff);
      const double two_sigma = p.bandwidth;
      for (int i = 1; i <= p.n_bandpass; ++i) {
        const double w = i * p.fundamental;
        const double num = w * w - omega * omega;  // s^2 + w^2 on the j omega axis
        h *= num / cd(num, two_sigma * omega);
      }
      return h;
    }
    case QFilterKind::binomial: return std::pow(s / (s + p.cutoff), p.order);
    case QFilterKind::transfer_function: return 1.0 - q_filter_response(p, omega);
  }
  return 0.0;
}

std::complex<double> q_filter_response(const QFilterParams& p, double omega) {
  if (p.kind == QFilterKind::transfer_function) {
    const cd s(0.0, omega);
    return evaluate_polynomial(p.numerator, s) / evaluate_polynomial(p.denominator, s);
  }
  if (p.kind != QFilterKind::thesis) return 1.0 - q_filter_sensitivity(p, omega);
  const cd s(0.0, omega);
  cd q = p.cutoff / (s + p.cutoff);
  for (int i = 1; i <= p.n_bandpass; ++i) {
    const double a = upper_corner(p, i);
    const double b = lower_corner(p, i);
    q += a / (s + a) - b / (s + b);
  }
  return q;
}

// ---------------------------------------------------------------- design cache

namespace {

std::uint64_t bits_of(double v) {
  std::uint64_t b = 0;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

/// Everything a design depends on, doubles by their bit patterns (so 0.0 and -0.0, which
/// may round differently, are different keys).
struct DesignKey {
  int kind = 0;
  int n_bandpass = 0;
  int order = 0;
  bool derivative = false;
  std::uint64_t cutoff = 0, fundamental = 0, bandwidth = 0, floor = 0, dt = 0;
  std::vector<std::uint64_t> numerator, denominator;

  bool operator==(const DesignKey& o) const {
    return kind == o.kind && n_bandpass == o.n_bandpass && order == o.order && derivative == o.derivative &&
           cutoff == o.cutoff && fundamental == o.fundamental && bandwidth == o.bandwidth && floor == o.floor &&
           dt == o.dt && numerator == o.numerator && denominator == o.denominator;
  }
};

struct DesignKeyHash {
  std::size_t operator()(const DesignKey& k) const {
    // Each 64-bit word scrambled by the splitmix64 finaliser, then combined
    // (order-dependent), one word at a time.
    std::uint64_t h = 0x9e3779b97f4a7c15ull;
    const auto mix = [&h](std::uint64_t w) {
      w = (w ^ (w >> 30)) * 0xbf58476d1ce4e5b9ull;
      w = (w ^ (w >> 27)) * 0x94d049bb133111ebull;
      w ^= w >> 31;
      h = (h ^ w) * 0x100000001b3ull + 0x9e3779b97f4a7c15ull;
    };
    mix(static_cast<std::uint64_t>(k.kind));
    mix(static_cast<std::uint64_t>(k.n_bandpass));
    mix(static_cast<std::uint64_t>(k.order));
    mix(k.derivative ? 1u : 0u);
    for (std::uint64_t w : {k.cutoff, k.fundamental, k.bandwidth, k.floor, k.dt}) mix(w);
    mix(k.numerator.size());
    for (std::uint64_t w : k.numerator) mix(w);
    mix(k.denominator.size());
    for (std::uint64_t w : k.denominator) mix(w);
    return static_cast<std::size_t>(h);
  }
};

DesignKey make_design_key(const QFilterParams& p, double dt, bool derivative) {
  DesignKey k;
  k.kind = static_cast<int>(p.kind);
  k.n_bandpass = p.n_bandpass;
  k.order = p.order;
  k.derivative = derivative;
  k.cutoff = bits_of(p.cutoff);
  k.fundamental = bits_of(p.fundamental);
  k.bandwidth = bits_of(p.bandwidth);
  k.floor = bits_of(p.lower_corner_floor);
  k.dt = bits_of(dt);
  k.numerator.reserve(p.numerator.size());
  for (double v : p.numerator) k.numerator.push_back(bits_of(v));
  k.denominator.reserve(p.denominator.size());
  for (double v : p.denominator) k.denominator.push_back(bits_of(v));
  return k;
}

/// Least-recently-used table of immutable prototypes (header, "Design cache").
class DesignCache {
 public:
  std::shared_ptr<const QFilter> find(const DesignKey& key) {
    const std::lock_guard<std::mutex> lock(mutex_);
    const auto it = index_.find(key);
    if (it == index_.end()) {
      ++misses_;
      return nullptr;
    }
    ++hits_;
    entries_.splice(entries_.begin(), entries_, it->second);  // now the most recent
    return it->second->prototype;
  }

  void insert(DesignKey key, std::shared_ptr<const QFilter> prototype) {
    const std::size_t states = static_cast<std::size_t>(prototype->order());
    if (states > QFilterDesignCache::kMaxStates) return;  // alone above the bound: not kept
    const std::lock_guard<std::mutex> lock(mutex_);
    if (index_.count(key) != 0) return;  // another thread designed it meanwhile (same bits)
    entries_.push_front(Entry{key, std::move(prototype), states});
    index_.emplace(std::move(key), entries_.begin());
    states_ += states;
    while (entries_.size() > QFilterDesignCache::kMaxEntries || states_ > QFilterDesignCache::kMaxStates) {
      const Entry& oldest = entries_.back();
      states_ -= oldest.states;
      index_.erase(oldest.key);
      entries_.pop_back();
    }
  }

  void clear() {
    const std::lock_guard<std::mutex> lock(mutex_);
    index_.clear();
    entries_.clear();
    states_ = hits_ = misses_ = 0;
  }

  QFilterCacheStats stats() {
    const std::lock_guard<std::mutex> lock(mutex_);
    QFilterCacheStats s;
    s.hits = hits_;
    s.misses = misses_;
    s.entries = entries_.size();
    s.states = states_;
    return s;
  }

 private:
  struct Entry {
    DesignKey key;
    std::shared_ptr<const QFilter> prototype;
    std::size_t states;
  };
  std::mutex mutex_;
  std::list<Entry> entries_;  // most recently used first
  std::unordered_map<DesignKey, std::list<Entry>::iterator, DesignKeyHash> index_;
  std::size_t states_ = 0, hits_ = 0, misses_ = 0;
};

DesignCache& design_cache() {
  static DesignCache cache;
  return cache;
}

std::atomic<bool> g_design_cache_enabled{true};

}  // namespace

void QFilterDesignCache::set_enabled(bool enabled) { g_design_cache_enabled.store(enabled); }
bool QFilterDesignCache::enabled() { return g_design_cache_enabled.load(); }
void QFilterDesignCache::clear() { design_cache().clear(); }
QFilterCacheStats QFilterDesignCache::stats() { return design_cache().stats(); }

// ---------------------------------------------------------------- realisation

struct QFilter::Continuous {
  std::vector<std::pair<double, double>> real;  // (pole, residue)
  std::vector<std::pair<cd, cd>> pairs;         // (upper pole, residue)
  int chain_order = 0;
  double chain_rate = 0.0;
  std::vector<double> chain_output;
  // Jordan chains (transfer_function's repeated poles): pole, output coefficients of
  // x_k = u/(s-p)^k, and whether it stands for a conjugate pair (output 2 Re).
  struct Jordan {
    cd pole;
    std::vector<cd> output;
    bool pair = false;
  };
  std::vector<Jordan> jordan;
  double direct = 0.0;
};

namespace {

/// Two real poles closer than this (relative) are one mode (their residues summed).
bool same_real_pole(double a, double b) {
  return std::abs(a - b) <= 1e-12 * std::max(std::abs(a), std::abs(b));
}

void add_real_mode(std::vector<std::pair<double, double>>& modes, double pole, double residue) {
  for (auto& m : modes) {
    if (same_real_pole(m.first, pole)) {
      m.second += residue;
      return;
    }
  }
  modes.emplace_back(pole, residue);
}

bool is_bank(QFilterKind kind) { return kind == QFilterKind::thesis || kind == QFilterKind::notch; }

}  // namespace

QFilter::QFilter(const QFilterParams& params, double dt, bool derivative)
    : params_(params), dt_(dt), derivative_(derivative) {
  if (!QFilterDesignCache::enabled()) {
    design();
    return;
  }
  DesignKey key = make_design_key(params, dt, derivative);
  if (std::shared_ptr<const QFilter> prototype = design_cache().find(key)) {
    *this = *prototype;  // the prototype was validated and designed from these exact bits
    return;
  }
  design();
  design_cache().insert(std::move(key), std::make_shared<const QFilter>(*this));
}

void QFilter::design() {
  params_.validate_sampling(dt_);
  if (is_bank(params_.kind)) {
    size_bank();
    realise_bank();
    discretise_modes();
    compute_steady_states();
    reset(0.0);
    return;
  }
  const QFilterParams& p = params_;
  const double g = p.cutoff;
  Continuous c;
  if (p.kind == QFilterKind::transfer_function) {
    // Simple poles become the modes the other kinds use; repeated ones Jordan chains.
    for (const PoleTerm& t : partial_fractions(p.numerator, p.denominator).terms) {
      if (t.pole.imag() < 0.0) continue;  // the pair's upper pole stands for both
      if (t.multiplicity == 1 && t.pole.imag() == 0.0) {
        add_real_mode(c.real, t.pole.real(), t.coefficients[0].real());
      } else if (t.multiplicity == 1) {
        c.pairs.emplace_back(t.pole, t.coefficients[0]);
      } else {
        c.jordan.push_back({t.pole, t.coefficients, t.pole.imag() != 0.0});
      }
    }
  } else {
    // binomial: 1 - Q = (1 - G)^k with G = g/(s+g), so Q = sum_{m=1..k} C(k,m) (-1)^{m+1} G^m.
    c.chain_order = p.order;
    c.chain_rate = g;
    for (int m = 1; m <= p.order; ++m) {
      const double sign = (m % 2 == 1) ? 1.0 : -1.0;
      c.chain_output.push_back(sign * static_cast<double>(binomial_coefficient(p.order, m)));
    }
  }

  if (derivative_) {
    for (auto& m : c.real) {
      c.direct += m.second;
      m.second *= m.first;
    }
    for (auto& m : c.pairs) {
      c.direct += 2.0 * m.second.real();
      m.second *= m.first;
    }
    if (c.chain_order > 0) {
      // C' = C A with A = -g I + g (subdiagonal ones): C'_j = g (c_{j+1} - c_j); D' = C B = g c_1.
      const int k = c.chain_order;
      std::vector<double> out(k);
      for (int j = 0; j < k; ++j) {
        const double next = (j + 1 < k) ? c.chain_output[j + 1] : 0.0;
        out[j] = c.chain_rate * (next - c.chain_output[j]);
      }
      c.direct += c.chain_rate * c.chain_output[0];
      c.chain_output = std::move(out);
    }
    for (auto& j : c.jordan) {
      // s x_k = p x_k + x_{k-1} (x_0 = u): s y = c_1 u + sum_k (p c_k + c_{k+1}) x_k.
      const std::size_t m = j.output.size();
      c.direct += (j.pair ? 2.0 : 1.0) * j.output[0].real();
      std::vector<cd> out(m);
      for (std::size_t k = 0; k < m; ++k) out[k] = j.pole * j.output[k] + (k + 1 < m ? j.output[k + 1] : cd(0.0));
      j.output = std::move(out);
    }
  }
  set_modes(c);
  discretise_modes();
  build(c);
  compute_steady_states();
  reset(0.0);
}

void QFilter::size_bank() {
  // The most modes any fundamental can give (header): thesis 2N + 1 real modes (none
  // merged), notch one real mode and N pairs.
  const std::size_t n = static_cast<std::size_t>(params_.n_bandpass);
  const std::size_t terms = params_.kind == QFilterKind::thesis ? 2 * n + 1 : 1;
  const std::size_t pairs = params_.kind == QFilterKind::notch ? n : 0;
  for (std::vector<double>* v : {&real_pole_, &real_residue_, &real_lam_, &real_in_, &real_x_, &real_ss_,
                                 &mode_value_, &mode_residue_, &term_pole_, &term_residue_, &term_value_}) {
    v->assign(terms, 0.0);
  }
  mode_map_.assign(terms, -1);
  term_mode_.assign(terms, -1);
  pair_pole_.assign(pairs, 0.0);
  pair_residue_.assign(pairs, 0.0);
  for (std::vector<double>* v : {&pair_lam_re_, &pair_lam_im_, &pair_in_re_, &pair_in_im_, &pair_x_re_,
                                 &pair_x_im_, &pair_ss_re_, &pair_ss_im_, &pair_value_, &pair_slope_}) {
    v->assign(pairs, 0.0);
  }
}

void QFilter::realise_bank() {
  direct_ = 0.0;
  if (params_.kind == QFilterKind::thesis) {
    realise_thesis();
  } else {
    realise_notch();
  }
  // The derivative filter s Q: per mode s r/(s-p) = r + r p/(s-p) (header).
  if (!derivative_) return;
  for (std::size_t m = 0; m < n_real_; ++m) {
    direct_ += real_residue_[m];
    real_residue_[m] *= real_pole_[m];
  }
  for (std::size_t k = 0; k < pair_pole_.size(); ++k) {
    direct_ += 2.0 * pair_residue_[k].real();
    pair_residue_[k] *= pair_pole_[k];
  }
}

void QFilter::realise_thesis() {
  const QFilterParams& p = params_;
  n_real_ = 0;
  // Term j joins the first realised mode with the same pole (coincident corners of
  // different bands), or opens a new one.
  const auto add_term = [this](std::size_t j, double pole, double residue) {
    term_pole_[j] = pole;
    term_residue_[j] = residue;
    for (std::size_t m = 0; m < n_real_; ++m) {
      if (same_real_pole(real_pole_[m], pole)) {
        real_residue_[m] += residue;
        term_mode_[j] = static_cast<int>(m);
        return;
      }
    }
    real_pole_[n_real_] = pole;
    real_residue_[n_real_] = residue;
    term_mode_[j] = static_cast<int>(n_real_);
    ++n_real_;
  };
  const double g = p.cutoff;
  add_term(0, -g, g);
  for (int i = 1; i <= p.n_bandpass; ++i) {
    const double a = upper_corner(p, i);
    const double b = lower_corner(p, i);
    add_term(2 * i - 1, -a, a);
    add_term(2 * i, -b, -b);
  }
  // Drop modes whose residues cancelled (coincident corners of different bands),
  // keeping the order of the others.
  std::size_t kept = 0;
  for (std::size_t m = 0; m < n_real_; ++m) {
    if (std::abs(real_residue_[m]) <= 1e-12 * std::abs(real_pole_[m])) {
      mode_map_[m] = -1;
      continue;
    }
    mode_map_[m] = static_cast<int>(kept);
    real_pole_[kept] = real_pole_[m];
    real_residue_[kept] = real_residue_[m];
    ++kept;
  }
  for (std::size_t j = 0; j < term_mode_.size(); ++j) term_mode_[j] = mode_map_[term_mode_[j]];
  n_real_ = kept;
}

void QFilter::realise_notch() {
  // 1 - Q = H = [s/(s+g)] prod_i F_i, F_i = (s^2 + w_i^2)/(s^2 + 2 sigma s + w_i^2);
  // the residues of Q are minus those of H, all poles simple.
  const QFilterParams& p = params_;
  const double g = p.cutoff;
  const double sigma = p.sigma();
  const int n = p.n_bandpass;
  // Pole -g: Res_H = -g prod_i F_i(-g).
  double prod = 1.0;
  for (int i = 1; i <= n; ++i) {
    const double w = i * p.fundamental;
    prod *= (g * g + w * w) / ((g - sigma) * (g - sigma) + (w - sigma) * (w + sigma));
  }
  n_real_ = 1;
  real_pole_[0] = -g;
  real_residue_[0] = g * prod;
  term_pole_[0] = -g;
  term_residue_[0] = g * prod;
  term_mode_[0] = 0;
  // Pole p_k = -sigma + j wd_k, wd_k = sqrt(w_k^2 - sigma^2). There
  // p^2 + w_k^2 = -2 sigma p, p - conj(p) = 2 j wd_k, and for i != k
  // F_i(p_k) = 1 - 2 sigma p_k / (w_i^2 - w_k^2) (exact identities, no cancellation).
  for (int k = 1; k <= n; ++k) {
    const double wk = k * p.fundamental;
    const double wd = std::sqrt((wk - sigma) * (wk + sigma));
    const cd pk(-sigma, wd);
    cd res = pk / (pk + g) * (-2.0 * sigma * pk) / cd(0.0, 2.0 * wd);
    for (int i = 1; i <= n; ++i) {
      if (i == k) continue;
      const double wi = i * p.fundamental;
      res *= 1.0 - 2.0 * sigma * pk / ((wi - wk) * (wi + wk));
    }
    pair_pole_[k - 1] = pk;
    pair_residue_[k - 1] = -res;
  }
}

void QFilter::set_modes(Continuous& c) {
  n_real_ = c.real.size();
  for (std::vector<double>* v : {&real_pole_, &real_residue_, &real_lam_, &real_in_, &real_x_, &real_ss_}) {
    v->assign(n_real_, 0.0);
  }
  for (std::size_t i = 0; i < n_real_; ++i) {
    real_pole_[i] = c.real[i].first;
    real_residue_[i] = c.real[i].second;
  }
  const std::size_t np = c.pairs.size();
  pair_pole_.resize(np);
  pair_residue_.resize(np);
  for (std::vector<double>* v : {&pair_lam_re_, &pair_lam_im_, &pair_in_re_, &pair_in_im_, &pair_x_re_,
                                 &pair_x_im_, &pair_ss_re_, &pair_ss_im_}) {
    v->assign(np, 0.0);
  }
  for (std::size_t k = 0; k < np; ++k) {
    pair_pole_[k] = c.pairs[k].first;
    pair_residue_[k] = c.pairs[k].second;
  }
  direct_ = c.direct;
}

void QFilter::discretise_modes() {
  const double T = dt_;
  feedthrough_ = direct_;

  // First-order hold equivalent of r/(s-p), x = p T:
  //   lambda = e^x, input gain r T E1(x)^2, feedthrough r T E2(x),
  // with E1 = (e^x - 1)/x and E2 = (e^x - 1 - x)/x^2 (derivation: with the input
  // linear between samples, x_{n+1} = e^{pT} x_n + G0 u_n + G1 (u_{n+1} - u_n)/T,
  // G0 = T E1, G1 = T^2 E2; the state xi = x - G1 u / T removes u_{n+1}).
  for (std::size_t i = 0; i < n_real_; ++i) {
    const double pole = real_pole_[i];
    const double residue = real_residue_[i];
    double e1, e2;
    phi_functions(pole * T, e1, e2);
    real_lam_[i] = std::exp(pole * T);
    real_in_[i] = residue * T * (e1 * e1);
    feedthrough_ += residue * T * e2;
  }
  for (std::size_t k = 0; k < pair_pole_.size(); ++k) {
    const cd pole = pair_pole_[k];
    const cd residue = pair_residue_[k];
    cd e1, e2;
    phi_functions(pole * T, e1, e2);
    const cd lam = std::exp(pole * T);
    // The conjugate pair contributes 2 Re(.) of one complex mode: the state carries
    // twice the input gain and the output is its real part.
    const cd in = 2.0 * residue * T * e1 * e1;
    pair_lam_re_[k] = lam.real();
    pair_lam_im_[k] = lam.imag();
    pair_in_re_[k] = in.real();
    pair_in_im_[k] = in.imag();
    feedthrough_ += 2.0 * (residue * T * e2).real();
  }
}

void QFilter::compute_steady_states() {
  for (std::size_t i = 0; i < n_real_; ++i) real_ss_[i] = real_in_[i] / (1.0 - real_lam_[i]);
  for (std::size_t k = 0; k < pair_lam_re_.size(); ++k) {
    const cd ss = cd(pair_in_re_[k], pair_in_im_[k]) / (1.0 - cd(pair_lam_re_[k], pair_lam_im_[k]));
    pair_ss_re_[k] = ss.real();
    pair_ss_im_[k] = ss.imag();
  }
}

void QFilter::build(const Continuous& c) {
  // The chain and the Jordan chains (binomial, transfer_function); the simple modes
  // are discretise_modes()'.
  const double T = dt_;
  if (c.chain_order > 0) {
    // Chain A = -g I + g N (N: ones on the subdiagonal), B = g e_1, x = g T:
    //   Phi = e^{AT} lower-triangular Toeplitz, phi_j = e^{-x} x^j / j!,
    //   G0_m = P(m, x),  G1_m = (1/g) e^{-x} sum_{j>=m} (j+1-m) x^{j+1}/(j+1)!  (m = 1..k),
    // P the regularised lower incomplete gamma function, both summed as
    // positive series (no cancellation for small x).
    const int k = c.chain_order;
    const double g = c.chain_rate;
    const double x = g * T;
    chain_order_ = k;
    chain_rate_ = g;
    chain_output_ = c.chain_output;
    chain_phi_.assign(k, 0.0);
    double term = std::exp(-x);
    for (int j = 0; j < k; ++j) {
      chain_phi_[j] = term;
      term *= x / (j + 1);
    }
    std::vector<double> g0(k), g1(k);
    for (int m = 1; m <= k; ++m) {
      g0[m - 1] = poisson_tail(m, x, [](int) { return 1.0; });
      // sum_{j>=m} (j+1-m) x^{j+1}/(j+1)! = sum_{i>=m+1} (i-m) x^i / i!
      g1[m - 1] = poisson_tail(m + 1, x, [m](int i) { return static_cast<double>(i - m); }) / g;
    }
    // beta = G0 + (Phi - I) G1 / T ; feedthrough += C G1 / T.
    chain_in_.assign(k, 0.0);
    for (int m = 0; m < k; ++m) {
      double phi_g1 = 0.0;
      for (int j = 0; j <= m; ++j) phi_g1 += chain_phi_[j] * g1[m - j];
      chain_in_[m] = g0[m] + (phi_g1 - g1[m]) / T;
      feedthrough_ += chain_output_[m] * g1[m] / T;
    }
    // Unit steady state: (I - Phi) xi = beta, forward substitution.
    chain_ss_.assign(k, 0.0);
    for (int m = 0; m < k; ++m) {
      double rhs = chain_in_[m];
      for (int j = 1; j <= m; ++j) rhs += chain_phi_[j] * chain_ss_[m - j];
      chain_ss_[m] = rhs / (1.0 - chain_phi_[0]);
    }
    chain_x_.assign(k, 0.0);
  }

  for (const auto& j : c.jordan) build_jordan(j.pole, j.output, j.pair);
}

void QFilter::build_jordan(std::complex<double> pole, const std::vector<std::complex<double>>& output,
                           bool pair) {
  // Chain A = p I + N (N: ones on the subdiagonal), B = e_1, x = p T, with the input
  // linear between samples (as for the simple modes, build()):
  //   Phi = e^{AT}: lower-triangular Toeplitz, phi_j = e^x T^j / j!;
  //   G0_k = int_0^T e^{p s} s^{k-1}/(k-1)! ds = T^k sum_i x^i / (i! (k-1)! (i+k));
  //   G1_k = int_0^T e^{p s} s^{k-1}/(k-1)! (T - s) ds
  //        = T^(k+1) sum_i x^i / (i! (k-1)! (i+k) (i+k+1));
  //   beta = G0 + (Phi - I) G1 / T, feedthrough += w Re(C G1) / T.
  // validate_sampling keeps |x| < pi/2, where these series converge fast with terms
  // below e^{|x|} < 5 (no cancellation to speak of).
  const double T = dt_;
  const std::size_t m = output.size();
  const cd x = pole * T;
  const double weight = pair ? 2.0 : 1.0;
  const std::size_t start = jordan_phi_.size();
  const cd ex = std::exp(x);
  std::vector<cd> g0(m), g1(m);
  double factorial_km1 = 1.0;  // (k-1)!
  double t_power = T;          // T^k
  for (std::size_t k = 1; k <= m; ++k) {
    if (k > 1) {
      factorial_km1 *= static_cast<double>(k - 1);
      t_power *= T;
    }
    cd sum0 = 0.0, sum1 = 0.0;
    cd term = 1.0;  // x^i / i!
    for (int i = 0; i < 60; ++i) {
      const double ik = static_cast<double>(i) + static_cast<double>(k);
      const cd add0 = term / (factorial_km1 * ik);
      sum0 += add0;
      sum1 += add0 / (ik + 1.0);
      if (i > 4 && std::abs(add0) <= 1e-18 * std::abs(sum0)) break;
      term *= x / static_cast<double>(i + 1);
    }
    g0[k - 1] = t_power * sum0;
    g1[k - 1] = t_power * T * sum1;
  }
  double t_j = 1.0;
  for (std::size_t j = 0; j < m; ++j) {
    if (j > 0) t_j *= T / static_cast<double>(j);
    jordan_phi_.push_back(ex * t_j);
  }
  const cd* phi = jordan_phi_.data() + start;
  cd feed = 0.0;
  for (std::size_t k = 0; k < m; ++k) {
    cd phi_g1 = 0.0;
    for (std::size_t j = 0; j <= k; ++j) phi_g1 += phi[j] * g1[k - j];
    jordan_in_.push_back(g0[k] + (phi_g1 - g1[k]) / T);
    feed += output[k] * g1[k] / T;
  }
  feedthrough_ += weight * feed.real();
  // Unit steady state: (I - Phi) xi = beta, forward substitution.
  for (std::size_t k = 0; k < m; ++k) {
    cd rhs = jordan_in_[start + k];
    for (std::size_t j = 1; j <= k; ++j) rhs += phi[j] * jordan_ss_[start + k - j];
    jordan_ss_.push_back(rhs / (1.0 - phi[0]));
  }
  jordan_output_.insert(jordan_output_.end(), output.begin(), output.end());
  jordan_x_.resize(jordan_phi_.size(), 0.0);
  jordan_pole_.push_back(pole);
  jordan_weight_.push_back(weight);
  jordan_start_.push_back(jordan_phi_.size());
}

// ---------------------------------------------------------------- stepping

double QFilter::update(double u) {
  last_input_ = u;
  double y = feedthrough_ * u;
  const std::size_t nr = n_real_;
  double* xr = real_x_.data();
  const double* lam = real_lam_.data();
  const double* in = real_in_.data();
  for (std::size_t i = 0; i < nr; ++i) {
    y += xr[i];
    xr[i] = lam[i] * xr[i] + in[i] * u;
  }
  const std::size_t np = pair_x_re_.size();
  double* pre = pair_x_re_.data();
  double* pim = pair_x_im_.data();
  const double* lre = pair_lam_re_.data();
  const double* lim = pair_lam_im_.data();
  const double* ire = pair_in_re_.data();
  const double* iim = pair_in_im_.data();
  for (std::size_t k = 0; k < np; ++k) {
    const double a = pre[k];
    const double b = pim[k];
    y += a;
    pre[k] = lre[k] * a - lim[k] * b + ire[k] * u;
    pim[k] = lim[k] * a + lre[k] * b + iim[k] * u;
  }
  if (chain_order_ > 0) {
    const int k = chain_order_;
    double* xi = chain_x_.data();
    const double* phi = chain_phi_.data();
    const double* c = chain_output_.data();
    const double* beta = chain_in_.data();
    for (int m = 0; m < k; ++m) y += c[m] * xi[m];
    // xi_m <- sum_{j<=m} phi_j xi_{m-j} + beta_m u, from the bottom so that the
    // entries read are still the old ones.
    for (int m = k - 1; m >= 0; --m) {
      double acc = beta[m] * u;
      for (int j = 0; j <= m; ++j) acc += phi[j] * xi[m - j];
      xi[m] = acc;
    }
  }
  for (std::size_t b = 0; b + 1 < jordan_start_.size(); ++b) {
    const std::size_t begin = jordan_start_[b];
    const std::size_t k = jordan_start_[b + 1] - begin;
    cd* xi = jordan_x_.data() + begin;
    const cd* phi = jordan_phi_.data() + begin;
    const cd* c = jordan_output_.data() + begin;
    const cd* beta = jordan_in_.data() + begin;
    cd out = 0.0;
    for (std::size_t m = 0; m < k; ++m) out += c[m] * xi[m];
    y += jordan_weight_[b] * out.real();
    for (std::size_t m = k; m-- > 0;) {
      cd acc = beta[m] * u;
      for (std::size_t j = 0; j <= m; ++j) acc += phi[j] * xi[m - j];
      xi[m] = acc;
    }
  }
  return y;
}

Eigen::VectorXd QFilter::filter(const Eigen::Ref<const Eigen::VectorXd>& u) {
  Eigen::VectorXd y(u.size());
  for (Eigen::Index i = 0; i < u.size(); ++i) y(i) = update(u(i));
  return y;
}

void QFilter::reset(double u0) {
  last_input_ = u0;
  for (std::size_t i = 0; i < n_real_; ++i) real_x_[i] = real_ss_[i] * u0;
  for (std::size_t k = 0; k < pair_x_re_.size(); ++k) {
    pair_x_re_[k] = pair_ss_re_[k] * u0;
    pair_x_im_[k] = pair_ss_im_[k] * u0;
  }
  for (std::size_t m = 0; m < chain_x_.size(); ++m) chain_x_[m] = chain_ss_[m] * u0;
  for (std::size_t m = 0; m < jordan_x_.size(); ++m) jordan_x_[m] = jordan_ss_[m] * u0;
}

void QFilter::retune(double fundamental) {
  if (!is_bank(params_.kind)) {
    throw std::invalid_argument("QFilter.retune needs kind 'thesis' or 'notch' (kind is '" +
                                std::string(to_string(params_.kind)) +
                                "'): only those are designed from QFilterParams.fundamental");
  }
  // Validated like the params, before anything changes. The copy allocates nothing:
  // the coefficient vectors are empty for these kinds (validate()).
  QFilterParams candidate = params_;
  candidate.fundamental = fundamental;
  candidate.validate_sampling(dt_);

  // Each mode's deviation from its steady state for the held input u (header, "State
  // mapping across a retune"); a real mode's deviation is its contribution to the output.
  const double u = last_input_;
  for (std::size_t m = 0; m < n_real_; ++m) {
    mode_value_[m] = real_x_[m] - real_ss_[m] * u;
    mode_residue_[m] = 0.0;
  }
  const std::size_t n_terms = term_mode_.size();
  for (std::size_t j = 0; j < n_terms; ++j) {
    if (term_mode_[j] >= 0) mode_residue_[term_mode_[j]] += term_residue_[j];
  }
  for (std::size_t j = 0; j < n_terms; ++j) {
    const int m = term_mode_[j];
    term_value_[j] = m >= 0 ? mode_value_[m] * (term_residue_[j] / mode_residue_[m]) : 0.0;
  }
  const std::size_t np = pair_pole_.size();
  for (std::size_t k = 0; k < np; ++k) {
    // A pair's deviation e (complex state, output Re e) and that output's derivative.
    const cd e(pair_x_re_[k] - pair_ss_re_[k] * u, pair_x_im_[k] - pair_ss_im_[k] * u);
    pair_value_[k] = e.real();
    pair_slope_[k] = (pair_pole_[k] * e).real();
  }

  params_.fundamental = fundamental;
  realise_bank();
  discretise_modes();
  compute_steady_states();

  for (std::size_t m = 0; m < mode_value_.size(); ++m) mode_value_[m] = 0.0;
  for (std::size_t j = 0; j < n_terms; ++j) {
    int m = term_mode_[j];
    if (m < 0) {
      // The term cancelled at the new fundamental: its deviation goes to the mode with
      // the nearest pole (there is at least one mode: Q(0) = 1).
      if (term_value_[j] == 0.0) continue;
      m = 0;
      for (std::size_t i = 1; i < n_real_; ++i) {
        if (std::abs(real_pole_[i] - term_pole_[j]) < std::abs(real_pole_[m] - term_pole_[j])) {
          m = static_cast<int>(i);
        }
      }
    }
    mode_value_[m] += term_value_[j];
  }
  for (std::size_t m = 0; m < real_x_.size(); ++m) {
    real_x_[m] = m < n_real_ ? real_ss_[m] * u + mode_value_[m] : 0.0;
  }
  for (std::size_t k = 0; k < np; ++k) {
    // Re e' = Re e and Re(p' e') = Re(p e): Im e' = (Re p' Re e - Re(p e)) / Im p'.
    const cd p = pair_pole_[k];
    const double re = pair_value_[k];
    const double im = (p.real() * re - pair_slope_[k]) / p.imag();
    pair_x_re_[k] = pair_ss_re_[k] * u + re;
    pair_x_im_[k] = pair_ss_im_[k] * u + im;
  }
}

// ---------------------------------------------------------------- responses

std::complex<double> QFilter::response(double omega) const {
  const cd q = q_filter_response(params_, omega);
  return derivative_ ? cd(0.0, omega) * q : q;
}

std::complex<double> QFilter::realised_response(double omega) const {
  const cd s(0.0, omega);
  cd y = direct_;
  for (std::size_t i = 0; i < n_real_; ++i) y += real_residue_[i] / (s - real_pole_[i]);
  for (std::size_t k = 0; k < pair_pole_.size(); ++k) {
    const cd p = pair_pole_[k];
    const cd r = pair_residue_[k];
    y += r / (s - p) + std::conj(r) / (s - std::conj(p));
  }
  if (chain_order_ > 0) {
    const cd gs = chain_rate_ / (s + chain_rate_);
    cd power = 1.0;
    for (int m = 0; m < chain_order_; ++m) {
      power *= gs;
      y += chain_output_[m] * power;
    }
  }
  for (std::size_t b = 0; b + 1 < jordan_start_.size(); ++b) {
    // sum_k c_k / (s - p)^k (+ the conjugate pair's), x_k = u / (s - p)^k
    const auto term = [&](cd pole, bool conjugate) {
      const cd inv = 1.0 / (s - pole);
      cd power = inv, sum = 0.0;
      for (std::size_t k = jordan_start_[b]; k < jordan_start_[b + 1]; ++k) {
        sum += (conjugate ? std::conj(jordan_output_[k]) : jordan_output_[k]) * power;
        power *= inv;
      }
      return sum;
    };
    y += term(jordan_pole_[b], false);
    if (jordan_weight_[b] == 2.0) y += term(std::conj(jordan_pole_[b]), true);
  }
  return y;
}

std::complex<double> QFilter::discrete_response(double omega) const {
  const cd z = std::polar(1.0, omega * dt_);
  cd y = feedthrough_;
  for (std::size_t i = 0; i < n_real_; ++i) y += real_in_[i] / (z - real_lam_[i]);
  for (std::size_t k = 0; k < pair_lam_re_.size(); ++k) {
    // state transfer (in/2)/(z - lam) + conj(in/2)/(z - conj(lam)), see build().
    const cd lam(pair_lam_re_[k], pair_lam_im_[k]);
    const cd half_in = 0.5 * cd(pair_in_re_[k], pair_in_im_[k]);
    y += half_in / (z - lam) + std::conj(half_in) / (z - std::conj(lam));
  }
  if (chain_order_ > 0) {
    // C (z I - Phi)^-1 beta by forward substitution (z - phi_0) w_m - sum_{j>=1} phi_j w_{m-j} = beta_m.
    const int k = chain_order_;
    std::vector<cd> w(k);
    for (int m = 0; m < k; ++m) {
      cd rhs = chain_in_[m];
      for (int j = 1; j <= m; ++j) rhs += chain_phi_[j] * w[m - j];
      w[m] = rhs / (z - chain_phi_[0]);
      y += chain_output_[m] * w[m];
    }
  }
  for (std::size_t b = 0; b + 1 < jordan_start_.size(); ++b) {
    // The real output w Re(C xi) of a complex state driven by a real input has the
    // transfer (w/2) [H(z) + conj(H(conj z))], H = C (zI - Phi)^-1 beta.
    const std::size_t begin = jordan_start_[b];
    const std::size_t k = jordan_start_[b + 1] - begin;
    const auto h = [&](cd zz) {
      std::vector<cd> w(k);
      cd out = 0.0;
      for (std::size_t m = 0; m < k; ++m) {
        cd rhs = jordan_in_[begin + m];
        for (std::size_t j = 1; j <= m; ++j) rhs += jordan_phi_[begin + j] * w[m - j];
        w[m] = rhs / (zz - jordan_phi_[begin]);
        out += jordan_output_[begin + m] * w[m];
      }
      return out;
    };
    y += 0.5 * jordan_weight_[b] * (h(z) + std::conj(h(std::conj(z))));
  }
  return y;
}

namespace {
template <typename F>
Eigen::VectorXcd map_omega(const Eigen::Ref<const Eigen::VectorXd>& omega, F f) {
  Eigen::VectorXcd out(omega.size());
  for (Eigen::Index i = 0; i < omega.size(); ++i) out(i) = f(omega(i));
  return out;
}
}  // namespace

Eigen::VectorXcd QFilter::response(const Eigen::Ref<const Eigen::VectorXd>& omega) const {
  return map_omega(omega, [this](double w) { return response(w); });
}
Eigen::VectorXcd QFilter::discrete_response(const Eigen::Ref<const Eigen::VectorXd>& omega) const {
  return map_omega(omega, [this](double w) { return discrete_response(w); });
}
Eigen::VectorXcd QFilter::realised_response(const Eigen::Ref<const Eigen::VectorXd>& omega) const {
  return map_omega(omega, [this](double w) { return realised_response(w); });
}

std::complex<double> QFilter::band_response(int band, double omega) const {
  if (params_.kind != QFilterKind::thesis) {
    throw std::invalid_argument("QFilter.band_response needs kind thesis (kind is " +
                                std::string(to_string(params_.kind)) + ")");
  }
  if (band < 0 || band > params_.n_bandpass) {
    throw_invalid_field("QFilter.band_response", "band", band,
                        "be within [0, n_bandpass] (" + std::to_string(params_.n_bandpass) + ")");
  }
  const cd s(0.0, omega);
  if (band == 0) return params_.cutoff / (s + params_.cutoff);
  const double a = upper_corner(params_, band);
  const double b = lower_corner(params_, band);
  return a / (s + a) - b / (s + b);
}

// ---------------------------------------------------------------- poles

int QFilter::order() const {
  int jordan = 0;
  for (std::size_t b = 0; b + 1 < jordan_start_.size(); ++b) {
    jordan += static_cast<int>(jordan_weight_[b]) * static_cast<int>(jordan_start_[b + 1] - jordan_start_[b]);
  }
  return static_cast<int>(n_real_ + 2 * pair_pole_.size()) + chain_order_ + jordan;
}

Eigen::VectorXcd QFilter::poles() const {
  Eigen::VectorXcd out(order());
  Eigen::Index n = 0;
  for (std::size_t i = 0; i < n_real_; ++i) out(n++) = real_pole_[i];
  for (const cd& p : pair_pole_) {
    out(n++) = p;
    out(n++) = std::conj(p);
  }
  for (int m = 0; m < chain_order_; ++m) out(n++) = -chain_rate_;
  for (std::size_t b = 0; b + 1 < jordan_start_.size(); ++b) {
    for (std::size_t k = jordan_start_[b]; k < jordan_start_[b + 1]; ++k) {
      out(n++) = jordan_pole_[b];
      if (jordan_weight_[b] == 2.0) out(n++) = std::conj(jordan_pole_[b]);
    }
  }
  return out;
}

Eigen::VectorXcd QFilter::discrete_poles() const {
  Eigen::VectorXcd out(order());
  Eigen::Index n = 0;
  for (std::size_t i = 0; i < n_real_; ++i) out(n++) = real_lam_[i];
  for (std::size_t k = 0; k < pair_lam_re_.size(); ++k) {
    const cd l(pair_lam_re_[k], pair_lam_im_[k]);
    out(n++) = l;
    out(n++) = std::conj(l);
  }
  for (int m = 0; m < chain_order_; ++m) out(n++) = chain_phi_[0];
  for (std::size_t b = 0; b + 1 < jordan_start_.size(); ++b) {
    for (std::size_t k = jordan_start_[b]; k < jordan_start_[b + 1]; ++k) {
      out(n++) = jordan_phi_[jordan_start_[b]];
      if (jordan_weight_[b] == 2.0) out(n++) = std::conj(jordan_phi_[jordan_start_[b]]);
    }
  }
  return out;
}

}  // namespace quadrobust
