"""ClosedLoop from Python: stepping in pieces gives simulate()'s log bit for bit, the
setters validate and act from the next step, and the slow path with a Python position
controller reproduces the C++ PID and undoes a step whose controller raises."""

import os
import signal
import threading
import time

import numpy as np
import pytest

import quadrobust as qr
from quadrobust import _core

SERIES = ["time", "position", "reference_position", "velocity", "reference_velocity", "euler",
          "euler_reference", "body_rates", "controls", "rotor_speeds", "rotor_thrust", "disturbance",
          "disturbance_estimate", "euler_accelerations", "euler_estimate", "euler_rate_estimate",
          "euler_acceleration_estimate", "gyro_bias_estimate", "attitude_covariance",
          "rate_covariance", "attitude_command", "fundamental_estimate", "fundamental_true",
          "allocation_iterations", "status"]


def assert_identical(a, b):
    """Every series byte for byte (NaN entries included) and the outcome."""
    assert (a.steps, a.diverged, a.message) == (b.steps, b.diverged, b.message)
    for name in SERIES:
        x, y = np.asarray(getattr(a, name)), np.asarray(getattr(b, name))
        assert x.shape == y.shape, name
        assert x.tobytes() == y.tobytes(), f"{name} differs"
    assert a.metrics().rms == b.metrics().rms


@pytest.mark.parametrize("preset", ["hover", "helix_af"])
def test_thousand_steps_of_twenty_equal_run_and_simulate(preset):
    scenario = getattr(_core.Scenario, preset)()
    reference = _core.simulate(scenario)
    whole = _core.ClosedLoop(scenario)
    assert whole.run() == 20000 and whole.done
    pieces = _core.ClosedLoop(scenario)
    for _ in range(1000):
        assert pieces.step(20) == 20
    assert pieces.done and pieces.step() == 0
    assert_identical(reference, whole.log())
    assert_identical(reference, pieces.log())


def test_run_until_and_the_log_so_far():
    scenario = _core.Scenario.hover()
    loop = _core.ClosedLoop(scenario)
    assert loop.run_until(8.0) == 8000
    assert loop.steps == 8000 and loop.time == pytest.approx(8.0, abs=1e-12)
    assert loop.run_until(8.0004) == 1 and loop.run_until(2.0) == 0
    partial = loop.log()
    assert partial.steps == 8001 and len(partial.time) == 8001
    whole = _core.simulate(scenario)
    np.testing.assert_array_equal(partial.position, whole.position[:8001])
    assert not loop.done and loop.message == "ok"


def test_properties_are_copies_of_the_last_step():
    loop = _core.ClosedLoop(_core.Scenario.hover())
    loop.step(100)
    log = loop.log()
    np.testing.assert_array_equal(loop.disturbance, log.disturbance[-1])
    np.testing.assert_array_equal(loop.disturbance_estimate, log.disturbance_estimate[-1])
    np.testing.assert_array_equal(loop.controls, log.controls[-1])
    np.testing.assert_array_equal(loop.rotor_speed_command, log.rotor_speeds[-1])
    np.testing.assert_array_equal(loop.attitude_command, log.attitude_command[-1])
    np.testing.assert_array_equal(loop.estimate.euler, log.euler_estimate[-1])
    d = loop.disturbance
    d[:] = 99.0
    assert not np.any(loop.disturbance == 99.0)
    state = loop.state
    assert state.position.shape == (3,) and np.all(np.isfinite(state.position))
    np.testing.assert_array_equal(loop.rotor_efficiency, np.ones(4))


def test_setters_validate_naming_the_field():
    scenario = _core.Scenario.hover()
    loop = _core.ClosedLoop(scenario)
    with pytest.raises(ValueError, match="ClosedLoop.rotor"):
        loop.set_rotor_efficiency(4, 0.5)
    with pytest.raises(ValueError, match="ClosedLoop.efficiency"):
        loop.set_rotor_efficiency(1, 0.0)
    with pytest.raises(ValueError, match="ClosedLoop.efficiency"):
        loop.set_rotor_efficiency(1, 1.5)
    with pytest.raises(ValueError, match="mass_scale"):
        loop.set_parameter_error(_core.ParameterError(mass_scale=-2.0))
    with pytest.raises(ValueError, match="mean_velocity"):
        loop.set_wind_mean([1e3, 0.0, 0.0])
    with pytest.raises(ValueError, match="wind_speed_at_20ft"):
        loop.set_gust_intensity(-1.0)
    with pytest.raises(ValueError, match="ClosedLoop.n"):
        loop.step(-3)
    np.testing.assert_array_equal(loop.rotor_efficiency, np.ones(4))
    loop.run()
    assert_identical(_core.simulate(scenario), loop.log())


