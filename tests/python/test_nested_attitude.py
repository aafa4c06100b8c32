"""The nested attitude controller bindings (eq 6.24-6.31): params construction, validation
and pickling, the read-only output, update / apply_realised_torque / reset, numpy shapes,
and the closed-loop analysis helpers. The numerics are tested in C++ (tests/cpp/nested);
the last tests run a short loop from Python the way a notebook would."""

import copy
import math
import pickle

import numpy as np
import pytest

import quadrobust as qr

DT = 0.001
VECTOR_FIELDS = ["angle_kp", "angle_ki", "angle_kd", "rate_kp", "rate_ki", "accel_kp", "accel_ki",
                 "max_rate_reference", "nominal_inertia"]


def test_defaults_are_the_documented_design():
    p = qr.NestedAttitudeParams()
    p.validate()
    inertia = np.array([0.11, 0.11, 0.15])
    np.testing.assert_array_equal(p.nominal_inertia, inertia)
    np.testing.assert_allclose(p.accel_kp, inertia / 2)
    np.testing.assert_allclose(p.accel_ki, [1.1, 1.1, 0.75])
    np.testing.assert_array_equal(p.rate_kp, [120, 120, 60])
    np.testing.assert_array_equal(p.angle_kp, [10, 10, 5])
    for name in ("angle_ki", "angle_kd", "rate_ki"):
        np.testing.assert_array_equal(getattr(p, name), [0, 0, 0])
    assert p.k_lambda == 1.0 and p.feedforward is True
    np.testing.assert_array_equal(p.max_rate_reference, [3, 3, 1])
    assert qr.NestedAttitudeParams.field_names == (
        "angle_kp", "angle_ki", "angle_kd", "rate_kp", "rate_ki", "accel_kp", "accel_ki", "k_lambda",
        "feedforward", "max_rate_reference", "nominal_inertia")


def test_repr_round_trips_and_params_pickle_and_copy():
    p = qr.NestedAttitudeParams(k_lambda=0.5, feedforward=False, rate_ki=[1, 2, 3])
    assert eval(repr(p), {"NestedAttitudeParams": qr.NestedAttitudeParams}) == p
    assert pickle.loads(pickle.dumps(p)) == p
    assert copy.deepcopy(p) == p and copy.copy(p) == p
    assert p.to_dict()["rate_ki"] == [1.0, 2.0, 3.0]
    assert p != qr.NestedAttitudeParams()


def test_keyword_construction_rejects_unknown_names():
    with pytest.raises(TypeError, match="unexpected keyword 'k_lamda'"):
        qr.NestedAttitudeParams(k_lamda=1.0)


@pytest.mark.parametrize("field", VECTOR_FIELDS)
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_every_vector_field_rejects_non_finite(field, bad):
    with pytest.raises(ValueError, match=rf"NestedAttitudeParams\.{field}\[0\] \({bad}\)"):
        qr.NestedAttitudeParams(**{field: [bad, 1.0, 1.0]})


@pytest.mark.parametrize("bad", [math.nan, math.inf, -0.5])
def test_k_lambda_must_be_finite_and_nonnegative(bad):
    with pytest.raises(ValueError, match=r"NestedAttitudeParams\.k_lambda"):
        qr.NestedAttitudeParams(k_lambda=bad)


@pytest.mark.parametrize("field", VECTOR_FIELDS)
def test_negative_values_are_rejected_naming_the_field(field):
    with pytest.raises(ValueError, match=rf"NestedAttitudeParams\.{field}\[1\] \(-1\)"):
        qr.NestedAttitudeParams(**{field: [1.0, -1.0, 1.0]})


def test_structural_rules():
    with pytest.raises(ValueError, match=r"NestedAttitudeParams\.angle_kp\[2\] \(0\) must be finite and > 0"):
        qr.NestedAttitudeParams(angle_kp=[1, 1, 0])
    with pytest.raises(ValueError, match=r"accel_ki\[0\] \(0\) must be > 0 when accel_kp\[0\] is 0"):
        qr.NestedAttitudeParams(accel_kp=[0, 0.05, 0.05], accel_ki=[0, 1, 1])
    # The sampled acceleration loop: k_lambda accel_kp < nominal_inertia.
    with pytest.raises(ValueError, match=r"NestedAttitudeParams\.k_lambda \(2\) must be < nominal_inertia\[0\]"):
        qr.NestedAttitudeParams(k_lambda=2.0)
    qr.NestedAttitudeParams(k_lambda=0.0, accel_kp=[0, 0, 0])  # pure-integral loop, AF off: fine


