#pragma once
// Per-step record of a closed-loop run: one row per logged control step k at t_k = k dt
// (every step, or every log_every-th: k = 0, log_every, 2 log_every, ...; or none, when
// the scenario keeps metrics only), truth and estimate kept apart. Allocated once before
// the loop, in one block. The run's metrics are computed in the loop on every step,
// whatever the log keeps.

#include <Eigen/Core>
#include <cstddef>
#include <string>

#include "quadrobust/common/eigen_types.hpp"
#include "quadrobust/common/page_buffer.hpp"
#include "quadrobust/sim/run_metrics.hpp"

namespace quadrobust {

/// Bits of SimulationLog::status.
enum StepStatus : int {
  kStatusOk = 0,
  kStatusPositionSaturated = 1,  ///< a limit of the allocation acted: the position controller's thrust or
                                 ///< tilt limit, or with the ch. 5 optimiser a magnitude or rate bound
  kStatusRotorClipped = 2,       ///< the mixer clipped a rotor speed
  kStatusAllocationFallback = 4, ///< the attitude optimiser failed; the bounded analytical solution flew
  kStatusTrackingLocked = 8,     ///< position DOB frequency tracking trusted its estimate: the tracked
                                 ///< (retuned) DOB's estimate was fed forward, not the classical fallback's
};

/// The log's series are views (Eigen::Map) into one block of memory owned by the log,
/// so the closed loop writes them without a page fault (see common/page_buffer.hpp).
/// They behave as the Eigen matrices they view: log.position(k, 0), .row(k), .col(i).
template <int Cols>
using LogSeries = Eigen::Map<RowMatrix<Cols>>;
using LogVector = Eigen::Map<Eigen::VectorXd>;
using LogIntVector = Eigen::Map<Eigen::VectorXi>;

struct SimulationLog {
  LogVector time{nullptr, 0};            ///< (N) [s]
  LogSeries<3> position{nullptr, 0, 3};  ///< (N, 3) true position [m]
  LogSeries<3> reference_position{nullptr, 0, 3};  ///< (N, 3) [m]
  LogSeries<3> velocity{nullptr, 0, 3};            ///< (N, 3) true velocity [m/s]
  LogSeries<3> reference_velocity{nullptr, 0, 3};  ///< (N, 3) [m/s]
  LogSeries<3> euler{nullptr, 0, 3};               ///< (N, 3) [rad]
  LogSeries<3> euler_reference{nullptr, 0, 3};     ///< (N, 3) filtered reference [rad]
  LogSeries<3> body_rates{nullptr, 0, 3};          ///< (N, 3) [rad/s]
  LogSeries<4> controls{nullptr, 0, 4};            ///< (N, 4) realised U1 [N], U2..U4 [N m]
  LogSeries<4> rotor_speeds{nullptr, 0, 4};  ///< (N, 4) commanded (= realised with ideal motors) [rad/s]
  /// (N, 4) true thrust of each rotor over the step [N]: efficiency_i b omega_i^2 with the
  /// plant's b and its rotor speeds at t_k (a motor fault shows here, not in rotor_speeds).
  LogSeries<4> rotor_thrust{nullptr, 0, 4};
  LogSeries<6> disturbance{nullptr, 0, 6};   ///< (N, 6) true lumped disturbance [m/s^2 x3, rad/s^2 x3]
  LogSeries<6> disturbance_estimate{nullptr, 0, 6};  ///< (N, 6) what the control law fed forward
  LogSeries<3> euler_accelerations{nullptr, 0, 3};   ///< (N, 3) true Euler accelerations [rad/s^2]
  // What the controllers flew on (the estimator's output):
  LogSeries<3> euler_estimate{nullptr, 0, 3};        ///< (N, 3) [rad]
  LogSeries<3> euler_rate_estimate{nullptr, 0, 3};   ///< (N, 3) [rad/s]
  LogSeries<3> euler_acceleration_estimate{nullptr, 0, 3};  ///< (N, 3) [rad/s^2] (zero from the pass-through estimator)
  LogSeries<3> gyro_bias_estimate{nullptr, 0, 3};    ///< (N, 3) [rad/s] (NaN: the pass-through estimator has none)
  LogSeries<6> attitude_covariance{nullptr, 0, 6};   ///< (N, 6) EKF P diagonal [rad^2 x3, (rad/s)^2 x3] (NaN without EKF)
  LogSeries<6> rate_covariance{nullptr, 0, 6};  ///< (N, 6) rate KF P diagonal [(rad/s)^2 x3, (rad/s^2)^2 x3] (NaN without)
  LogSeries<4> attitude_command{nullptr, 0, 4};  ///< (N, 4) allocator output [phi_r, theta_r, psi_r rad, U1 N], before the reference filter
  /// (N) [rad/s] the position DOB's frequency estimate (DobSettings.tracking; NaN without tracking)
  LogVector fundamental_estimate{nullptr, 0};
  /// (N) [rad/s] true fundamental of Scenario.periodic's first series at t_k (NaN without a series)
  LogVector fundamental_true{nullptr, 0};
  LogIntVector allocation_iterations{nullptr, 0};  ///< (N) optimiser iterations (0 for the analytical allocation)
  LogIntVector status{nullptr, 0};                 ///< (N) StepStatus bits
  long steps = 0;                        ///< control steps completed (rows() may be fewer: log_every)
  int log_every = 1;                     ///< the rows are the steps k with k % log_every == 0
  double dt = 0.0;                       ///< control period of the run [s]
  bool hover_reference = true;           ///< the reference was a hover point (X-Y areas are defined)
  RunMetrics metrics{};                  ///< computed in the loop over Scenario.metrics_window_start, every step
  bool interrupted = false;              ///< stopped early by an interrupt request (Ctrl-C), not by the physics
  bool diverged = false;
  double divergence_time = 0.0;          ///< [s] when it diverged
  std::string message = "ok";            ///< why it stopped early, or "ok"
  double wall_seconds = 0.0;             ///< time the run took
  long allocation_fallbacks = 0;         ///< steps on which the optimiser failed and the analytical solution flew