def test_rotor_fault_drops_the_true_vertical_disturbance_at_its_step():
    scenario = _core.Scenario.helix_af()  # rotor 1 turns at 342 rad/s at t = 8 s
    healthy = _core.simulate(scenario)
    loop = _core.ClosedLoop(scenario)
    loop.run_until(8.0)
    state = loop.state
    loop.set_rotor_efficiency(1, 0.7)
    np.testing.assert_array_equal(loop.rotor_efficiency, [1.0, 0.7, 1.0, 1.0])
    loop.run()
    faulty = loop.log()
    assert not faulty.diverged, faulty.message
    np.testing.assert_array_equal(faulty.disturbance[:8000], healthy.disturbance[:8000])
    # Same state at row 8000, rotor 1 gives 30 % less thrust: the true D_z moves by
    # c_theta c_phi (-0.3 b w1^2 / m) of the plant (the parameter error's b and m).
    error = scenario.parameter_error
    b = scenario.nominal.thrust_factor * error.thrust_factor_scale
    m = scenario.nominal.mass * error.mass_scale
    phi, theta = state.euler[0], state.euler[1]
    expected = np.cos(theta) * np.cos(phi) * (-0.3 * b * state.rotor_speeds[1] ** 2 / m)
    drop = faulty.disturbance[8000, 2] - healthy.disturbance[8000, 2]
    assert expected < -0.5
    assert drop == pytest.approx(expected, rel=1e-9)


def _python_pid(params, dt):
    """The C++ PositionController's PID (eq 7.9-7.11) written in numpy: the same operations
    in the same order, and its conditional integration against what the closed-form
    allocation realises (PositionController.allocate, the pure half of update())."""
    kp, kd, ki = (np.asarray(v, dtype=float) for v in (params.kp, params.kd, params.ki))
    allocation = _core.PositionController(params, dt)
    integral = np.zeros(3)

    def controller(t, estimate, reference):
        nonlocal integral
        e = reference.position - estimate["position"]
        e_dot = reference.velocity - estimate["velocity"]
        mu = reference.acceleration + kp * e + kd * e_dot + ki * integral - estimate["disturbance_estimate"]
        applied = allocation.allocate(mu).mu_applied
        for i in range(3):
            push = ki[i] * e[i]
            tol = 1e-9 * (1.0 + abs(mu[i]))
            gap = applied[i] - mu[i]
            if (gap < -tol and push > 0.0) or (gap > tol and push < 0.0):
                continue
            integral[i] += dt * e[i]
        return mu

    return controller


def test_python_pid_reproduces_simulate():
    scenario = _core.Scenario.hover()
    reference = _core.simulate(scenario)
    loop = _core.ClosedLoop(scenario)
    controller = _python_pid(scenario.position_control, scenario.dt)
    start = time.perf_counter()
    loop.step(scenario.steps(), position_controller=controller)
    seconds = time.perf_counter() - start
    log = loop.log()
    assert loop.done and log.steps == reference.steps
    worst = max(float(np.max(np.abs(np.asarray(getattr(log, k)) - np.asarray(getattr(reference, k)))))
                for k in ["position", "euler", "controls", "attitude_command"])
    print(f"\nPython position controller: {log.steps / seconds:,.0f} steps/s "
          f"(C++ PID: {reference.steps / reference.wall_seconds:,.0f}); largest difference {worst:g}")
    assert worst <= 1e-9


