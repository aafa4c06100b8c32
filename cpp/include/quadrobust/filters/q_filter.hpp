#pragma once
// Q filters of the disturbance observer (thesis ch. 4, eq 4.5-4.6) and two
// alternatives, realised in parallel (partial-fraction / modal) form and
// discretised once for the control period dt.
//
// Kinds (s = j omega; g = cutoff, w0 = fundamental, N = n_bandpass,
// sigma = bandwidth / 2, k = order):
//
//   thesis    Q = g/(s+g) + sum_{i=1..N} [ a_i/(s+a_i) - b_i/(s+b_i) ],
//             a_i = i w0 + sigma,  b_i = i w0 - sigma   (eq 4.5 and 4.6)
//     Eq 4.6 as printed, sum_i g_{i+1}/(s+g_{i+1}) - g_i/(s+g_i), telescopes to the
//     single band-pass g_{N+1}/(s+g_{N+1}) - g_1/(s+g_1). The text (band-passes
//     centred at the harmonics of the disturbance, Fig 4.2-4.3) and Table 8.5's
//     "2 sigma" bandwidth mean a bank: band i is the difference of two first-order
//     low-passes with corners i w0 + sigma and i w0 - sigma. That is what we build.
//     Every band is zero at DC, so Q(0) = 1 for any N.
//     A band whose lower corner i w0 - sigma is not > 0 is rejected, unless
//     lower_corner_floor > 0: then every lower corner is max(i w0 - sigma, floor).
//     Table 8.5 (2 sigma = 30 rad/s) with eq 8.1's w0 = 15 rad/s puts band 1's lower
//     corner at exactly 0 (a pure integrator pole), so reproducing it needs a floor.
//     Coincident corners (e.g. 2 sigma = 30, w0 = 15: a_1 = b_3 = 30) cancel exactly
//     in the sum; the realisation merges equal poles (summing residues) and drops
//     modes whose residues cancel, so order() can be below 2N + 1.
//     Note: a difference of two first-order low-passes is a broad, low-gain band.
//     With g = 10 rad/s, w0 = 15 rad/s, N = 5 (design_summary()): 2 sigma = 20 leaves
//     |1 - Q| = 0.40, 0.47, 0.56 at harmonics 1..3 (classical DOB: 0.83, 0.95, 0.98)
//     and peaks at |Q| = 1.38; 2 sigma = 30 with a 1 rad/s floor leaves 0.78, 0.84,
//     0.88, peaks at |Q| = 1.87 and has |1 - Q| = 0.66 at 1 rad/s (the floored band
//     reaches down to the floor). This Q rejects periodic disturbances only partly.
//
//   notch     1 - Q = [s/(s+g)] prod_{i=1..N} (s^2 + w_i^2)/(s^2 + 2 zeta_i w_i s + w_i^2),
//             w_i = i w0, zeta_i = sigma / w_i   (our addition, not in the thesis)
//     The sensitivity 1 - Q is exactly zero at every harmonic (infinite rejection of
//     a periodic disturbance with known fundamental), Q(0) = 1, Q strictly proper;
//     every notch has the same -3 dB width 2 sigma = bandwidth. Requires
//     sigma < w0 so every pole pair is complex (underdamped).
//
//   binomial  1 - Q = (s/(s+g))^k   (k = 1: the classical DOB Q = g/(s+g)).
//     n_bandpass, bandwidth and lower_corner_floor are ignored.
//
//   transfer_function  Q = N(s)/D(s), the user's own design: `numerator` and
//     `denominator` hold real coefficients in descending powers of s (python-control's
//     and MATLAB's order). Rules (validate()): finite coefficients, D's leading one
//     non-zero (N's leading zeros are dropped), degree of D in [1, 20], Q strictly
//     proper (the velocity DOB realises s Q, which must stay proper, and a feedthrough of
//     Q would close an algebraic loop through the observer), every pole in the open left
//     half-plane, Q(0) = N(0)/D(0) = 1 within 1e-9 (rejected otherwise, never rescaled:
//     a DOB whose Q(0) != 1 leaves a constant disturbance partly unrejected). With dt
//     (validate_sampling): every pole below half the Nyquist frequency, |p| < pi/(2 dt),
//     and resolvable, |Re p| dt >= kMinPoleDt. cutoff, fundamental, n_bandpass,
//     bandwidth, order and lower_corner_floor are ignored (still checked against their
//     own domains); numerator and denominator must be empty for every other kind.
//     Realisation (transfer_function.hpp): partial fractions; simple poles become the
//     same real and pair modes as the other kinds, a repeated pole of multiplicity m a
//     Jordan chain x_1' = p x_1 + u, x_k' = p x_k + x_{k-1} (complex for a pair, whose
//     output is twice the real part), discretised with the same first-order hold.
//
// Bounds on the integers (QFilterParams::kMaxBinomialOrder, kMaxBands), measured
// with the accuracy criterion of the tests (|Q_d - Q| <= 1 % of max(1, |Q|) below a
// tenth of Nyquist, for s Q the same times omega):
//   order k <= 24. The chain output is Q = sum_m C(k,m) (-1)^(m+1) G^m: alternating
//     binomial coefficients that cancel to a function of size 1, so rounding leaves an
//     error of about eps sum_m C(k,m) = eps 2^k (doubling per order). Measured over
//     g dt = 1e-5 .. 3 (dt = 0.1, 1, 10 ms): Q first fails at k = 46-48 (at k = 60 its
//     error is 90x the analytic response; a k = 3e4 filter took minutes to build); s Q
//     (the velocity DOB's filter), whose low-frequency output is a small difference,
//     fails first, at k = 31-37 for g dt <= 0.01 (g = 10 rad/s at 1 kHz: 0.54 % at
//     k = 32, 7.7 % at 36); a unit step settles to 1 + 1.9e-9 at k = 24. At k = 24 the
//     rounding part is at most 1.7 % of the 1 % budget (g dt <= 0.01), 2^6 below the
//     earliest failure.
//   n_bandpass N <= 1000 (thesis and notch). Accuracy gives no bound here: each band is
//     two first-order modes (notch: one pole pair) with residues of size i w0, nothing
//     cancels, and with the bank below a tenth of Nyquist the realisation stays within
//     0.26 % (Q) and 0.22 % (s Q) at every N measured up to 10 000. validate_sampling()
//     keeps N w0 + sigma below Nyquist, but that bounds N only through w0. The bound is
//     the cost: building is O(N^2) (merging equal thesis corners, the notch residue
//     products), measured 0.05 s (thesis) and 0.09 s (notch) at N = 1000 and 4.5 s /
//     7.9 s at N = 10 000, and every update() costs O(N).
//
// Realisation. Q is strictly proper with simple poles except for the binomial's
// k-fold pole, so Q = sum of real modes r/(s-p) + complex-pair modes
// r/(s-p) + conj(r)/(s-conj(p)) + (binomial) one chain
// x_1' = -g x_1 + g u, x_m' = -g x_m + g x_{m-1}, y = sum_m c_m x_m.
// The derivative filter s Q(s) (velocity-based DOB) is proper: per mode
// s r/(s-p) = r + r p/(s-p); for the chain s C(sI-A)^-1 B = CB + CA(sI-A)^-1 B.
//
// Discretisation: first-order hold (triangle-hold / ramp-invariant equivalent),
// block by block. The discrete output y_k is exactly the sample at t_k of the
// continuous filter driven by the piecewise-linear interpolation of the input
// samples. A hold equivalent is linear in the transfer function, so discretising
// the parallel blocks one by one is exactly the hold equivalent of the whole Q
// (a cascade discretised section by section would not be). Why FOH rather than the
// pre-warped Tustin (bilinear) transform:
//   - it is exact for constant and ramp inputs: Q_d(1) = Q(0) = 1 and the derivative
//     filter returns the exact slope of a ramp. Tustin pre-warped per mode scales
//     each mode's low-frequency derivative gain by (|p|dt/2)/tan(|p|dt/2): the
//     attitude thesis design (w0 = 2 pi 15, N = 5) then under-reads a constant
//     acceleration by 0.7 %;
//   - its error does not depend on the design: near DC the discrete response is
//     Q(j omega) sinc^2(omega dt/2) plus aliases (negligible for a strictly proper
//     Q), i.e. a relative gain error of about (omega dt)^2/12 (0.8 % at a tenth of
//     Nyquist), with no pre-warp frequency to choose. Over the test presets (dt =
//     1 ms, omega below a tenth of Nyquist) the worst error is 0.68 % (Q) and 0.78 %
//     (s Q) against 0.85 % and 0.99 % for Tustin pre-warped at each mode's |p|
//     (same presets, evaluated with a prototype of the Tustin realisation).
// The price: the discrete notch is not exactly zero at the harmonics; |1 - Q_d| at
// harmonic omega_i is about (omega_i dt)^2/12 (2e-5 at 15 rad/s, 0.7e-3 at 15 Hz,
// 1.8e-2 at 75 Hz with dt = 1 ms; pre-warped Tustin gives 1e-4..1e-2 there).
// Q_d has a direct feedthrough (about dt/2 times the sum of the residues, as with
// Tustin): an observer that feeds its own output back within the same step must
// break that algebraic loop (e.g. use the previous sample).
//
// update() costs two multiply-adds per real mode and a complex multiply-add per
// pair (the chain adds k(k+1)/2 multiply-adds, a Jordan chain of m states m(m+1)/2
// complex ones); no allocation, no dense matrices.
//
// Retuning (retune(w0), thesis and notch kinds): the bands move to the harmonics i w0;
// N, bandwidth, cutoff and floor stay. The modes are designed and discretised again in
// place by the same code as the constructor, so the coefficients are those of a fresh
// QFilter at the new w0 (bit for bit). The arrays are sized at construction for the most
// modes any w0 can give (thesis: 2N + 1 real modes; it merges coincident corners, so its
// order can change with w0; notch: one real mode and N pairs, always), and retune
// allocates nothing. Cost (bench_retune, dt = 1 ms, on the 2 shared cores of the dev
// machine, +-20 % between runs): thesis N = 1 / 5 / 20 about 0.13 / 0.9-1.2 / 5.5 us,
// notch 0.2-0.4 / 2-3 / 11-12 us, against 7 / 11 / 40-90 ns for one update(). The time
// goes to the per-mode exponentials and series (real modes in real arithmetic, the
// series stopped once no term can change the result: both give the bits of the
// original code), the thesis merge (O(N^2)) and the notch residues (O(N^2) complex
// products, 2N complex divisions); goal < 1 us for N = 5 is met by the thesis kind
// only. A tracker that retunes every step should skip retunes that change w0 by less
// than it can resolve.
//
// State mapping across a retune. With the last input u (the input held until the next
// update), write each mode's state as its steady state for u plus a deviation,
// xi = xi_ss u + e. retune puts the new design's steady state for u in place of the old
// one and carries the deviations over:
//   - thesis: the realised real modes are sums of logical terms (cutoff, band i's upper
//     and lower corner; coincident ones merged). A real mode's deviation (its part of
//     the output) is split over its terms in proportion to their residues, each term
//     keeps its share, each new mode gets the sum of its terms'. A term whose new mode
//     cancels (residues summing to zero at the new w0) hands its share to the realised
//     mode with the nearest pole, so nothing is dropped. A real mode has one state, so
//     only its part of the output (not that part's derivative) can be kept.
//   - notch: the real mode keeps its deviation; each pole pair (one complex state e,
//     output Re e) keeps Re e and its derivative Re(p e), which fixes both parts of the
//     new complex state (Im p > 0).
// Why this split: the steady state of each mode, -r u / p, moves with w0 (notch: every
// residue does), so keeping the modes' states, or their whole outputs, would set off a
// transient even when nothing but w0 changed (measured: a notch N = 20 held at a constant
// input and retuned from 5.5 to 7 rad/s moved its output by 45 % of the input within 5
// steps when each mode kept its output); with the split a retune in steady state changes
// nothing (tested), and the deviations (the filter's response to what the input did
// recently) carry on.
// Result: Q_d(1) = 1 (s Q: 0) before and after, so with the next input u_n the retuned
// output differs from the output the filter would have given without the retune by
// (F' - F)(u_n - u_{n-1}) (F, F' the feedthrough before and after; rounding aside):
// zero for a held input; for Q, whose F is about dt/2 times the residue sum, far below
// the input's step |u_n - u_{n-1}|; for s Q, in [input]/s, below |u_n - u_{n-1}| / dt
// (that step's slope over one sample). Tested (filters gtests, test_filters.py) and
// measured (bench_retune).
//
// Design cache. A simulation builds the same filters again for every run (issue 16:
// 72 % of a 1-step hover run went to designing them), and designing (partial
// fractions, exponentials, O(N^2) merging) costs more than copying the result: the
// hover preset's 11 filters take 8.6 us to design (19.7 us before the real-mode
// discretisation above) and 6.1 us to copy from the cache (dev machine, median of
// 2001; mostly the copy's 14 allocations per filter). The constructor therefore keeps a
// process-wide cache of designed prototypes keyed by every field of QFilterParams
// (bit patterns of the doubles, the transfer-function coefficients included), dt and
// derivative; a hit copies the prototype (same bits: the design is deterministic, so a
// cached filter is identical to one designed again). The prototype is immutable and
// shared (a retune or update of a copy never touches it). Thread-safe: a mutex guards
// the table, a miss designs outside the lock (two threads may both design one key; the
// results are identical, the first is kept). Bounded: at most kMaxEntries prototypes and
// kMaxStates states in total (a design with more states than that is not cached),
// least recently used evicted first. A prototype holds at most ~14 doubles per state
// (coefficients, state, steady state, retune's terms and scratch) plus ~1.5 KB (vector
// headers, key, table nodes), so the cache stays below ~8 MB (256 x 16 = 65 536 states).
// QFilterDesignCache::set_enabled(false) bypasses it (every filter designed afresh,
// nothing stored; what is stored stays), clear() empties it and zeroes its counters.

