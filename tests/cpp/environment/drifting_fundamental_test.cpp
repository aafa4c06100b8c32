// A drifting fundamental w0(t) (FundamentalSchedule): the phase is the integral of w0
// (continuous across steps and ramp ends), the grid sampler equals direct evaluation for
// ramp, steps and wobble over long runs, rotor_locked follows the supplied rotor speed,
// the constant kind is bit-identical to the code before schedules existed, and bad input
// is refused naming the field.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "expect_invalid.hpp"
#include "quadrobust/environment/periodic_sampler.hpp"

namespace quadrobust {
namespace {

constexpr double kEps = 2.220446049250313e-16;

HarmonicSeries eq81_series(const FundamentalSchedule& schedule, double w0 = 12.0) {
  HarmonicSeries s{w0, std::vector<double>(10, 1.0), {}};
  s.schedule = schedule;
  return s;
}

PeriodicDisturbance on_x(const HarmonicSeries& s) {
  PeriodicDisturbance d;
  d.add_series(0, s);
  return d;
}

/// sum_j |a_j| j: the series' bound on |ds/dtheta|.
double weighted_amplitude(const HarmonicSeries& s) {
  double w = 0.0;
  for (std::size_t j = 0; j < s.amplitudes.size(); ++j) w += static_cast<double>(j + 1) * std::abs(s.amplitudes[j]);
  return w;
}

// ---------------------------------------------------------------- phase continuity

TEST(DriftingFundamental, PhaseIsTheIntegralOfW0InClosedForm) {
  const double w0 = 12.0;
  const FundamentalSchedule ramp = FundamentalSchedule::ramp(20.0, 5.0, 25.0);
  // theta(t) = 12 t before 5 s; 60 + 12 (t-5) + 0.2 (t-5)^2 on the ramp; then 20 per s.
  EXPECT_DOUBLE_EQ(ramp.phase_at(w0, 3.0), 36.0);
  EXPECT_DOUBLE_EQ(ramp.phase_at(w0, 15.0), 60.0 + 120.0 + 0.2 * 100.0);
  EXPECT_DOUBLE_EQ(ramp.phase_at(w0, 25.0), 60.0 + 240.0 + 80.0);
  EXPECT_DOUBLE_EQ(ramp.phase_at(w0, 30.0), 380.0 + 100.0);
  EXPECT_DOUBLE_EQ(ramp.fundamental_at(w0, 15.0), 16.0);
  const FundamentalSchedule steps = FundamentalSchedule::steps({2.0, 4.0}, {18.0, 15.0});
  EXPECT_DOUBLE_EQ(steps.phase_at(w0, 3.0), 24.0 + 18.0);
  EXPECT_DOUBLE_EQ(steps.phase_at(w0, 5.0), 24.0 + 36.0 + 15.0);
  EXPECT_DOUBLE_EQ(steps.fundamental_at(w0, 4.0), 15.0);
  const FundamentalSchedule wobble = FundamentalSchedule::wobble(3.0, 2.0, 0.5);
  const double t = 7.3;
  EXPECT_NEAR(wobble.phase_at(w0, t), w0 * t + 1.5 * (std::cos(0.5) - std::cos(2.0 * t + 0.5)), 1e-13);
  EXPECT_NEAR(wobble.fundamental_at(w0, t), w0 + 3.0 * std::sin(2.0 * t + 0.5), 1e-14);
  // Increments are additive: [a, c] = [a, b] + [b, c] across breakpoints.
  for (const FundamentalSchedule* s : {&ramp, &steps, &wobble}) {
    EXPECT_NEAR(s->phase_increment(w0, 1.0, 26.0),
                s->phase_increment(w0, 1.0, 4.5) + s->phase_increment(w0, 4.5, 26.0), 1e-12);
    EXPECT_NEAR(s->phase_increment(w0, 1.0, 26.0), s->phase_at(w0, 26.0) - s->phase_at(w0, 1.0), 1e-12);
  }
}

TEST(DriftingFundamental, NoJumpInDAcrossAStepOrTheRampEnds) {
  // D(t) is continuous: |D(t + d) - D(t)| <= d max|D'| with |D'| <= max w0 sum_j j |a_j|.
  // A phase w0(t) t (the error this guards against) would jump by up to 2 x 10 m/s^2.
  const std::vector<std::pair<FundamentalSchedule, std::vector<double>>> cases = {
      {FundamentalSchedule::steps({1.0, 2.5}, {20.0, 14.0}), {1.0, 2.5}},
      {FundamentalSchedule::ramp(20.0, 1.0, 3.0), {1.0, 3.0}},
  };
  for (const auto& [schedule, times] : cases) {
    const HarmonicSeries s = eq81_series(schedule);
    const PeriodicDisturbance d = on_x(s);
    const double slope_bound = schedule.max_fundamental(s.fundamental, 0.0) * weighted_amplitude(s);
    for (double change : times) {
      for (double delta : {1e-3, 1e-5, 1e-7}) {
        const double before = d.evaluate(change - 0.5 * delta)(0);
        const double after = d.evaluate(change + 0.5 * delta)(0);
        EXPECT_LE(std::abs(after - before), delta * slope_bound * (1.0 + 1e-9) + 1e-12)
            << to_string(schedule.kind) << " at t = " << change << ", delta " << delta;
      }
    }
  }
  // The check can fail: the naive phase w0(t) t jumps at a step 12 -> 20 rad/s at 1.25 s
  // (by 5.9 m/s^2), while the integrated phase does not.
  const HarmonicSeries s = eq81_series(FundamentalSchedule{});
  const auto naive = [&](double t) {
    HarmonicSeries c = s;
    c.fundamental = t < 1.25 ? 12.0 : 20.0;
    return c.evaluate(t);
  };
  const double delta = 1e-5, bound = delta * 20.0 * weighted_amplitude(s);
  EXPECT_GT(std::abs(naive(1.25 + 0.5 * delta) - naive(1.25 - 0.5 * delta)), 100.0 * bound);
  const HarmonicSeries integrated = eq81_series(FundamentalSchedule::steps({1.25}, {20.0}));
  EXPECT_LE(std::abs(integrated.evaluate(1.25 + 0.5 * delta) - integrated.evaluate(1.25 - 0.5 * delta)), bound);
}

// ---------------------------------------------------------------- grid sampler

/// Largest |sampler - evaluate| on channel X over n grid points (every point checked).
double worst_sampler_error(const PeriodicDisturbance& d, double spacing, long n, double* worst_before_anchor) {
  PeriodicSampler sampler(d, spacing);
  double worst = std::abs(sampler.value()(0) - d.evaluate(0.0)(0));
  double before_anchor = 0.0;
  for (long i = 1; i <= n; ++i) {
    const Vector6d& v = sampler.advance();
    const double e = std::abs(v(0) - d.evaluate(static_cast<double>(i) * spacing)(0));
    worst = std::max(worst, e);
    if (i % PeriodicSampler::kAnchorInterval == PeriodicSampler::kAnchorInterval - 1) {
      before_anchor = std::max(before_anchor, e);
    }
  }
  if (worst_before_anchor) *worst_before_anchor = before_anchor;
  return worst;
}

TEST(DriftingFundamental, SamplerEqualsEvaluateAtEveryStageTimeOverALongRun) {
  const double spacing = 5e-4;  // a 1 kHz loop's RK4 stage grid (dt / (2 substeps))
  const long n = 400'000;        // 200 s, every point compared
  const double t_max = static_cast<double>(n) * spacing;
  struct Case {
    const char* name;
    FundamentalSchedule schedule;
  };
  // Breakpoints both on and off the grid (1.00025 s is a grid point, 7.0001 s is not).
  const std::vector<Case> cases = {
      {"ramp", FundamentalSchedule::ramp(20.0, 7.0001, 27.0)},
      {"ramp on grid, down", FundamentalSchedule::ramp(9.0, 1.00025, 150.0)},
      {"steps", FundamentalSchedule::steps({0.3333, 10.0, 55.55551, 120.0}, {18.0, 14.5, 21.0, 13.0})},
      {"wobble", FundamentalSchedule::wobble(3.0, 0.7, 0.2)},
  };
  for (const Case& c : cases) {
    const HarmonicSeries s = eq81_series(c.schedule);
    const PeriodicDisturbance d = on_x(s);
    double before_anchor = 0.0;
    const double worst = worst_sampler_error(d, spacing, n, &before_anchor);
    // Both sides round the phase theta ~ w0 t: eps w0 t per radian, j |a_j| per harmonic
    // (the same bound as the constant kind's test), times 4.
    const double w_max = c.schedule.max_fundamental(s.fundamental, 0.0);
    const double bound = 4.0 * kEps * t_max * w_max * weighted_amplitude(s);
    RecordProperty(std::string(c.name) + " worst", std::to_string(worst));
    RecordProperty(std::string(c.name) + " before anchor", std::to_string(before_anchor));
    std::printf("[measure] %-20s worst |sampler - evaluate| %.3g (just before re-anchoring %.3g), bound %.3g\n",
                c.name, worst, before_anchor, bound);
    EXPECT_LT(worst, bound) << c.name;
  }
}

TEST(DriftingFundamental, SamplerReportsTheTrueFundamental) {
  const PeriodicDisturbance d = on_x(eq81_series(FundamentalSchedule::ramp(20.0, 1.0, 2.0)));
  PeriodicSampler sampler(d, 5e-4);
  EXPECT_EQ(sampler.series_count(), 1u);
  EXPECT_DOUBLE_EQ(sampler.fundamental(0), 12.0);
  for (int i = 0; i < 3000; ++i) sampler.advance();  // t = 1.5 s
  EXPECT_NEAR(sampler.fundamental(0), 16.0, 1e-12);
  for (int i = 0; i < 2000; ++i) sampler.advance();  // t = 2.5 s
  EXPECT_DOUBLE_EQ(sampler.fundamental(0), 20.0);
  EXPECT_THROW(sampler.fundamental(1), std::out_of_range);
}

// ---------------------------------------------------------------- rotor_locked

TEST(DriftingFundamental, RotorLockedAtAConstantSpeedEqualsTheConstantKind) {
  // w0 = 0.05 x 300 rad/s = 15 rad/s: eq 8.1.
  const PeriodicDisturbance locked = on_x(eq81_series(FundamentalSchedule::rotor_locked(0.05), 1.0));
  const PeriodicDisturbance constant = on_x(eq81_series(FundamentalSchedule{}, 0.05 * 300.0));
  const double spacing = 5e-4;
  PeriodicSampler a(locked, spacing, 600.0), b(constant, spacing);
  EXPECT_TRUE(a.needs_rotor_speed());
  EXPECT_FALSE(b.needs_rotor_speed());
  double worst = 0.0;
  const long steps = 100'000;  // 100 s of a 1 kHz loop, 2 stage intervals per step
  for (long k = 0; k < steps; ++k) {
    a.set_rotor_speed(300.0);  // once per control step, as the loop does
    for (int j = 0; j < 2; ++j) worst = std::max(worst, (a.advance() - b.advance()).cwiseAbs().maxCoeff());
  }
  EXPECT_DOUBLE_EQ(a.fundamental(0), 15.0);
  const double bound = 4.0 * kEps * 15.0 * (2.0 * steps * spacing) * 55.0;
  std::printf("[measure] rotor_locked vs constant: worst %.3g over 100 s (bound %.3g)\n", worst, bound);
  EXPECT_LT(worst, bound);
}

TEST(DriftingFundamental, RotorLockedIntegratesTheHeldSpeedLikeTheEquivalentSteps) {
  // A speed changed every control step (dt = 1 ms, held over its 2 stage intervals) is
  // the steps schedule with those values at those times: same phase, same D.
  const double dt = 1e-3, spacing = 0.5 * dt, ratio = 0.04;
  std::vector<double> times, values, speeds;
  for (int k = 0; k < 3000; ++k) {
    speeds.push_back(350.0 + 60.0 * std::sin(0.004 * k) + (k % 7) * 1.5);
    if (k > 0) {
      times.push_back(k * dt);
      values.push_back(ratio * speeds.back());
    }
  }
  const PeriodicDisturbance locked = on_x(eq81_series(FundamentalSchedule::rotor_locked(ratio), 1.0));
  const PeriodicDisturbance stepped = on_x(eq81_series(FundamentalSchedule::steps(times, values), ratio * speeds[0]));
  PeriodicSampler a(locked, spacing, 600.0);
  double worst = 0.0;
  for (std::size_t k = 0; k < speeds.size(); ++k) {
    a.set_rotor_speed(speeds[k]);
    EXPECT_DOUBLE_EQ(a.fundamental(0), ratio * speeds[k]);
    for (int j = 1; j <= 2; ++j) {
      const Vector6d& v = a.advance();
      worst = std::max(worst, std::abs(v(0) - stepped.evaluate(static_cast<double>(a.index()) * spacing)(0)));
    }
  }
  EXPECT_LT(worst, 1e-10);
  // Holding the first speed instead would not follow (the comparison can fail).
  PeriodicSampler held(locked, spacing, 600.0);
  held.set_rotor_speed(speeds[0]);
  for (int i = 0; i < 6000; ++i) held.advance();
  EXPECT_GT(std::abs(held.value()(0) - stepped.evaluate(3.0)(0)), 1e-3);
}

TEST(DriftingFundamental, RotorLockedNeedsTheLoop) {
  const PeriodicDisturbance d = on_x(eq81_series(FundamentalSchedule::rotor_locked(0.05), 1.0));
  EXPECT_TRUE(d.needs_rotor_speed());
  EXPECT_INVALID(d.evaluate(0.1), "PeriodicDisturbance.series[0].schedule.kind (rotor_locked)");
  EXPECT_INVALID(d.series()[0].evaluate(0.1), "kind (rotor_locked)");
  // Without the vehicle's maximum rotor speed the Nyquist rule cannot be checked.
  EXPECT_INVALID(d.validate_sampling(5e-4), "PeriodicDisturbance.series[0].schedule.rotor_ratio (0.05)");
  EXPECT_INVALID(PeriodicSampler(d, 5e-4), "QuadrotorParams.rotor_speed_max");
  // 10 harmonics x 0.05 x 600 = 300 rad/s: below 6283 (0.5 ms grid), above 157 (20 ms grid).
  EXPECT_NO_THROW(d.validate_sampling(5e-4, 600.0));
  EXPECT_INVALID(d.validate_sampling(20e-3, 600.0), "rotor_ratio x max rotor speed 600");
  PeriodicSampler sampler(d, 5e-4, 600.0);
  EXPECT_TRUE(std::isnan(sampler.fundamental(0)));
  EXPECT_THROW(sampler.advance(), std::logic_error);
  EXPECT_INVALID(sampler.set_rotor_speed(-1.0), "PeriodicSampler.rotor_speed (-1)");
  EXPECT_INVALID(sampler.set_rotor_speed(std::nan("")), "PeriodicSampler.rotor_speed (nan)");
  EXPECT_INVALID(sampler.set_rotor_speed(2e4), "below the grid's Nyquist frequency");
  EXPECT_TRUE(std::isnan(sampler.rotor_speed()));  // a refused speed is not kept
  sampler.set_rotor_speed(0.0);  // rotors stopped: w0 = 0, the phase holds
  const Vector6d v0 = sampler.value();
  EXPECT_TRUE(sampler.advance() == v0);
}

// ---------------------------------------------------------------- constant kind unchanged

TEST(DriftingFundamental, ConstantKindIsBitIdenticalToTheCodeBeforeSchedules) {
  // Values printed (%a) by the implementation before FundamentalSchedule existed
  // (commit efa853e), for PeriodicDisturbance::thesis() + 0.3 sin(7.7 t + 0.4) on Z.
  PeriodicDisturbance d = PeriodicDisturbance::thesis();
  d.add_sine(2, 0.3, 7.7, 0.4);
  struct Pin {
    double t, x, phi, series0;
  };
  const Pin pins[] = {
      {0x1.930be0ded288dp-7, 0x1.d65db7e925e58p+2, -0x1.2957778b2c05p-2, 0x1.d65db7e925e58p+2},
      {0x1p+0, -0x1.351cce19c6db4p-2, -0x1.6c183c9727271p-42, -0x1.351cce19c6dafp-2},
      {0x1.a666666666666p+1, -0x1.7c81775836b66p+0, 0x1.29e709450a7b2p-42, -0x1.7c81775836b66p+0},
      {0x1.14p+4, 0x1.14c4e7185212p-6, -0x1.0000000000a4bp+1, 0x1.14c4e7185218p-6},
      {0x1.edd2f1a9fbe77p+6, -0x1.4daf5797798ap-4, -0x1.392d4f4226ae8p-2, -0x1.4daf5797798a8p-4},
      {0x1.f3f3333333333p+9, 0x1.4280a7fed534p-2, 0x1.909873f8b767ap-34, 0x1.4280a7fed533ep-2},
  };
  for (const Pin& p : pins) {
    const Vector6d v = d.evaluate(p.t);
    EXPECT_EQ(v(0), p.x) << "t = " << p.t;
    EXPECT_EQ(v(3), p.phi) << "t = " << p.t;
    EXPECT_EQ(d.series()[0].evaluate(p.t), p.series0) << "t = " << p.t;
  }
  struct SamplerPin {
    long n;
    double x, z, psi;
  };
  const SamplerPin sampler_pins[] = {
      {1, 0x1.a62ea796e6981p-2, 0x1.0f73341958389p-1, 0x1.67e81a2b15b94p+0},
      {1023, 0x1.e16edaadf20e4p-1, 0x1.52711bdf9c0e5p-1, -0x1.dc73afd0d77d8p-3},
      {1024, 0x1.f9fa5c2ecffa3p-1, 0x1.6ac599b6eb02ep-1, -0x1.1ed954552ad88p-1},
      {1025, 0x1.08888aa86aa8ep+0, 0x1.81a5da4bde422p-1, -0x1.ce3d584094ef9p-1},
      {77777, -0x1.4ffac1fb8dddp+0, -0x1.9b87a01ae977fp+0, 0x1.dc73afd0faecp-3},
      {200000, -0x1.9d94acaf28c08p-3, -0x1.96fcb1b370a7dp-2, 0x1.6d898000000ecp-39},
  };
  PeriodicSampler sampler(d, 5e-4);
  std::size_t next = 0;
  for (long n = 1; n <= 200000; ++n) {
    const Vector6d& v = sampler.advance();
    if (next < std::size(sampler_pins) && n == sampler_pins[next].n) {
      EXPECT_EQ(v(0), sampler_pins[next].x) << "n = " << n;
      EXPECT_EQ(v(2), sampler_pins[next].z) << "n = " << n;
      EXPECT_EQ(v(5), sampler_pins[next].psi) << "n = " << n;
      ++next;
    }
  }
  EXPECT_EQ(next, std::size(sampler_pins));
}

// ---------------------------------------------------------------- validation

TEST(DriftingFundamental, BadSchedulesAreRefusedNamingTheField) {
  const auto series_with = [](FundamentalSchedule s) {
    HarmonicSeries h = eq81_series(FundamentalSchedule{});
    h.schedule = std::move(s);
    return h;
  };
  FundamentalSchedule s;
  s.kind = FundamentalKind::ramp;
  s.ramp_final = 20.0;
  s.ramp_start = 3.0;
  s.ramp_end = 3.0;
  EXPECT_INVALID(series_with(s).validate(), "HarmonicSeries.schedule.ramp_end (3) must be finite and > ramp_start");
  EXPECT_INVALID(FundamentalSchedule::ramp(0.0, 0.0, 1.0), "FundamentalSchedule.ramp_final (0)");
  EXPECT_INVALID(FundamentalSchedule::ramp(20.0, -1.0, 1.0), "FundamentalSchedule.ramp_start (-1)");
  EXPECT_INVALID(FundamentalSchedule::steps({1.0, 1.0}, {3.0, 4.0}), "FundamentalSchedule.step_times[1] (1) must be > step_times[0]");
  EXPECT_INVALID(FundamentalSchedule::steps({1.0, 2.0}, {3.0}), "FundamentalSchedule.step_times (size 2)");
  EXPECT_INVALID(FundamentalSchedule::steps({}, {}), "must be non-empty");
  EXPECT_INVALID(FundamentalSchedule::steps({1.0, 2.0}, {3.0, -4.0}), "FundamentalSchedule.step_values[1] (-4)");
  EXPECT_INVALID(FundamentalSchedule::steps({-1.0}, {3.0}), "FundamentalSchedule.step_times[0] (-1)");
  EXPECT_INVALID(FundamentalSchedule::wobble(1.0, 0.0), "FundamentalSchedule.wobble_rate (0)");
  EXPECT_INVALID(FundamentalSchedule::wobble(-1.0, 1.0), "FundamentalSchedule.wobble_amplitude (-1)");
  EXPECT_INVALID(series_with(FundamentalSchedule::wobble(12.0, 1.0)).validate(),
                 "HarmonicSeries.schedule.wobble_amplitude (12) must be < the series' fundamental (12");
  EXPECT_INVALID(FundamentalSchedule::rotor_locked(0.0), "FundamentalSchedule.rotor_ratio (0)");
  FundamentalSchedule garbage;  // an inactive field must still be finite
  garbage.wobble_phase = std::nan("");
  EXPECT_INVALID(series_with(garbage).validate(), "HarmonicSeries.schedule.wobble_phase (nan)");
  // Through PeriodicDisturbance the series is named.
  EXPECT_INVALID(PeriodicDisturbance({series_with(garbage)}, PeriodicDisturbance::GainMatrix::Ones(6, 1)),
                 "PeriodicDisturbance.series[0]: HarmonicSeries.schedule.wobble_phase");
}

TEST(DriftingFundamental, NyquistIsCheckedAtTheLargestW0TheScheduleReaches) {
  // 10 harmonics on a 10 ms grid: Nyquist 314 rad/s, so w0 must stay below 31.4 rad/s.
  const double spacing = 1e-2;
  EXPECT_NO_THROW(on_x(eq81_series(FundamentalSchedule::ramp(31.0, 0.0, 1.0))).validate_sampling(spacing));
  EXPECT_INVALID(on_x(eq81_series(FundamentalSchedule::ramp(32.0, 0.0, 1.0))).validate_sampling(spacing),
                 "PeriodicDisturbance.series[0].schedule.ramp_final (32) must keep the highest harmonic 10 x the "
                 "largest w0 the ramp schedule reaches (32 rad/s)");
  EXPECT_INVALID(on_x(eq81_series(FundamentalSchedule::ramp(5.0, 0.0, 1.0), 40.0)).validate_sampling(spacing),
                 "PeriodicDisturbance.series[0].fundamental (40)");
  EXPECT_INVALID(on_x(eq81_series(FundamentalSchedule::steps({1.0, 2.0}, {20.0, 33.0}))).validate_sampling(spacing),
                 "PeriodicDisturbance.series[0].schedule.step_values[1] (33)");
  EXPECT_NO_THROW(on_x(eq81_series(FundamentalSchedule::wobble(11.0, 1.0), 20.0)).validate_sampling(spacing));
  EXPECT_INVALID(on_x(eq81_series(FundamentalSchedule::wobble(11.0, 1.0), 21.0)).validate_sampling(spacing),
                 "PeriodicDisturbance.series[0].schedule.wobble_amplitude (11)");
  EXPECT_INVALID(PeriodicSampler(on_x(eq81_series(FundamentalSchedule::wobble(11.0, 1.0), 21.0)), spacing),
                 "below the Nyquist frequency");
}

}  // namespace
}  // namespace quadrobust
