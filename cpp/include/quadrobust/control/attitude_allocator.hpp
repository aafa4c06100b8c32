#pragma once
// Desired attitude and thrust from the position loop's virtual control by
// constrained optimisation: thesis chapter 5 (eq 5.1-5.7), "attitude allocation".
//
// Decision z = [phi, theta, psi, U1] (eq 5.5) [rad, rad, rad, N]. The position loop
// gives a virtual control mu (world frame, Z up, m/s^2, gravity NOT included), and
// the nominal translational model (eq 3.27) realises
//
//   B(z) = R(phi, theta, psi) e_z U1 / m_n - g e_z                              (5.4)
//        = [ (c_psi s_theta c_phi + s_psi s_phi) U1 / m_n,
//            (s_psi s_theta c_phi - c_psi s_phi) U1 / m_n,
//            c_theta c_phi U1 / m_n - g ].
// Eq 5.4 as printed agrees with the third column of the corrected rotation of
// model/rotations.hpp (EulerTrig::body_z(); eq 3.6's misprints are in the other
// columns), so B uses body_z() unchanged.
//
// Cost (eq 5.1-5.2 plus a yaw term, see below):
//   J(z) = 1/2 ||mu - B(z)||^2 + w (psi - psi_ref)^2.
// Constraints: z_min <= z <= z_max (5.6) and |z - z_prev| <= C (5.7), C = rate_limit dt.
// Both are boxes, so the feasible set of one call is the single box
//   [lo, hi] = [max(z_min, z_prev - C), min(z_max, z_prev + C)],
// never empty because z_prev itself lies in [z_min, z_max] (reset() checks it and
// every solution stays in the box). Both optimisers use only this box.
//
// Deviation: the yaw term. The thesis's cost has no yaw term. Without one the
// minimiser is not unique: B depends on psi only through the thrust direction, and
// for any psi the closed form of eq 6.12-6.14 finds phi, theta that give the same
// ||mu - B|| (zero when mu is reachable). Along a command sequence the optimiser then
// moves psi by whatever its steps happen to produce (the minimum-norm correction of
// each call turns yaw with a rotating command), and when the tilt box is active it can
// turn yaw on purpose, because a box on phi and theta allows more total tilt along its
// diagonal: yaw drifts. Measured (test AttitudeAllocator.YawDriftsWithoutTheYawTerm):
// a 3 m/s^2 horizontal command rotating at 0.5 rad/s, followed to 1e-9 m/s^2 either
// way, drags yaw to the +-pi bound within 20 s with w = 0; with w = 50, |psi| < 1.2 mrad. We add w (psi - psi_ref)^2, w >= 0
// [m^2/(s^4 rad^2): J is in (m/s^2)^2]. Default w = 50: a 0.1 rad (5.7 deg) yaw
// error costs as much as a 1 m/s^2 acceleration error (1/2 * 1^2 = 50 * 0.1^2), so
// yaw gives way only when a bound makes a substantial acceleration error otherwise.
// psi_ref is first wrapped to the representative nearest z_prev's yaw
// (psi_prev + wrap(psi_ref - psi_prev)), so a reference crossing +-pi never asks for
// a turn the long way round; the yaw box then limits what is reachable.
//
// Three methods:
//  - analytical: psi = psi_ref clipped into the box; U1, phi, theta from the closed
//    form eq 6.12-6.14 with the vertical floor of control/position_controller.hpp
//    (mu_Z + g floored at min_vertical_acceleration, asin arguments clamped), then
//    phi, theta clipped into the box; if that clip acted, U1 = m_n c / (c_theta c_phi)
//    (vertical priority, as in the position controller); finally U1 is clipped. This
//    is "the bounded analytical solution"; it is also every method's fallback. (The
//    formulas are PositionController::allocate's; that function is not called because
//    its limits are one symmetric max_tilt and a fixed yaw, not this per-call box.)
//  - slsqp: NLopt's LD_SLSQP with the analytic gradient, warm started (below), the
//    bounds set per call to the box. One nlopt::opt is created in the constructor
//    and reused (NLopt mallocs its own work arrays inside each optimize()). SLSQP runs
//    on centred, diagonally scaled variables y = S (z - z_start) and its result must pass
//    a first-order check, with up to two re-centred restarts (details and measurements
//    in attitude_allocator_slsqp.cpp; NLopt reports XTOL_REACHED also when it stalls).
//    Every failure (NLopt exceptions incl. roundoff_limited and forced_stop, any
//    std::exception, a non-finite result) gives the bounded analytical solution,
//    sets fell_back and counts it; solver_code says what happened. Seen in tests: NLopt
//    fails (code -1) on absurd commands (|mu| ~ 1e6 m/s^2), never on realistic ones.
//  - fast: our projected Newton method for this 4-variable box-constrained problem
//    (Bertsekas 1982): exact Hessian of J (closed form, AllocationCost::evaluate),
//    epsilon-active set on the box, the Newton system on the free variables solved by
//    a written-out 4x4 L D L^T factorisation, Gauss-Newton with a Levenberg-Marquardt
//    shift when the Hessian is not positive definite (large residuals), Armijo search
//    along the projection arc (details in attitude_allocator_fast.cpp). Warm started
//    (below). Allocates nothing.
// Both optimisers stop when a full step changes no component of z by more than
// `tolerance` (rad, N); Newton converges quadratically near the solution, so the
// error then is far below tolerance. max_iterations limits Newton iterations (fast)
// or objective evaluations (slsqp); reaching it keeps the (feasible) iterate with
// converged = false.
//
// Warm start (warm_start). 'previous': z_prev, the thesis's warm start. Default
// 'previous_or_closed_form': whichever of z_prev and the bounded analytical solution
// has the lower J (both lie in the box; ties keep z_prev). Whenever the command is
// reachable with psi = psi_ref (no bound active, mu_Z + g above the floor: 96 % of the
// helix_af closed loop's steps over 20 s, all but the first seconds' transient) the
// closed form is the exact minimiser, so the optimisers start on the solution.
// Exact-fit stop. J >= 0 everywhere, so a point with J <= exact_fit_cost() =
// 1/2 (tolerance / m_n)^2 is a global minimiser up to that cost. Near a zero-residual
// minimiser J ~ 1/2 dz' G dz with G the Gauss-Newton Hessian, so |dz| <= tolerance
// sqrt((1/m_n^2) / lambda_min(G)): 1/m_n^2 = 0.76 is the U1 curvature, and over the
// default envelope (tilt <= 30 deg, 1 N <= U1 <= 36 N, w = 50) the smallest eigenvalue
// sampled at 20000 points was 0.60 (at U1 = 1 N, 30 deg of roll), so |dz| <= 1.13
// tolerance, as tight as the step test. The fast solver checks it before each iteration (solver_code 2, 0 iterations
// when the start already fits); SLSQP through NLopt's stopval (NLOPT_STOPVAL_REACHED = 2,
// after one evaluation). With 'previous' the stop only ends the iterations earlier.
// Why the default changes the thesis's method: in closed loop the optimisers then cost
// one certificate per step instead of 2-3 Newton iterations or 5-6 SLSQP evaluations
// (bench_allocation, bench_closed_loop), they iterate only when a bound acts, and the
// better start also cut SLSQP's unconverged calls from 0.6 % to 0.08 % and the
// two-local-minima cases from 25 to 1 of 20000 (solver_agreement_test).
//
// Measured (tests/cpp/allocation): over 20000 random calls with 10 ms boxes (89 % with
// an active bound) the two optimisers agree to 2e-7 (interior optima 1.3e-10) wherever
// both converge, from either start; from z_prev SLSQP misses its first-order check in
// 0.6 % of calls (0.08 % from the better start), the fast solver in none. J is not
// convex: for commands far out of reach two faces of the box can both hold a local
// minimum (0.13 % of calls from z_prev; the two solvers then may pick different ones).
// Warm-started 1 ms sequences along the helix agree at every step.
// Cost per call: see cpp/bench/bench_allocation.cpp.
//
// Non-finite input (a NaN or infinite mu or yaw_reference). Decision: never throw
// from the control step and never emit a non-finite command. Every method returns
// the bounded analytical solution, made NaN-safe: a component the closed form cannot
// compute holds its z_prev value (a NaN mu holds phi, theta and U1 at the previous
// command, which is feasible; psi still follows a finite yaw reference at its rate
// limit; a NaN yaw reference holds psi); fell_back = true, converged = false,
// cost = NaN (the flag to look at), and the fallback is counted. The SLSQP path reaches this through
// NLopt itself: the objective throws nlopt::forced_stop on a non-finite value, which
// is exactly the "NLopt failed" path (solver_code -5). The closed-loop simulator's
// divergence check still sees the NaN estimates that caused such a mu.
//
// Degenerate case: at U1 = 0 (z_min's thrust; reached when mu_Z + g < 0 and the loop
// asks to fall faster than gravity) B does not depend on phi, theta, so the optimum
// angles are not unique; the optimisers leave them where their iterations took them
// (on the way down the cost pushed them towards the tilt bounds). The analytical
// method instead floors mu_Z + g and keeps a finite upward thrust.
//
// Default bounds and rate limits (our choice; the thesis gives no numbers):
//  - |phi|, |theta| <= 30 deg (the position controller's max_tilt), psi in [-pi, pi],
//    U1 in [0, 36] N (36 N = 80 % of the 45 N of the default rotors, = the position
//    controller's max_thrust).
//  - tilt rate 3 rad/s: around hover (about 300 rad/s per rotor) the largest roll
//    torque that keeps U1 is l b (2 * 300^2) = 1.4 N m, 12.8 rad/s^2 with Ixx = 0.11;
//    a bang-bang 30 deg tilt then peaks at 2.6 rad/s: faster references cannot be
//    followed by the attitude loop.
//  - yaw rate 1 rad/s: the same argument with the drag torque d (2 * 2 * 300^2) =
//    0.27 N m, Izz = 0.15, gives 1.8 rad/s^2 and a 1.3 rad/s peak over a 1 rad turn.
//  - thrust rate 200 N/s: hover (11.3 N) to max (36 N) in 0.12 s, a few motor time
//    constants of a small quadrotor (about 0.03-0.05 s).
//  - tolerance 1e-10 (rad, N), max_iterations 100.