#include <Eigen/Core>
#include <complex>
#include <cstddef>
#include <string_view>
#include <vector>

namespace quadrobust {

/// Which Q filter (see the file comment for the formulas).
enum class QFilterKind { thesis, notch, binomial, transfer_function };

/// "thesis", "notch", "binomial" or "transfer_function".
std::string_view to_string(QFilterKind kind);
/// Inverse of to_string; throws std::invalid_argument naming QFilterParams.kind.
QFilterKind q_filter_kind_from_string(std::string_view name);

/// Design of a Q filter. Defaults: the classical DOB g/(s+g) with g = 10 rad/s
/// (our choice; the thesis gives no cut-off), w0 = 15 rad/s (eq 8.1) and
/// 2 sigma = 20 rad/s (Table 8.5) ready for n_bandpass > 0.
struct QFilterParams {
  /// Largest binomial order whose realisation keeps the accuracy of the tests (file comment).
  static constexpr int kMaxBinomialOrder = 24;
  /// Largest n_bandpass (file comment: a cost bound; accuracy holds beyond it).
  static constexpr int kMaxBands = 1000;

  QFilterKind kind = QFilterKind::thesis;  ///< thesis | notch | binomial | transfer_function
  double cutoff = 10.0;        ///< g [rad/s] > 0: low-pass cut-off (binomial corner)
  double fundamental = 15.0;   ///< w0 [rad/s] > 0: fundamental of the periodic disturbance
  int n_bandpass = 0;          ///< N in [0, kMaxBands]: band-passes / notches at i w0, i = 1..N (0 = classical DOB)
  double bandwidth = 20.0;     ///< 2 sigma [rad/s] > 0: width of each band / notch (used when N > 0)
  int order = 1;               ///< k in [1, kMaxBinomialOrder]: binomial order (binomial only)
  double lower_corner_floor = 0.0;  ///< [rad/s] >= 0: thesis only; 0 = reject bands with i w0 - sigma <= 0
  /// transfer_function only: N(s) and D(s), real coefficients, descending powers of s
  /// (file comment for the rules); empty for the other kinds.
  std::vector<double> numerator;
  std::vector<double> denominator;

