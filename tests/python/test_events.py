"""Scheduled events (Scenario.events): each applies at its step, inside the C++ loop, and
changes exactly what it names; stepping in pieces still equals one run; the schedule is
validated with the field named and survives to_dict/JSON."""

import math

import numpy as np
import pytest

import quadrobust as qr
from quadrobust import _core

Event = _core.ScenarioEvent


def short_hover(duration=2.0, **kw):
    s = _core.Scenario.hover()
    s.duration = duration
    for k, v in kw.items():
        setattr(s, k, v)
    return s


def test_motor_fault_preset_drops_rotor_thrust_at_exactly_eight_seconds():
    fault = _core.Scenario.hover_motor_fault()
    assert len(fault.events) == 1
    e = fault.events[0]
    assert (e.kind.name, e.time, e.rotor, e.efficiency) == ("rotor_efficiency", 8.0, 0, 0.7)
    healthy = _core.Scenario.hover()
    healthy.duration = fault.duration = 8.5
    a, b = _core.simulate(healthy), _core.simulate(fault)
    t = np.asarray(a.time)
    k = int(np.flatnonzero(np.isclose(t, 8.0, rtol=0, atol=1e-12))[0])
    assert k == 8000
    ta, tb = np.asarray(a.rotor_thrust), np.asarray(b.rotor_thrust)
    # Identical flight up to the fault's step (the state at t = 8 s included) ...
    assert ta[:k + 1, 1:].tobytes() == tb[:k + 1, 1:].tobytes()
    assert ta[:k].tobytes() == tb[:k].tobytes()
    assert np.asarray(a.position)[:k + 1].tobytes() == np.asarray(b.position)[:k + 1].tobytes()
    # ... and rotor 0 gives 70 % of the healthy thrust from t = 8.000 s on that state.
    assert tb[k, 0] == pytest.approx(0.7 * ta[k, 0], rel=1e-14)
    assert tb[k - 1, 0] == ta[k - 1, 0]
    # The thrust series is efficiency b omega^2 with the plant's b and the state's rotor
    # speeds at t_k (the commanded ones lead them by the motor lag).
    short = _core.Scenario.hover_motor_fault()
    short.duration = 8.01
    loop = _core.ClosedLoop(short)
    loop.run_until(8.0)
    omega = np.asarray(loop.state.rotor_speeds)
    loop.step(1)
    b = short.parameter_error.apply(short.nominal).thrust_factor
    np.testing.assert_array_equal(np.asarray(loop.log().rotor_thrust)[-1],
                                  b * (omega ** 2 * np.array([0.7, 1.0, 1.0, 1.0])))


def test_event_between_step_times_applies_at_the_next_step():
    s = short_hover(duration=0.01)
    s.events = [Event.rotor_fault(0.0045, 2, 0.5)]  # steps at 4 ms and 5 ms: the 5 ms one
    log = _core.simulate(s)
    thrust = np.asarray(log.rotor_thrust)
    base = _core.simulate(short_hover(duration=0.01))
    ref = np.asarray(base.rotor_thrust)
    assert thrust[:5].tobytes() == ref[:5].tobytes()
    assert thrust[5, 2] == pytest.approx(0.5 * ref[5, 2], rel=1e-14)
    # a time within 1e-6 dt of a step time is that step's
    s.events = [Event.rotor_fault(0.004 - 1e-10, 2, 0.5)]
    assert np.asarray(_core.simulate(s).rotor_thrust)[4, 2] == pytest.approx(0.5 * ref[4, 2], rel=1e-14)


def test_stepping_in_pieces_with_events_equals_one_run():
    s = short_hover(duration=1.0)
    s.events = [Event.rotor_fault(0.3, 1, 0.8), Event.mass(0.4, 0.2), Event.wind(0.5, [3.0, 1.0, 0.0]),
                Event.gust(0.55, [0.0, 2.0, 0.0], 5.0), Event.dropout(0.6, 0.1, "position"),
                Event.dropout(0.75, 0.05, "imu")]
    whole = _core.simulate(s)
    loop = _core.ClosedLoop(s)
    while not loop.done:
        loop.step(37)
    pieces = loop.log()
    for name in ("position", "euler", "rotor_thrust", "disturbance", "disturbance_estimate",
                 "euler_estimate", "controls"):
        assert np.asarray(getattr(whole, name)).tobytes() == np.asarray(getattr(pieces, name)).tobytes(), name
    assert _core.ClosedLoop(s).events_applied == 0