#include <Eigen/Core>
#include <limits>
#include <memory>

namespace quadrobust {

enum class AllocationMethod { analytical, slsqp, fast };

/// Where the optimisers (slsqp, fast) start each call.
enum class AllocationStart {
  previous,                 ///< z_prev, the previous call's solution (the thesis's warm start)
  previous_or_closed_form,  ///< whichever of z_prev and the bounded analytical solution has the lower J
};

struct AttitudeAllocatorParams {
  /// Upper bound of max_iterations: it bounds the work of one control step, since a call
  /// that cannot meet the tolerance (a command out of reach) runs every iteration; the
  /// solvers need a few (fast: 2-3 Newton iterations, slsqp: 5-6 evaluations per call on
  /// the helix, see "Warm start").
  static constexpr int kMaxIterations = 10000;
  /// Lower bound of tolerance [rad, N]: below it no step of z = [phi, theta, psi, U1]
  /// (U1 up to tens of N, eps U1 ~ 1e-14) is resolved, and the step test could never stop.
  static constexpr double kMinTolerance = 1e-14;

  AllocationMethod method = AllocationMethod::slsqp;
  /// Start of slsqp and fast (header comment "Warm start"); analytical ignores it.
  AllocationStart warm_start = AllocationStart::previous_or_closed_form;
  /// z_min = [phi, theta, psi, U1] [rad, rad, rad, N]: finite; -pi/2 <= phi, theta <= 0,
  /// 0 <= U1 < nominal_mass gravity (hover inside the box).
  Eigen::Vector4d lower{-0.5235987755982988, -0.5235987755982988, -3.141592653589793, 0.0};
  /// z_max [rad, rad, rad, N]: finite, >= lower (> for phi, theta, U1); 0 <= phi, theta <= pi/2,
  /// U1 > nominal_mass gravity.
  Eigen::Vector4d upper{0.5235987755982988, 0.5235987755982988, 3.141592653589793, 36.0};
  /// max |dz/dt| [rad/s, rad/s, rad/s, N/s], finite, > 0 (psi: >= 0, 0 = yaw held); per call
  /// rate_limit * dt (eq 5.7).
  Eigen::Vector4d rate_limit{3.0, 3.0, 1.0, 200.0};
  /// w [m^2/(s^4 rad^2)], finite, >= 0: weight of (psi - psi_ref)^2 (0 = thesis, yaw free).
  double yaw_weight = 50.0;
  /// Floor of mu_Z + g in the analytical solution [m/s^2] (0.3 g), in (0, gravity).
  double min_vertical_acceleration = 2.94;
  double nominal_mass = 1.15;  ///< m_n [kg] (Table 8.1), > 0
  double gravity = 9.8;        ///< g [m/s^2] (Table 8.1), > 0
  int max_iterations = 100;    ///< Newton iterations (fast) / objective evaluations (slsqp), in [1, kMaxIterations]
  double tolerance = 1e-10;    ///< stop when a full step is below this in every component [rad, N], >= kMinTolerance

