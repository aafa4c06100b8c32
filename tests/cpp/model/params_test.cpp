// Every QuadrotorParams / ParameterError field rejects NaN and non-physical values
// with a message that names the field.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "quadrobust/model/quadrotor_params.hpp"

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

}  // namespace
}  // namespace quadrobust
