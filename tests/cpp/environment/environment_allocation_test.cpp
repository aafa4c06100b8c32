// The environment's per-step calls allocate nothing: DrydenTurbulence::step and
// WindField::step with and without the rotational gusts, reset, and the plant's
// derivative with the hub-drag entry of the gust rates, and the periodic grid sampler
// with every drifting-fundamental kind (advance, set_rotor_speed, fundamental). This file replaces the global
// operator new/delete of the environment test executable with counting versions
// (counting_allocator.hpp; one executable per test area, so no other area is affected).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "counting_allocator.hpp"
#include "quadrobust/environment/dryden_turbulence.hpp"
#include "quadrobust/environment/periodic_sampler.hpp"
#include "quadrobust/environment/wind_field.hpp"
#include "quadrobust/model/quadrotor.hpp"

namespace {
using quadrobust::testing::g_allocations;
}  // namespace

namespace quadrobust {
namespace {

TEST(EnvironmentAllocation, GustStepsAndTheHubDragEntryAllocateNothing) {
  for (bool rotational : {false, true}) {
    WindParams p;
    p.mean_velocity = {4.0, -2.0, 0.0};
    p.turbulence_enabled = true;
    p.turbulence.rotational = rotational;
    WindField wind(p, 1e-3, 7);  // construction may allocate
    DrydenTurbulence gusts(p.turbulence, 3.0, 1e-3, 7);
    const Quadrotor plant{QuadrotorParams{}};
    QuadrotorState state = plant.hover_state({0.0, 0.0, 5.0});
    PlantInput input;
    input.rotor_speed_command = state.rotor_speeds();
    double sink = 0.0;
    const long before = g_allocations.load();
    for (int n = 0; n < 10000; ++n) {
      sink += gusts.step().sum() + gusts.rotational_gust().sum();
      input.wind_velocity = wind.step();
      input.hub_drag = wind.rotational();
      input.wind_angular_velocity = wind.angular_velocity();
      if (n % 100 == 0) state = plant.step(state, input, 1e-3);
    }
    gusts.reset(8);
    wind.reset(8);
    sink += gusts.step().sum() + wind.step().sum() + state.x.sum();
    EXPECT_EQ(g_allocations.load(), before) << "rotational " << rotational;
    EXPECT_TRUE(std::isfinite(sink));
  }
}


TEST(EnvironmentAllocation, DriftingPeriodicSamplerAllocatesNothingPerStep) {
  PeriodicDisturbance d = PeriodicDisturbance::thesis();
  const auto with = [](FundamentalSchedule s, double w0) {
    HarmonicSeries h{w0, std::vector<double>(5, 1.0), {}};
    h.schedule = std::move(s);
    return h;
  };
  d.add_series(0, with(FundamentalSchedule::ramp(20.0, 0.5, 2.0), 12.0));
  d.add_series(1, with(FundamentalSchedule::steps({0.25, 1.0, 3.0}, {18.0, 14.0, 16.0}), 12.0));
  d.add_series(2, with(FundamentalSchedule::wobble(2.0, 3.0), 15.0));
  d.add_series(3, with(FundamentalSchedule::rotor_locked(0.05), 1.0));
  PeriodicSampler sampler(d, 5e-4, 600.0);  // construction may allocate
  double sink = 0.0;
  const long before = g_allocations.load();
  for (int k = 0; k < 10000; ++k) {  // 10 s of a 1 kHz loop with 1 substep
    sampler.set_rotor_speed(300.0 + 0.01 * k);
    sink += sampler.advance().sum();
    sink += sampler.advance().sum();
    for (std::size_t s = 0; s < sampler.series_count(); ++s) sink += sampler.fundamental(s);
  }
  EXPECT_EQ(g_allocations.load(), before);
  EXPECT_TRUE(std::isfinite(sink));
}

}  // namespace
}  // namespace quadrobust
