// Every QuadrotorParams / ParameterError field rejects NaN and non-physical values
// with a message that names the field.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "quadrobust/common/validation.hpp"
#include "quadrobust/model/quadrotor.hpp"
#include "quadrobust/model/quadrotor_params.hpp"

#include "expect_invalid.hpp"

namespace quadrobust {
namespace {

struct FieldCase {
  std::string name;
  std::function<double&(QuadrotorParams&)> ref;
  bool zero_allowed;  // fields that must be >= 0 rather than > 0
  bool negative_allowed;
};

std::vector<FieldCase> quadrotor_fields() {
  return {
      {"mass", [](QuadrotorParams& p) -> double& { return p.mass; }, false, false},
      {"inertia_xx", [](QuadrotorParams& p) -> double& { return p.inertia_xx; }, false, false},
      {"inertia_yy", [](QuadrotorParams& p) -> double& { return p.inertia_yy; }, false, false},
      {"inertia_zz", [](QuadrotorParams& p) -> double& { return p.inertia_zz; }, false, false},
      {"arm_length", [](QuadrotorParams& p) -> double& { return p.arm_length; }, false, false},
      {"gravity", [](QuadrotorParams& p) -> double& { return p.gravity; }, false, false},
      {"thrust_factor", [](QuadrotorParams& p) -> double& { return p.thrust_factor; }, false, false},
      {"drag_factor", [](QuadrotorParams& p) -> double& { return p.drag_factor; }, false, false},
      {"rotor_inertia", [](QuadrotorParams& p) -> double& { return p.rotor_inertia; }, true, false},
      {"rotor_speed_min", [](QuadrotorParams& p) -> double& { return p.rotor_speed_min; }, true, false},
      {"rotor_speed_max", [](QuadrotorParams& p) -> double& { return p.rotor_speed_max; }, false, false},
      {"motor_time_constant", [](QuadrotorParams& p) -> double& { return p.motor_time_constant; }, true, false},
      {"linear_drag", [](QuadrotorParams& p) -> double& { return p.linear_drag; }, true, false},
      {"center_of_pressure_height",
       [](QuadrotorParams& p) -> double& { return p.center_of_pressure_height; }, true, true},
  };
}

void expect_rejected(const QuadrotorParams& p, const std::string& field) {
  try {
    p.validate();
    ADD_FAILURE() << "QuadrotorParams." << field << " was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("QuadrotorParams." + field), std::string::npos) << e.what();
  }
}

TEST(QuadrotorParams, DefaultsAreValidAndMatchTable81) {
  QuadrotorParams p;
  EXPECT_NO_THROW(p.validate());
  EXPECT_DOUBLE_EQ(p.mass, 1.15);
  EXPECT_DOUBLE_EQ(p.inertia_xx, 0.11);
  EXPECT_DOUBLE_EQ(p.inertia_yy, 0.11);
  EXPECT_DOUBLE_EQ(p.inertia_zz, 0.15);
  EXPECT_DOUBLE_EQ(p.arm_length, 0.25);
  EXPECT_DOUBLE_EQ(p.gravity, 9.8);
}

TEST(QuadrotorParams, EveryFieldRejectsNaNAndInfinity) {
  for (const auto& f : quadrotor_fields()) {
    for (double bad : {std::nan(""), std::numeric_limits<double>::infinity()}) {
      QuadrotorParams p;
      f.ref(p) = bad;
      expect_rejected(p, f.name);
    }
  }
}

TEST(QuadrotorParams, FieldsRejectNegativeAndZeroWhereNonPhysical) {
  for (const auto& f : quadrotor_fields()) {
    if (!f.negative_allowed) {
      QuadrotorParams p;
      f.ref(p) = -1.0;
      expect_rejected(p, f.name);
    }
    if (!f.zero_allowed) {
      QuadrotorParams p;
      f.ref(p) = 0.0;
      expect_rejected(p, f.name);
    }
  }
}

TEST(QuadrotorParams, RejectsRotorLimitsThatCannotLiftTheWeight) {
  QuadrotorParams p;
  p.rotor_speed_max = 0.9 * p.hover_rotor_speed();
  expect_rejected(p, "rotor_speed_max");
  QuadrotorParams q;
  q.rotor_speed_min = q.rotor_speed_max + 1.0;
  expect_rejected(q, "rotor_speed_max");
}

TEST(QuadrotorParams, RejectsIdleThrustAboveTheWeight) {
  QuadrotorParams p;
  p.rotor_speed_min = 0.99 * p.hover_rotor_speed();
  EXPECT_NO_THROW(p.validate());
  p.rotor_speed_min = 1.01 * p.hover_rotor_speed();  // the rotors at idle already climb
  EXPECT_INVALID(p.validate(), "QuadrotorParams.rotor_speed_min (");
  EXPECT_INVALID(p.validate(), "below the weight m g (11.27 N)");
}

TEST(QuadrotorParams, InertiaObeysTheTriangleInequality) {
  QuadrotorParams flat;  // a flat plate: Izz = Ixx + Iyy exactly
  flat.inertia_zz = flat.inertia_xx + flat.inertia_yy;
  EXPECT_NO_THROW(flat.validate());
  const char* names[3] = {"inertia_xx", "inertia_yy", "inertia_zz"};
  for (int i = 0; i < 3; ++i) {
    QuadrotorParams p;
    double* moments[3] = {&p.inertia_xx, &p.inertia_yy, &p.inertia_zz};
    *moments[i] = 1.01 * (*moments[(i + 1) % 3] + *moments[(i + 2) % 3]);
    EXPECT_INVALID(p.validate(), std::string("QuadrotorParams.") + names[i] + " (");
    EXPECT_INVALID(p.validate(), "triangle inequality");
  }
}

TEST(QuadrotorParams, CentreOfPressureLiesOnTheAirframe) {
  QuadrotorParams p;
  p.center_of_pressure_height = -0.5;  // two arm lengths below the CoM
  EXPECT_NO_THROW(p.validate());
  p.center_of_pressure_height = 519.9;  // a fuzzed lever arm that tipped the vehicle in 18 ms
  EXPECT_INVALID(p.validate(), "QuadrotorParams.center_of_pressure_height (519.9) must be within +-2 arm_length (0.5 m)");
}

TEST(QuadrotorParams, RotorsArePartOfTheBodysInertia) {
  QuadrotorParams p;
  p.rotor_inertia = 0.25 * p.inertia_zz;
  EXPECT_NO_THROW(p.validate());
  p.rotor_inertia = 0.6;  // a fuzzed value: four rotors heavier than the whole body's Izz
  EXPECT_INVALID(p.validate(), "QuadrotorParams.rotor_inertia (0.6) must be <= inertia_zz / 4 (0.0375 kg m^2)");
}

TEST(QuadrotorParams, IntegrationStepKeepsTheFastModesInsideRk4Stability) {
  // The limit is RK4's: |R(z)| = |1 + z + z^2/2 + z^3/6 + z^4/24| crosses 1 at z = -2.785.
  auto r = [](double z) { return 1 + z + z * z / 2 + z * z * z / 6 + z * z * z * z / 24; };
  EXPECT_LT(std::abs(r(-0.999 * QuadrotorParams::kRk4StabilityLimit)), 1.0);
  EXPECT_GT(std::abs(r(-1.001 * QuadrotorParams::kRk4StabilityLimit)), 1.0);

  const double h = 1e-3;
  QuadrotorParams p;
  EXPECT_NO_THROW(p.validate_integration_step(h));  // defaults: ideal motors, drag/m h = 2e-4
  p.motor_time_constant = 0.02;
  EXPECT_NO_THROW(p.validate_integration_step(h));
  p.motor_time_constant = 1.001 * h / QuadrotorParams::kRk4StabilityLimit;
  EXPECT_NO_THROW(p.validate_integration_step(h));
  p.motor_time_constant = 1e-4;  // h / tau = 10
  EXPECT_INVALID(p.validate_integration_step(h), "QuadrotorParams.motor_time_constant (0.0001) must be 0");
  EXPECT_NO_THROW(p.validate_integration_step(h / 4));  // what substeps = 4 gives
  EXPECT_INVALID(p.validate_integration_step(h), "raise substeps");

  QuadrotorParams q;
  q.linear_drag = 0.999 * QuadrotorParams::kRk4StabilityLimit * q.mass / h;
  EXPECT_NO_THROW(q.validate_integration_step(h));
  q.linear_drag = 1e12;  // a fuzzed drag that blew up at the first step
  EXPECT_INVALID(q.validate_integration_step(h), "QuadrotorParams.linear_drag (1e+12) must be < 2.785 mass / h");
  EXPECT_INVALID(q.validate_integration_step(0.0), "QuadrotorParams.integration step dt/substeps (0)");

  // The plant applies the rule on every step (a stiff lag used to blow up silently).
  QuadrotorParams stiff;
  stiff.motor_time_constant = 1e-4;
  const Quadrotor plant(stiff);
  EXPECT_INVALID(plant.step(QuadrotorState{}, PlantInput{}, h), "QuadrotorParams.motor_time_constant");
  EXPECT_NO_THROW(plant.step(QuadrotorState{}, PlantInput{}, h, 4));
}

TEST(QuadrotorParams, MessageNamesValueAndRule) {
  QuadrotorParams p;
  p.mass = -2.5;
  try {
    p.validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "QuadrotorParams.mass (-2.5) must be finite and > 0");
  }
}

TEST(ParameterError, ScalesTheNominalModel) {
  QuadrotorParams nominal;
  ParameterError err;
  err.mass_scale = 1.15;
  err.inertia_scale = 0.9;
  const QuadrotorParams truth = err.apply(nominal);
  EXPECT_DOUBLE_EQ(truth.mass, 1.15 * nominal.mass);
  EXPECT_DOUBLE_EQ(truth.inertia_zz, 0.9 * nominal.inertia_zz);
  EXPECT_DOUBLE_EQ(truth.arm_length, nominal.arm_length);
}

TEST(ParameterError, EveryFieldRejectsNaNZeroAndNegative) {
  const std::vector<std::pair<std::string, double ParameterError::*>> fields = {
      {"mass_scale", &ParameterError::mass_scale},
      {"inertia_scale", &ParameterError::inertia_scale},
      {"thrust_factor_scale", &ParameterError::thrust_factor_scale},
      {"drag_factor_scale", &ParameterError::drag_factor_scale}};
  for (const auto& [name, member] : fields) {
    for (double bad : {std::nan(""), 0.0, -0.5}) {
      ParameterError e;
      e.*member = bad;
      EXPECT_THROW(
          {
            try {
              e.validate();
            } catch (const std::invalid_argument& ex) {
              EXPECT_NE(std::string(ex.what()).find("ParameterError." + name), std::string::npos);
              throw;
            }
          },
          std::invalid_argument);
    }
  }
}

TEST(ParameterError, ScalesStayWithinAFactorOfOneHundred) {
  const std::vector<std::pair<std::string, double ParameterError::*>> fields = {
      {"mass_scale", &ParameterError::mass_scale},
      {"inertia_scale", &ParameterError::inertia_scale},
      {"thrust_factor_scale", &ParameterError::thrust_factor_scale},
      {"drag_factor_scale", &ParameterError::drag_factor_scale}};
  for (const auto& [name, member] : fields) {
    ParameterError e;
    e.*member = 0.5;  // a 50 % error, far beyond the thesis's 15 %: still a model error
    EXPECT_NO_THROW(e.validate()) << name;
    for (double bad : {2e-14, 2147483648.0, 1e300}) {  // fuzzed values that flew and diverged
      e.*member = bad;
      EXPECT_INVALID(e.validate(), "ParameterError." + name + " (" + format_value(bad) + ") must be within [0.01, 100]");
    }
  }
}

}  // namespace
}  // namespace quadrobust