  /// sigma = bandwidth / 2 [rad/s].
  double sigma() const { return 0.5 * bandwidth; }

  /// Throws std::invalid_argument naming the first field out of range or the
  /// first violated rule of the kind (thesis: lower corners > 0 or a floor, floor
  /// below band 1's upper corner; notch: sigma < w0). Fields a kind ignores are
  /// still checked against their own domain.
  void validate() const;
  /// validate() plus the sampling rules for period dt [s] > 0: cutoff below the
  /// Nyquist frequency pi/dt and, for thesis/notch with N > 0, N w0 + sigma below it;
  /// and every mode fast enough to be resolved: cutoff dt, each thesis lower corner
  /// times dt and (notch) sigma dt at least kMinPoleDt. A slower mode's e^{p dt} lies
  /// within 1e-10 of 1 (or rounds to exactly 1): its discrete gain 1 / (1 - e^{p dt}) then
  /// carries a rounding error above 1e-6 relative (or is 1/0: a cutoff of 1e-300 flew NaN).
  /// At dt = 1 ms that is a corner of 1e-7 rad/s, a time constant of 116 days.
  void validate_sampling(double dt) const;
  static constexpr double kMinPoleDt = 1e-10;
};

/// Analytic Q(j omega) from the defining formula of params.kind (omega [rad/s]).
std::complex<double> q_filter_response(const QFilterParams& params, double omega);
/// 1 - Q(j omega), analytic (for notch/binomial evaluated from the product form,
/// so it is exactly 0 at a notch).
std::complex<double> q_filter_sensitivity(const QFilterParams& params, double omega);

/// Q (or s Q) as a discrete filter for the control period dt.
class QFilter {
 public:
  /// Validates params (validate_sampling(dt)) and discretises once. With
  /// derivative = true the filter realises s Q(s) (output in [input unit]/s).
  QFilter(const QFilterParams& params, double dt, bool derivative = false);