  SimulationLog() = default;
  /// Copies are deep (the copy owns its own block); moves hand the block over.
  /// A copy holding other's rows() rows in a block of that size (not other's capacity).
  SimulationLog(const SimulationLog& other);
  /// A copy of the first `rows` rows (0 <= rows <= other.rows()) and other's outcome fields.
  static SimulationLog head(const SimulationLog& other, long rows);
  SimulationLog& operator=(const SimulationLog& other);
  SimulationLog(SimulationLog&& other) noexcept;
  SimulationLog& operator=(SimulationLog&& other) noexcept;
  ~SimulationLog() = default;

  /// n rows in every series, contents unspecified until written; steps = 0. Throws
  /// std::invalid_argument for n < 0 or a block larger than max_rows() rows.
  void allocate(long n);
  /// Bytes of log per row (every series, before cache-line padding).
  static std::size_t row_bytes();
  /// The most rows a log can address without overflowing its size computation.
  static long max_rows();
  /// Keeps the first `rows` rows (after a divergence); rows <= the allocated count.
  void truncate(long rows);
  /// Rows every series has (n of allocate, or what truncate kept).
  long rows() const { return time.rows(); }
  /// Rows the block has room for (allocate's n; a copy has as many as it holds).
  long capacity() const { return capacity_; }

 private:
  /// Points every series at its slice of buffer_, laid out for `capacity` rows, viewing
  /// the first `rows` of them.
  void bind(long capacity, long rows);
  void copy_outcome(const SimulationLog& other);  ///< the fields after the series
  static std::size_t block_bytes(long capacity);   ///< the block's size for `capacity` rows
  PageBuffer buffer_;
  long capacity_ = 0;
};

}  // namespace quadrobust