  /// Throws std::invalid_argument naming the first bad field.
  void validate() const;

  /// J below which z is accepted as an exact fit: 1/2 (tolerance / nominal_mass)^2
  /// [m^2/s^4] (header comment "Exact-fit stop").
  double exact_fit_cost() const { return 0.5 * (tolerance / nominal_mass) * (tolerance / nominal_mass); }
};

/// Outcome of one allocation.
struct AllocationResult {
  Eigen::Vector4d z = Eigen::Vector4d::Zero();           ///< [phi_r, theta_r, psi_r, U1] [rad, N]
  Eigen::Vector3d mu_applied = Eigen::Vector3d::Zero();  ///< B(z) [m/s^2]: feed this to the AbDOB
  double cost = 0.0;        ///< J(z) [m^2/s^4] (NaN for non-finite input)
  int iterations = 0;       ///< Newton iterations (fast), objective evaluations (slsqp), 0 (analytical)
  bool converged = false;   ///< the stop test was met (analytical: true unless it fell back)
  bool fell_back = false;   ///< the bounded analytical solution replaced the method's own
  /// analytical: 0. slsqp: the nlopt::result (1..6; 2 = the exact-fit stop) or, when NLopt
  /// threw, its negative code (-1 failure, -2 invalid args, -3 out of memory, -4 roundoff
  /// limited, -5 forced stop); kNonFiniteResult when NLopt returned a non-finite point.
  /// fast: 2 (exact fit, as NLOPT_STOPVAL_REACHED), 4 (step below
  /// tolerance, as NLOPT_XTOL_REACHED), 5 (max_iterations, as NLOPT_MAXEVAL_REACHED),
  /// -4 (no decrease above the rounding of J: iterate kept, not converged).
  /// kNonFiniteInput for a non-finite mu / yaw_reference (all methods but slsqp, which
  /// reports NLopt's -5).
  int solver_code = 0;
  /// Some component of z lies on a face of the call's box (magnitude or rate bound).
  bool bound_active = false;