  /// One sample: returns the output for input u and advances the state.
  /// Allocation-free.
  double update(double u);
  /// Thesis and notch kinds: moves the bands / notches to the harmonics i * fundamental
  /// (same N, bandwidth, cutoff and floor) and discretises again in place, keeping the
  /// output continuous (state mapping: file comment). Validated like the params
  /// (validate_sampling at this filter's dt); throws std::invalid_argument, leaving the
  /// filter unchanged, on an invalid fundamental or another kind. Allocation-free.
  void retune(double fundamental);
  /// update() over a whole signal (continuing from the current state).
  Eigen::VectorXd filter(const Eigen::Ref<const Eigen::VectorXd>& u);
  /// Steady state for the constant input u0: the next output is Q(0) u0 = u0
  /// (0 for the derivative filter).
  void reset(double u0 = 0.0);

  /// Analytic continuous response (defining formula, times j omega if derivative).
  std::complex<double> response(double omega) const;
  Eigen::VectorXcd response(const Eigen::Ref<const Eigen::VectorXd>& omega) const;
  /// Response of the discrete filter at z = exp(j omega dt).
  std::complex<double> discrete_response(double omega) const;
  Eigen::VectorXcd discrete_response(const Eigen::Ref<const Eigen::VectorXd>& omega) const;
  /// Continuous response of the modal realisation (what is discretised); equals
  /// response() to rounding. For checking the partial fractions.
  std::complex<double> realised_response(double omega) const;
  Eigen::VectorXcd realised_response(const Eigen::Ref<const Eigen::VectorXd>& omega) const;
  /// Thesis kind only: term `band` of eq 4.5 at j omega, analytic (band 0 = the
  /// low-pass g/(s+g), band i = 1..N the band-pass i), not multiplied by j omega.
  std::complex<double> band_response(int band, double omega) const;