def test_an_exception_in_the_controller_propagates_and_undoes_its_step():
    scenario = _core.Scenario.hover()
    loop = _core.ClosedLoop(scenario)
    controller = _python_pid(scenario.position_control, scenario.dt)
    loop.step(3000, position_controller=controller)
    calls = 0

    def failing(t, estimate, reference):
        nonlocal calls
        calls += 1
        if calls == 4:
            raise ZeroDivisionError("controller bug")
        return controller(t, estimate, reference)

    with pytest.raises(ZeroDivisionError, match="controller bug"):
        loop.step(10, position_controller=failing)
    assert loop.steps == 3003 and not loop.done
    # The undone step left no trace: the run goes on to simulate()'s result.
    loop.step(scenario.steps(), position_controller=controller)
    reference = _core.simulate(scenario)
    np.testing.assert_allclose(loop.log().position, reference.position, rtol=0, atol=1e-9)

    with pytest.raises(ValueError, match="3 floats"):
        loop_bad = _core.ClosedLoop(scenario)
        loop_bad.step(1, position_controller=lambda t, e, r: [1.0, 2.0])
    with pytest.raises(TypeError, match="callable"):
        _core.ClosedLoop(scenario).step(1, position_controller=42)


def test_a_controller_calling_back_into_the_loop_is_refused():
    loop = _core.ClosedLoop(_core.Scenario.hover())

    def reentrant(t, estimate, reference):
        loop.set_rotor_efficiency(0, 0.5)  # mid-step: refused
        return [0.0, 0.0, 0.0]

    with pytest.raises(RuntimeError, match="between steps"):
        loop.step(3, position_controller=reentrant)
    with pytest.raises(RuntimeError, match="ClosedLoop.step: a step call is running"):
        loop.step(3, position_controller=lambda t, e, r: loop.step(1))
    assert loop.steps == 0
    np.testing.assert_array_equal(loop.rotor_efficiency, np.ones(4))


def test_ctrl_c_stops_run_between_steps_and_keeps_the_log():
    # A long metrics-only run on the main thread; SIGINT after 0.3 s stops it within a few
    # thousand steps, as simulate(): KeyboardInterrupt, and the loop ends as interrupted.
    scenario = _core.Scenario.hover()
    scenario.duration = 20000.0
    scenario.log_series = False
    loop = _core.ClosedLoop(scenario)
    timer = threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT))
    start = time.perf_counter()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        loop.run()
    timer.join()
    assert time.perf_counter() - start < 3.0
    assert loop.interrupted and loop.done and 0 < loop.steps < loop.total_steps
    assert loop.steps % 4096 == 0 and loop.log().interrupted
    assert loop.step(10) == 0


def test_simulate_is_closed_loop_run():
    """Exported at the package level too."""
    assert qr.ClosedLoop is _core.ClosedLoop


def test_an_undone_step_also_restores_the_frequency_tracking():
    # position_dob tracking 'signal': the parallel classical DOB, the estimator and the
    # retuned Q advance before mu is formed, so an undone step must restore them too
    scenario = _core.Scenario.hover_drifting()
    scenario.duration = 3.0
    q = scenario.position_dob.q
    q.kind, q.n_bandpass, q.bandwidth, q.fundamental, q.lower_corner_floor = "notch", 5, 20.0, 12.0, 0.0
    scenario.position_dob.q = q
    st = scenario.position_dob.signal_tracking
    st.n_harmonics, st.min_frequency, st.max_frequency, st.initial_frequency = 3, 11.0, 22.0, 12.0
    scenario.position_dob.signal_tracking = st
    scenario.position_dob.tracking = "signal"
    loop = _core.ClosedLoop(scenario)
    controller = _python_pid(scenario.position_control, scenario.dt)
    loop.step(1500, position_controller=controller)
    assert loop.tracking_locked  # the undone step is one with a trusted, retuning tracker
    calls = 0

    def failing(t, estimate, reference):
        nonlocal calls
        calls += 1
        if calls == 4:
            raise ZeroDivisionError("controller bug")
        return controller(t, estimate, reference)

    retunes = loop.position_dob_retunes
    with pytest.raises(ZeroDivisionError):
        loop.step(10, position_controller=failing)
    assert loop.steps == 1503
    loop.step(scenario.steps(), position_controller=controller)
    reference = _core.simulate(scenario)
    log = loop.log()
    np.testing.assert_allclose(log.position, reference.position, rtol=0, atol=1e-9)
    np.testing.assert_allclose(log.fundamental_estimate, reference.fundamental_estimate, rtol=0, atol=1e-9)
    assert np.array_equal(log.status & 8, reference.status & 8)
    assert loop.position_dob_retunes >= retunes