def test_stepper_shows_each_change_after_its_step():
    s = short_hover(duration=1.0)
    s.events = [Event.mass(0.2, -0.3), Event.wind(0.3, [1.0, 2.0, 0.5]),
                Event.rotor_fault(0.4, 3, 0.6)]
    loop = _core.ClosedLoop(s)
    loop.run_until(0.2)
    assert loop.events_applied == 0 and loop.parameter_error.mass_scale == 1.15
    loop.step(1)
    assert loop.events_applied == 1
    assert loop.parameter_error.mass_scale == pytest.approx(1.15 - 0.3 / s.nominal.mass, rel=1e-15)
    loop.run_until(0.3)
    assert list(loop.wind_mean) == list(s.wind.mean_velocity) and loop.events_applied == 1
    loop.step(1)
    assert list(loop.wind_mean) == [1.0, 2.0, 0.5]
    loop.run_until(0.41)
    assert list(loop.rotor_efficiency) == [1.0, 1.0, 1.0, 0.6]
    assert loop.events_applied == 3


def test_discrete_gust_has_the_mil_f_8785c_shape():
    g = Event.gust(1.0, [2.0, -1.0, 0.5], 10.0)
    amp = np.array([2.0, -1.0, 0.5])
    V = 4.0  # advection speed: the gust builds up over 10 m / 4 m/s = 2.5 s
    for elapsed, share in [(-0.1, 0.0), (0.0, 0.0), (1.25, 0.5), (2.5, 1.0), (30.0, 1.0)]:
        np.testing.assert_allclose(_core.discrete_gust_velocity(g, elapsed, V), share * amp, atol=1e-15)
    tau = np.linspace(0.0, 2.5, 11)
    got = np.array([_core.discrete_gust_velocity(g, x, V)[0] for x in tau])
    np.testing.assert_allclose(got, 1.0 * (1 - np.cos(np.pi * V * tau / 10.0)), atol=1e-14)


def test_gust_reaches_the_vehicle_through_its_drag():
    # Calm air, no gusts or periodic terms: only the discrete gust moves the air.
    s = short_hover(duration=3.0)
    s.wind = _core.WindParams()
    s.periodic = _core.PeriodicDisturbance()
    calm = _core.simulate(s)
    s.events = [Event.gust(1.0, [5.0, 0.0, 0.0], 2.0)]
    # calm air: the Dryden advection floor (1 m/s) carries the gust, so it builds over 2 s
    assert s.wind.turbulence.min_advection_speed == 1.0
    gusty = _core.simulate(s)
    d_calm, d_gust = np.asarray(calm.disturbance), np.asarray(gusty.disturbance)
    k = 1000
    assert d_calm[:k + 1].tobytes() == d_gust[:k + 1].tobytes()
    # a +x wind pushes the vehicle +x: the lumped x disturbance grows once the gust builds
    assert np.mean(d_gust[2500:3000, 0] - d_calm[2500:3000, 0]) > 0.05
    # 1 - cos starts flat: the gust's effect grows as the square of the time (a step would
    # be there at once)
    onset = np.abs(d_gust[k + 1:k + 51, 0] - d_calm[k + 1:k + 51, 0])
    assert onset[0] < 1e-5 and onset[-1] / onset[0] > 1000


def test_imu_dropout_holds_the_estimate_then_resumes():
    s = short_hover(duration=1.0)
    s.events = [Event.dropout(0.5, 0.1, "imu")]
    log = _core.simulate(s)
    est = np.asarray(log.euler_estimate)
    held = est[500:600]
    assert np.all(held == est[499])           # no update over [0.5, 0.6)
    assert not np.all(est[600:610] == est[499])  # updated again from 0.6 s
    base = np.asarray(_core.simulate(short_hover(duration=1.0)).euler_estimate)
    assert base[:500].tobytes() == est[:500].tobytes()


def test_position_dropout_dead_reckons_with_zero_innovation():
    s = short_hover(duration=1.0)
    s.events = [Event.dropout(0.5, 0.2, "position")]
    loop = _core.ClosedLoop(s)
    loop.run_until(0.5)
    dt = s.dt
    for _ in range(50):
        before = loop.estimate
        p0, v0 = np.array(before.position), np.array(before.velocity)
        loop.step(1)
        e = loop.estimate
        # p' = v, v' = a with no correction: the constant-acceleration prediction exactly
        np.testing.assert_allclose(np.array(e.position), p0 + dt * v0 + 0.5 * dt * dt * np.array(e.acceleration),
                                   rtol=1e-15, atol=1e-15)
        np.testing.assert_allclose(np.array(e.velocity), v0 + dt * np.array(e.acceleration), rtol=1e-15, atol=1e-15)
    # without the dropout the position sensor corrects it (the same check fails)
    free = _core.ClosedLoop(short_hover(duration=1.0))
    free.run_until(0.5)
    p0, v0 = np.array(free.estimate.position), np.array(free.estimate.velocity)
    free.step(1)
    e = free.estimate
    assert np.max(np.abs(np.array(e.position) - (p0 + dt * v0 + 0.5 * dt * dt * np.array(e.acceleration)))) > 1e-9