def test_params_changed_after_construction_are_validated_by_the_controller():
    p = qr.NestedAttitudeParams()
    p.rate_kp = [120, -1, 60]
    with pytest.raises(ValueError, match=r"NestedAttitudeParams\.rate_kp\[1\] \(-1\)"):
        qr.NestedAttitudeController(p, DT)


@pytest.mark.parametrize("dt", [0.0, -0.01, math.nan])
def test_controller_rejects_bad_dt(dt):
    with pytest.raises(ValueError, match=r"NestedAttitudeController\.dt"):
        qr.NestedAttitudeController(qr.NestedAttitudeParams(), dt)


def test_nyquist_gain_bound_names_dt():
    p = qr.NestedAttitudeParams(accel_kp=[0.055, 0.94 * 0.11, 0.075])
    g = qr.NestedAttitudeController.nyquist_loop_gain(p, DT)
    assert g.shape == (3,) and g[1] > 1.0 > g[0]
    with pytest.raises(ValueError, match=r"NestedAttitudeController\.dt \(0\.001\) must be small enough"):
        qr.NestedAttitudeController(p, DT)
    qr.NestedAttitudeController(p, 1e-4)
    default = qr.NestedAttitudeController.nyquist_loop_gain(qr.NestedAttitudeParams(), DT)
    np.testing.assert_allclose(default[0], (0.055 + 1.1 * DT / 2) * (1 + 2 * 120 * DT / 2) / 0.11)


def _zeros():
    return np.zeros(3)


def test_update_returns_a_read_only_output():
    c = qr.NestedAttitudeController(qr.NestedAttitudeParams(), DT)
    out = c.update(qr.AttitudeReference(angle=[0.1, 0, 0]), _zeros(), _zeros(), _zeros())
    assert isinstance(out, qr.NestedAttitudeOutput)
    for name in ("torque", "rate_reference", "acceleration_reference", "acceleration_error", "error"):
        assert getattr(out, name).shape == (3,)
        with pytest.raises(AttributeError):
            setattr(out, name, _zeros())
    assert out.saturated is False
    # First sample of a 0.1 rad roll step: (1 + k) Kp_L Kp_W Kp e plus the integral sample.
    p = c.params
    e_lambda = 2 * 120 * 10 * 0.1
    assert out.torque[0] == pytest.approx(p.accel_kp[0] * e_lambda + p.accel_ki[0] * DT * e_lambda)
    assert out.rate_reference[0] == pytest.approx(1.0)
    assert "NestedAttitudeOutput(torque=" in repr(out)
    assert "NestedAttitudeController(params=NestedAttitudeParams(" in repr(c)


@pytest.mark.parametrize(
    "shape", [lambda v: np.asarray(v), lambda v: np.asarray(v).reshape(3, 1), lambda v: np.asarray(v).reshape(1, 3),
              lambda v: list(v), lambda v: np.asfortranarray(np.asarray(v).reshape(3, 1))])
def test_update_accepts_any_three_vector_layout(shape):
    ref = qr.AttitudeReference(angle=[0.1, -0.05, 0.2])
    euler, rates, acc = [0.01, 0.02, -0.03], [0.1, 0.2, 0.3], [1.0, -2.0, 3.0]
    expected = qr.NestedAttitudeController(qr.NestedAttitudeParams(), DT).update(ref, euler, rates, acc).torque
    got = qr.NestedAttitudeController(qr.NestedAttitudeParams(), DT).update(
        ref, shape(euler), shape(rates), shape(acc)).torque
    np.testing.assert_array_equal(got, expected)


def test_bad_shapes_raise_naming_the_argument():
    c = qr.NestedAttitudeController(qr.NestedAttitudeParams(), DT)
    with pytest.raises(ValueError, match=r"NestedAttitudeController\.update\.euler_accelerations \(shape \(4,\)\)"):
        c.update(qr.AttitudeReference(), _zeros(), _zeros(), np.zeros(4))
    with pytest.raises(ValueError, match=r"apply_realised_torque\.realised \(shape \(2, 2\)\)"):
        c.apply_realised_torque(np.zeros((2, 2)))