  static constexpr int kNonFiniteResult = -10;
  static constexpr int kNonFiniteInput = -11;
};

/// B(z) of eq 5.4 [m/s^2].
Eigen::Vector3d allocation_output(const Eigen::Vector4d& z, double nominal_mass, double gravity);

/// dB/dz, 3x4.
Eigen::Matrix<double, 3, 4> allocation_jacobian(const Eigen::Vector4d& z, double nominal_mass);

/// J(z) = 1/2 ||mu - B(z)||^2 + w (psi - psi_ref)^2 with its exact gradient and
/// Hessian (second derivatives of B written out; shared by both optimisers).
struct AllocationCost {
  Eigen::Vector3d mu = Eigen::Vector3d::Zero();  ///< [m/s^2]
  double yaw_reference = 0.0;                    ///< psi_ref [rad] (already wrapped)
  double yaw_weight = 0.0;                       ///< w [m^2/(s^4 rad^2)]
  double nominal_mass = 1.15;                    ///< [kg]
  double gravity = 9.8;                          ///< [m/s^2]
  /// sin and cos of one yaw angle, known already (NaN: none). evaluate() takes them
  /// instead of computing fast_sincos(z(2)) when z(2) is exactly that angle: the yaw
  /// is constant over most calls, so this saves a third of its trigonometry, bit-identically.
  double known_yaw = std::numeric_limits<double>::quiet_NaN();
  double known_yaw_sin = 0.0, known_yaw_cos = 1.0;

  /// J(z); fills the gradient, the exact Hessian, the Gauss-Newton Hessian
  /// (dB^T dB + 2 w e_psi e_psi^T, positive semi-definite) and/or B(z) when the pointers
  /// are non-null (one set of sines and cosines for all of them).
  double evaluate(const Eigen::Vector4d& z, Eigen::Vector4d* gradient = nullptr,
                  Eigen::Matrix4d* hessian = nullptr, Eigen::Matrix4d* gauss_newton = nullptr,
                  Eigen::Vector3d* output = nullptr) const;
  /// sin and cos of phi, theta and psi.
  struct AngleTrig {
    double sf, cf, st, ct, sp, cp;
  };
  /// The same with the sines and cosines of z's angles given (the closed form has them
  /// from its construction).
  double evaluate(const Eigen::Vector4d& z, const AngleTrig& trig, Eigen::Vector4d* gradient,
                  Eigen::Matrix4d* hessian, Eigen::Matrix4d* gauss_newton, Eigen::Vector3d* output) const;
};

struct SlsqpWorkspace;  // the nlopt::opt and its buffers (attitude_allocator_slsqp.cpp)
namespace detail {
/// Deleter defined where SlsqpWorkspace is complete, so this header needs no nlopt.hpp.
struct SlsqpWorkspaceDeleter {
  void operator()(SlsqpWorkspace* workspace) const;
};
using SlsqpWorkspacePtr = std::unique_ptr<SlsqpWorkspace, SlsqpWorkspaceDeleter>;
/// A fresh nlopt::opt (LD_SLSQP, 4 variables) with the objective, tolerances and limits set.
SlsqpWorkspacePtr make_slsqp_workspace(const AttitudeAllocatorParams& params);
}  // namespace detail

class AttitudeAllocator {
 public:
  /// dt [s] > 0: the period between calls (the rate bound per call is rate_limit dt).
  /// Starts at hover_solution().
  AttitudeAllocator(const AttitudeAllocatorParams& params, double dt);
  ~AttitudeAllocator();
  /// Copies build their own nlopt::opt (one must never be shared or copied after its
  /// objective is set); moves keep it.
  AttitudeAllocator(const AttitudeAllocator& other);
  AttitudeAllocator& operator=(const AttitudeAllocator& other);
  AttitudeAllocator(AttitudeAllocator&&) noexcept;
  AttitudeAllocator& operator=(AttitudeAllocator&&) noexcept;

