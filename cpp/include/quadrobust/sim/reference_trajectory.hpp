#pragma once
// Position references of the chapter 8 experiments, with analytic derivatives:
//  - hover at a point;
//  - a circular helix about a vertical axis: centre c, radius r, angular rate w,
//    climb rate v_z:  p(t) = c + [r cos(w t), r sin(w t), v_z t],
//    v(t) = [-r w sin, r w cos, v_z],  a(t) = [-r w^2 cos, -r w^2 sin, 0].
// The thesis gives no helix size; the defaults are ours (README, scenario presets).

#include <Eigen/Core>

#include "quadrobust/control/position_controller.hpp"

namespace quadrobust {

enum class ReferenceKind { hover, helix };

struct ReferenceParams {
  ReferenceKind kind = ReferenceKind::hover;
  Eigen::Vector3d center{0.0, 0.0, 10.0};  ///< [m] hover point / helix axis point at t = 0
  double radius = 2.0;                      ///< [m] helix radius, > 0
  double angular_rate = 0.5;                ///< [rad/s] helix angular rate, finite
  double climb_rate = 0.2;                  ///< [m/s] helix climb rate, finite

  void validate() const;
};

/// Reference position, velocity and acceleration at time t [s].
PositionReference evaluate_reference(const ReferenceParams& params, double t);

}  // namespace quadrobust