def test_blocked_torque_leaves_the_integrators_unwound_and_reset_clears_them():
    p = qr.NestedAttitudeParams(angle_ki=[10, 10, 5], rate_ki=[600, 600, 300])
    guarded, free = qr.NestedAttitudeController(p, DT), qr.NestedAttitudeController(p, DT)
    ref = qr.AttitudeReference(angle=[0.1, -0.1, 0.05])
    for _ in range(200):  # the rotors deliver nothing; the vehicle does not move
        guarded.update(ref, _zeros(), _zeros(), _zeros())
        guarded.apply_realised_torque(_zeros())
        free.update(ref, _zeros(), _zeros(), _zeros())
    for name in ("angle_integral", "rate_integral", "acceleration_integral"):
        np.testing.assert_array_equal(getattr(guarded, name), _zeros())
        assert np.all(np.abs(getattr(free, name)) > 0)
    free.reset()
    for name in ("angle_integral", "rate_integral", "acceleration_integral"):
        np.testing.assert_array_equal(getattr(free, name), _zeros())


def test_params_property_is_a_copy():
    c = qr.NestedAttitudeController(qr.NestedAttitudeParams(), DT)
    p = c.params
    p.k_lambda = 0.0
    assert c.params.k_lambda == 1.0
    assert c.dt == DT


def test_analysis_helpers_agree_with_the_polynomial():
    c = qr.NestedAttitudeController(qr.NestedAttitudeParams(), DT)
    poly = c.characteristic_polynomial(0)  # ascending coefficients of s^3 D(s)
    assert poly.shape == (6,)
    omega = np.array([0.5, 3.0, 10.0, 40.0])
    s = 1j * omega
    d = np.polynomial.polynomial.polyval(s, poly) / s**3
    np.testing.assert_allclose(c.disturbance_response(0, omega), 1 / d, rtol=1e-12)
    assert c.disturbance_response(0, 0.0) == 0
    np.testing.assert_array_equal(c.reference_response(1, omega), np.ones(4))  # feedforward
    p = c.params
    np.testing.assert_allclose(c.dynamic_stiffness(0, omega), 0.11 + p.k_lambda * (p.accel_kp[0] + p.accel_ki[0] / s))
    roots = np.roots(poly[::-1])
    poles = np.sort_complex(roots[np.abs(roots) > 1e-9])
    print("poles with AF:", np.round(poles, 2))
    np.testing.assert_allclose(poles, [-38.50 - 13.17j, -38.50 + 13.17j, -9.66], atol=0.01)
    with pytest.raises(ValueError, match=r"NestedAttitudeController\.axis \(3\)"):
        c.disturbance_response(3, 1.0)
    with pytest.raises(ValueError, match=r"NestedAttitudeController\.omega \(-1\)"):
        c.reference_response(0, -1.0)


def _roll_disturbance_peak(params, torque=0.5, duration=1.5):
    """Peak |phi| of the nominal model I phi'' = U + d under a roll torque step, 1 kHz loop."""
    c = qr.NestedAttitudeController(params, DT)
    inertia = np.asarray(params.nominal_inertia)
    d = np.array([torque, 0.0, 0.0])
    angle, rate, acc = _zeros(), _zeros(), d / inertia
    ref = qr.AttitudeReference()
    peak = 0.0
    for _ in range(int(duration / DT)):
        u = c.update(ref, angle, rate, acc).torque
        acc = (u + d) / inertia  # held over the step: exact ZOH integration
        angle = angle + DT * rate + 0.5 * DT**2 * acc
        rate = rate + DT * acc
        peak = max(peak, abs(angle[0]))
    return peak, abs(angle[0])


def test_acceleration_feedback_stiffens_the_roll_axis():
    with_af, final_af = _roll_disturbance_peak(qr.NestedAttitudeParams())
    without, final_no = _roll_disturbance_peak(qr.NestedAttitudeParams(k_lambda=0.0))
    print(f"0.5 N m roll step: peak {math.degrees(with_af):.4f} deg with AF, "
          f"{math.degrees(without):.4f} deg without, ratio {without / with_af:.2f}")
    assert with_af < 0.6 * without
    assert final_af < 1e-4 * with_af and final_no < 1e-3 * without  # the integral removes it