  /// Sets the previous solution / warm start z_prev; counters are kept. Throws
  /// std::invalid_argument if z0 is non-finite or outside [lower, upper].
  void reset(const Eigen::Vector4d& z0);

  /// One allocation for the virtual control mu [m/s^2] and yaw reference [rad]; the
  /// result becomes z_prev. The analytical and fast paths allocate nothing.
  AllocationResult allocate(const Eigen::Vector3d& mu, double yaw_reference);

  /// The bounded analytical solution within the current box (the fallback), without
  /// changing any state or counter.
  AllocationResult analytical(const Eigen::Vector3d& mu, double yaw_reference) const;

  /// [0, 0, 0, m_n g], each clipped into [lower, upper]: the initial z_prev.
  Eigen::Vector4d hover_solution() const;
  /// The box of the next call: [max(lower, z_prev - C), min(upper, z_prev + C)].
  Eigen::Vector4d box_lower() const;
  Eigen::Vector4d box_upper() const;

  const Eigen::Vector4d& previous() const { return z_prev_; }
  long fallback_count() const { return fallback_count_; }
  long solve_count() const { return solve_count_; }
  const AttitudeAllocatorParams& params() const { return params_; }
  double dt() const { return dt_; }

 private:
  AllocationCost make_cost(const Eigen::Vector3d& mu, double yaw_reference) const;
  AllocationResult bounded_analytical(const AllocationCost& cost, const Eigen::Vector4d& lo,
                                      const Eigen::Vector4d& hi) const;
  /// An optimiser's first iterate with what is known about it already.
  struct Start {
    Eigen::Vector4d z;
    double cost;                 ///< J(z), NaN when not computed
    Eigen::Vector3d mu_applied;  ///< B(z) when cost is computed
  };
  /// The optimisers' start in [lo, hi] (params_.warm_start).
  Start start_point(const AllocationCost& cost, const Eigen::Vector4d& lo, const Eigen::Vector4d& hi) const;
  AllocationResult solve_slsqp(const AllocationCost& cost, const Eigen::Vector4d& start,
                               const Eigen::Vector4d& lo, const Eigen::Vector4d& hi);
  AllocationResult solve_fast(const AllocationCost& cost, const Start& start, const Eigen::Vector4d& lo,
                              const Eigen::Vector4d& hi) const;
  /// Fills cost and mu_applied from z (unless cost is null: already set) and bound_active.
  void finish(AllocationResult& r, const AllocationCost* cost, const Eigen::Vector4d& lo,
              const Eigen::Vector4d& hi) const;

  AttitudeAllocatorParams params_;
  double dt_;
  Eigen::Vector4d step_limit_;  // rate_limit * dt
  Eigen::Vector4d z_prev_;
  // sin/cos of the last yaw reference make_cost saw: the reference is constant over
  // most runs, and every call needs its trigonometry twice (closed form and cost). A
  // cache only (results are bit-identical without it); like allocate(), not for
  // concurrent use of one allocator.
  mutable double cached_yaw_ = std::numeric_limits<double>::quiet_NaN();
  mutable double cached_yaw_sin_ = 0.0, cached_yaw_cos_ = 1.0;
  long fallback_count_ = 0;
  long solve_count_ = 0;
  detail::SlsqpWorkspacePtr slsqp_;  // only for AllocationMethod::slsqp
};

}  // namespace quadrobust
