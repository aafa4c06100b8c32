#include "quadrobust/sim/scenario_event.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "quadrobust/common/validation.hpp"

namespace quadrobust {

namespace {

constexpr const char* kOwner = "ScenarioEvent";

/// A field the kind does not read must keep its default: a value there would be dropped
/// without a word (a rotor fault with mass_change = -0.2 is not a payload drop).
void require_unused(const ScenarioEvent& e, bool is_default, const char* field) {
  if (!is_default) {
    throw std::invalid_argument(std::string(kOwner) + "." + field + " is not used by kind '" +
                                std::string(to_string(e.kind)) +
                                "'; leave it at its default (or choose the kind that uses it)");
  }
}

}  // namespace

std::string_view to_string(EventKind kind) {
  switch (kind) {
    case EventKind::rotor_efficiency: return "rotor_efficiency";
    case EventKind::mass_change: return "mass_change";
    case EventKind::wind_step: return "wind_step";
    case EventKind::discrete_gust: return "discrete_gust";
    case EventKind::sensor_dropout: return "sensor_dropout";
  }
  return "unknown";
}

void ScenarioEvent::validate() const {
  require_nonnegative(kOwner, "time", time);
  const ScenarioEvent defaults{};
  const bool rotor_kind = kind == EventKind::rotor_efficiency;
  const bool mass_kind = kind == EventKind::mass_change;
  const bool wind_kind = kind == EventKind::wind_step;
  const bool gust_kind = kind == EventKind::discrete_gust;
  const bool dropout_kind = kind == EventKind::sensor_dropout;
  if (rotor_kind) {
    if (rotor < 0 || rotor > 3) throw_invalid_field(kOwner, "rotor", rotor, "be 0, 1, 2 or 3");
    if (!std::isfinite(efficiency) || !(efficiency > 0.0) || efficiency > 1.0) {
      throw_invalid_field(kOwner, "efficiency", efficiency, "be within (0, 1]");
    }
  } else {
    require_unused(*this, rotor == defaults.rotor, "rotor");
    require_unused(*this, efficiency == defaults.efficiency, "efficiency");
  }
  if (mass_kind) {
    require_finite(kOwner, "mass_change", mass_change);
    if (mass_change == 0.0) throw_invalid_field(kOwner, "mass_change", mass_change, "be non-zero");
  } else {
    require_unused(*this, mass_change == defaults.mass_change, "mass_change");
  }
  if (wind_kind) {
    require_finite(kOwner, "wind_velocity", wind_velocity);
  } else {
    require_unused(*this, wind_velocity == defaults.wind_velocity, "wind_velocity");
  }
  if (gust_kind) {
    require_finite(kOwner, "gust_amplitude", gust_amplitude);
    if (gust_amplitude.isZero(0.0)) {
      throw std::invalid_argument(std::string(kOwner) +
                                  ".gust_amplitude ([0, 0, 0]) must have a non-zero component");
    }
    require_positive(kOwner, "gust_length", gust_length);
  } else {
    require_unused(*this, gust_amplitude == defaults.gust_amplitude, "gust_amplitude");
    require_unused(*this, gust_length == defaults.gust_length, "gust_length");
  }
  if (dropout_kind) {
    require_positive(kOwner, "duration", duration);
  } else {
    require_unused(*this, sensor == defaults.sensor, "sensor");
    require_unused(*this, duration == defaults.duration, "duration");
  }
}

ScenarioEvent ScenarioEvent::rotor_fault(double time, int rotor, double efficiency) {
  ScenarioEvent e;
  e.kind = EventKind::rotor_efficiency;
  e.time = time;
  e.rotor = rotor;
  e.efficiency = efficiency;
  e.validate();
  return e;
}

ScenarioEvent ScenarioEvent::mass(double time, double mass_change) {
  ScenarioEvent e;
  e.kind = EventKind::mass_change;
  e.time = time;
  e.mass_change = mass_change;
  e.validate();
  return e;
}

ScenarioEvent ScenarioEvent::wind(double time, const Eigen::Vector3d& wind_velocity) {
  ScenarioEvent e;
  e.kind = EventKind::wind_step;
  e.time = time;
  e.wind_velocity = wind_velocity;
  e.validate();
  return e;
}

ScenarioEvent ScenarioEvent::gust(double time, const Eigen::Vector3d& amplitude, double length) {
  ScenarioEvent e;
  e.kind = EventKind::discrete_gust;
  e.time = time;
  e.gust_amplitude = amplitude;
  e.gust_length = length;
  e.validate();
  return e;
}

ScenarioEvent ScenarioEvent::dropout(double time, double duration, DropoutSensor sensor) {
  ScenarioEvent e;
  e.kind = EventKind::sensor_dropout;
  e.time = time;
  e.duration = duration;
  e.sensor = sensor;
  e.validate();
  return e;
}

Eigen::Vector3d discrete_gust_velocity(const ScenarioEvent& gust, double elapsed, double advection_speed) {
  if (!(elapsed > 0.0)) return Eigen::Vector3d::Zero();
  const double x = advection_speed * elapsed;
  if (x >= gust.gust_length) return gust.gust_amplitude;
  return 0.5 * (1.0 - std::cos(M_PI * x / gust.gust_length)) * gust.gust_amplitude;
}

}  // namespace quadrobust