  /// Continuous poles of the realisation [rad/s] (order() entries).
  Eigen::VectorXcd poles() const;
  /// Discrete poles exp(p dt) (order() entries).
  Eigen::VectorXcd discrete_poles() const;

  const QFilterParams& params() const { return params_; }
  double dt() const { return dt_; }  ///< [s]
  /// Number of states.
  int order() const;
  bool is_derivative() const { return derivative_; }

 private:
  struct Continuous;
  void design();
  void size_bank();
  void realise_bank();
  void realise_thesis();
  void realise_notch();
  void set_modes(Continuous& c);
  void discretise_modes();
  void compute_steady_states();
  void build(const Continuous& c);
  void build_jordan(std::complex<double> pole, const std::vector<std::complex<double>>& output, bool pair);

  QFilterParams params_;
  double dt_;
  bool derivative_;

  // Continuous realisation: sum of r/(s-p) (real), pairs r/(s-p) + c.c. (p in the
  // upper half plane), chain, and direct feedthrough (derivative only).
  // The real-mode arrays are sized for the most modes a retune can give; the first
  // n_real_ are in use.
  std::size_t n_real_ = 0;
  std::vector<double> real_pole_, real_residue_;
  std::vector<std::complex<double>> pair_pole_, pair_residue_;
  int chain_order_ = 0;
  double chain_rate_ = 0.0;            // g of the chain (pole -g)
  std::vector<double> chain_output_;   // c_m on x_m = (g/(s+g))^m u
  double direct_ = 0.0;

