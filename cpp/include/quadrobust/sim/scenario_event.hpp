#pragma once
// A timed change to a run, applied by the closed loop at the top of the step it is due
// in (not by Python between steps): what a real experiment would change while flying.
//
//   rotor_efficiency  rotor `rotor` keeps `efficiency` of its thrust and drag torque at a
//                     given speed (a motor or propeller fault); the mixer keeps the
//                     nominal model. Absolute: efficiency 1 repairs it.
//   mass_change       `mass_change` [kg] is added to the true mass (negative: a payload
//                     drop; positive: a pick-up), as a point mass at the centre of mass,
//                     so the inertia is kept. The controllers keep the nominal model.
//   wind_step         the mean wind becomes `wind_velocity` [m/s] (world); the Dryden
//                     gusts continue about it (ClosedLoop::set_wind_mean).
//   discrete_gust     MIL-F-8785C's discrete gust (the "1 - cosine" shape): with x
//                     the distance travelled into the gust,
//                       v(x) = V_m / 2 (1 - cos(pi x / d_m))  for 0 <= x <= d_m,
//                       v(x) = V_m                             for x > d_m,
//                     added to the wind; V_m = `gust_amplitude` [m/s] (world vector),
//                     d_m = `gust_length` [m]. The gust is frozen in the air and carried
//                     past the vehicle at the Dryden model's advection speed V (the mean
//                     wind, floored at DrydenParams.min_advection_speed for a hovering
//                     vehicle): x = V (t - time), so the gust builds up over d_m / V
//                     seconds. As in the standard the wind stays at V_m afterwards; a
//                     second gust of -V_m brings it back (gusts add).
//   sensor_dropout    `sensor` delivers nothing over [time, time + duration):
//                       position: the estimator runs on the IMU alone. The pass-through
//                         observer dead-reckons (it is fed its own position estimate, so
//                         its innovation is zero and it integrates the acceleration); the
//                         cascade's position input is held at its own last estimate.
//                       imu: the estimator is not updated; the controllers fly its last
//                         estimate (held). The sensors keep sampling, so their random
//                         streams, and everything after the dropout, stay aligned with
//                         the same run without it.
//
// An event at `time` is applied at the first step k with k dt >= time (a time within
// 1e-6 dt of a step time is that step's, as ClosedLoop::run_until). Events at the same
// step apply in the order of Scenario.events. A field the kind does not use must keep
// its default (ScenarioEvent::validate names it): a value there would be silently unused.

#include <Eigen/Core>
#include <string_view>
#include <vector>

namespace quadrobust {

enum class EventKind { rotor_efficiency, mass_change, wind_step, discrete_gust, sensor_dropout };
/// Which sensor a sensor_dropout silences.
enum class DropoutSensor { position, imu };

std::string_view to_string(EventKind kind);

struct ScenarioEvent {
  EventKind kind = EventKind::rotor_efficiency;
  double time = 0.0;  ///< [s] >= 0 (and < Scenario.duration): when it applies
  // rotor_efficiency
  int rotor = 0;            ///< 0..3, the mixer's numbering
  double efficiency = 1.0;  ///< (0, 1]: the fraction of thrust and drag torque kept
  // mass_change
  double mass_change = 0.0;  ///< [kg] added to the true mass; the mass must stay > 0
  // wind_step
  Eigen::Vector3d wind_velocity = Eigen::Vector3d::Zero();  ///< [m/s] the new mean wind (world)
  // discrete_gust
  Eigen::Vector3d gust_amplitude = Eigen::Vector3d::Zero();  ///< V_m [m/s] (world), not all zero
  double gust_length = 0.0;  ///< d_m [m] > 0: the distance over which the gust builds up
  // sensor_dropout
  DropoutSensor sensor = DropoutSensor::position;
  double duration = 0.0;  ///< [s] > 0: how long the sensor is silent

  /// Throws std::invalid_argument naming ScenarioEvent.<field>: the kind's own fields in
  /// range, every other field at its default. The rules that need the scenario (time
  /// within the run, the mass staying positive, speeds below the speed of sound) are
  /// Scenario::validate's.
  void validate() const;

  static ScenarioEvent rotor_fault(double time, int rotor, double efficiency);
  static ScenarioEvent mass(double time, double mass_change);
  static ScenarioEvent wind(double time, const Eigen::Vector3d& wind_velocity);
  static ScenarioEvent gust(double time, const Eigen::Vector3d& amplitude, double length);
  static ScenarioEvent dropout(double time, double duration, DropoutSensor sensor);
};

/// The discrete gust's wind [m/s] at `elapsed` seconds after it started (< 0: zero),
/// advected at `advection_speed` [m/s] > 0 (file comment).
Eigen::Vector3d discrete_gust_velocity(const ScenarioEvent& gust, double elapsed, double advection_speed);

}  // namespace quadrobust