def test_mass_change_moves_the_lumped_disturbance_by_the_weight_share():
    # A payload pick-up of m kg at hover: the thrust is the same at that instant, so the
    # true vertical acceleration drops by U1 / m_true jump; the lumped D_z jumps with it.
    s = short_hover(duration=1.5)
    s.wind = _core.WindParams()
    s.periodic = _core.PeriodicDisturbance()
    base = np.asarray(_core.simulate(s).disturbance)
    s.events = [Event.mass(1.0, 0.3)]
    log = _core.simulate(s)
    d = np.asarray(log.disturbance)
    k = 1000
    assert base[:k].tobytes() == d[:k].tobytes()
    thrust = np.asarray(log.rotor_thrust)[k].sum()  # what the rotors give over step k
    m0 = s.parameter_error.mass_scale * s.nominal.mass
    expected_jump = thrust / (m0 + 0.3) - thrust / m0  # same thrust, heavier body
    assert d[k, 2] - base[k, 2] == pytest.approx(expected_jump, rel=0.02)


@pytest.mark.parametrize("make, message", [
    (lambda: Event(kind="rotor_efficiency", time=1.0, rotor=4, efficiency=0.5), r"ScenarioEvent.rotor \(4\)"),
    (lambda: Event(kind="rotor_efficiency", time=1.0, efficiency=0.0), r"ScenarioEvent.efficiency \(0\)"),
    (lambda: Event(kind="rotor_efficiency", time=1.0, efficiency=1.5), r"ScenarioEvent.efficiency"),
    (lambda: Event(kind="mass_change", time=1.0, mass_change=0.2, efficiency=0.5),
     r"ScenarioEvent.efficiency is not used by kind 'mass_change'"),
    (lambda: Event(kind="rotor_efficiency", time=1.0, duration=2.0), r"ScenarioEvent.duration is not used"),
    (lambda: Event(kind="mass_change", time=1.0), r"ScenarioEvent.mass_change \(0\) must be non-zero"),
    (lambda: Event(kind="discrete_gust", time=1.0, gust_length=3.0), r"ScenarioEvent.gust_amplitude"),
    (lambda: Event.gust(1.0, [1.0, 0.0, 0.0], 0.0), r"ScenarioEvent.gust_length \(0\)"),
    (lambda: Event.dropout(1.0, -1.0), r"ScenarioEvent.duration \(-1\)"),
    (lambda: Event.rotor_fault(-1.0, 0, 0.5), r"ScenarioEvent.time \(-1\)"),
    (lambda: Event.wind(math.nan, [0, 0, 0]), r"ScenarioEvent.time \(nan\)"),
    (lambda: Event(kind="wind_step", time=1.0, wind_velocity=[math.inf, 0, 0]), r"ScenarioEvent.wind_velocity\[0\]"),
])
def test_bad_events_are_refused_with_the_field_named(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_scenario_refuses_a_schedule_it_cannot_fly():
    s = short_hover(duration=2.0)
    s.events = [Event.rotor_fault(2.0, 0, 0.5)]
    with pytest.raises(ValueError, match=r"Scenario.events\[0\].time \(2\) must be < Scenario.duration"):
        s.validate()
    s.events = [Event.mass(0.5, -0.5), Event.mass(0.2, -0.5), Event.mass(1.0, -0.4)]
    # 1.15 x 1.15 kg = 1.3225 kg; after two drops of 0.5 kg the third (by time) leaves < 0
    with pytest.raises(ValueError, match=r"Scenario.events\[2\].mass_change \(-0.4 kg\) leaves a true mass of"):
        s.validate()
    s.events = [Event.wind(0.5, [400.0, 0.0, 0.0])]
    with pytest.raises(ValueError, match=r"Scenario.events\[0\].*mean_velocity"):
        s.validate()
    with pytest.raises(ValueError, match=r"Scenario.events\[0\]"):
        _core.ClosedLoop(s)
    with pytest.raises(TypeError, match=r"Scenario.events\[1\] must be a ScenarioEvent"):
        s.events = [Event.mass(0.5, 0.1), 3.0]
    with pytest.raises(TypeError, match="Scenario.events must be a list or tuple"):
        s.events = Event.mass(0.5, 0.1)
    # a tuple: appending to a copy cannot silently do nothing
    with pytest.raises(AttributeError):
        s.events.append(Event.mass(0.5, 0.1))


def test_events_round_trip_through_dict_and_json():
    s = _core.Scenario.hover_motor_fault()
    s.events = list(s.events) + [Event.gust(3.0, [1.0, 2.0, 0.0], 4.0), Event.dropout(4.0, 0.5, "imu"),
                                 Event.wind(5.0, [0.0, 3.0, 0.0]), Event.mass(6.0, -0.1)]
    d = s.to_dict()
    assert d["events"][0] == {"kind": "rotor_efficiency", "time": 8.0, "rotor": 0, "efficiency": 0.7,
                              "mass_change": 0.0, "wind_velocity": [0.0, 0.0, 0.0],
                              "gust_amplitude": [0.0, 0.0, 0.0], "gust_length": 0.0,
                              "sensor": "position", "duration": 0.0}
    back = _core.Scenario.from_json(s.to_json())
    assert back == s and back.events == s.events
    assert eval(repr(s.events[2]), vars(_core)) == s.events[2]
    bad = s.to_dict()
    bad["events"][1]["gust_length"] = -1.0
    with pytest.raises(ValueError, match=r"events\[1\]"):
        _core.Scenario.from_dict(bad)
    bad = s.to_dict()
    bad["events"][0]["colour"] = 1
    with pytest.raises(ValueError, match=r"events\[0\].colour: ScenarioEvent has no field"):
        _core.Scenario.from_dict(bad)
    bad["events"] = {"kind": "mass_change"}
    with pytest.raises(ValueError, match=r"scenario.events .* must be a list of ScenarioEvent dicts"):
        _core.Scenario.from_dict(bad)


def test_events_keep_the_hot_loop_bit_identical_without_them():
    # An empty schedule changes nothing: the pinned preset numbers stay (the regression
    # test pins Tables 8.2-8.7); here the direct check on one run.
    s = short_hover(duration=1.0)
    a = _core.simulate(s)
    s.events = []
    b = _core.simulate(s)
    assert np.asarray(a.position).tobytes() == np.asarray(b.position).tobytes()


def test_python_controller_sees_the_fault():
    s = short_hover(duration=0.5)
    s.events = [Event.rotor_fault(0.2, 0, 0.5)]
    loop = _core.ClosedLoop(s)
    loop.run_until(0.1)
    seen = []

    def pd(t, estimate, reference):
        seen.append(t)
        return 4.0 * (reference.position - estimate["position"]) - 3.0 * estimate["velocity"]

    loop.step(200, position_controller=pd)
    assert loop.events_applied == 1 and list(loop.rotor_efficiency)[0] == 0.5
    assert len(seen) == 200


def test_fault_table_rides_out_the_motor_fault():
    from quadrobust import experiments as ex

    table = ex.fault_table(seeds=[1, 2], variants=["none", "classical", "oracle"], duration=12.0,
                           workers=2).set_index("variant")
    assert list(table.diverged) == [0, 0, 0]
    # the position DOB takes up the lost thrust: a smaller peak and after-fault RMS than no DOB
    assert table.peak_m["classical"] < 0.6 * table.peak_m["none"]
    assert table.rms_m["classical"] < 0.6 * table.rms_m["none"]
    assert table.peak_m["oracle"] < 0.6 * table.peak_m["none"]
    # every run's error left its pre-fault level: the fault is felt
    assert np.all(table.peak_m > 2 * table.before_rms_m)


def test_fault_response_needs_a_log_that_covers_the_fault():
    from quadrobust import experiments as ex

    s = short_hover(duration=6.0)
    s.log_series = False
    with pytest.raises(ValueError, match="keeps no series"):
        ex.fault_response(_core.simulate(s), 5.5)
    s.log_series = True
    log = _core.simulate(s)
    with pytest.raises(ValueError, match=r"settle_from \(5 s\) must be before fault_time \(4 s\)"):
        ex.fault_response(log, 4.0)
    with pytest.raises(ValueError, match="does not cover"):
        ex.fault_response(log, 7.0)
    r = ex.fault_response(log, 5.5)  # no fault at all: the error never left its level
    assert r["recovery_s"] <= 0.5 and r["peak_m"] < 5 * r["before_rms_m"]