  // Discrete realisation (structure of arrays, sized once).
  // Real mode i: x_i <- lam_i x_i + in_i u, contributes x_i.
  // Pair k: x_k <- lam_k x_k + in_k u (complex), contributes Re(x_k).
  // Chain: xi <- Phi xi + beta u with Phi lower-triangular Toeplitz (phi_0..phi_{k-1}),
  // contributes sum_m c_m xi_m.
  double feedthrough_ = 0.0;
  std::vector<double> real_lam_, real_in_, real_x_, real_ss_;
  std::vector<double> pair_lam_re_, pair_lam_im_, pair_in_re_, pair_in_im_;
  std::vector<double> pair_x_re_, pair_x_im_, pair_ss_re_, pair_ss_im_;
  // Retune's state mapping (file comment): the last input; the bank's logical terms
  // (thesis: 0 = cutoff, 2i-1 / 2i = band i's upper / lower corner; notch: 0 = the real
  // mode) with their pole, residue of Q and realised mode (-1: cancelled); scratch.
  double last_input_ = 0.0;
  std::vector<double> term_pole_, term_residue_, term_value_;
  std::vector<int> term_mode_;
  std::vector<double> mode_value_, mode_residue_, pair_value_, pair_slope_;
  std::vector<int> mode_map_;
  std::vector<double> chain_phi_, chain_in_, chain_x_, chain_ss_;
  // Jordan chains (repeated poles of the transfer_function kind), block b's states at
  // [jordan_start_[b], jordan_start_[b + 1]): continuous pole and output coefficients,
  // discrete Toeplitz phi_j, input beta, state and unit steady state; the output is
  // jordan_weight_[b] (1 real pole, 2 pair) times the real part of sum c_m xi_m.
  std::vector<std::size_t> jordan_start_{0};
  std::vector<std::complex<double>> jordan_pole_;
  std::vector<double> jordan_weight_;
  std::vector<std::complex<double>> jordan_output_, jordan_phi_, jordan_in_,
      jordan_x_, jordan_ss_;
};

/// Hits, misses and contents of the design cache (q_filter.hpp, "Design cache").
struct QFilterCacheStats {
  std::size_t hits = 0;
  std::size_t misses = 0;   ///< constructions that designed (cache enabled)
  std::size_t entries = 0;  ///< prototypes held
  std::size_t states = 0;   ///< sum of their order()
};

/// The process-wide cache of designed QFilters (file comment). All functions thread-safe.
class QFilterDesignCache {
 public:
  static constexpr std::size_t kMaxEntries = 256;
  static constexpr std::size_t kMaxStates = 1u << 16;
  /// On by default. Off: every QFilter is designed afresh and nothing is stored.
  static void set_enabled(bool enabled);
  static bool enabled();
  /// Drops every prototype and zeroes the counters.
  static void clear();
  static QFilterCacheStats stats();
};

}  // namespace quadrobust
