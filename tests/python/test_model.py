"""The model bindings: construction, errors, pickling, numpy shapes, and the
plant's equilibrium through the Python API (the numerics are tested in C++)."""

import copy
import math
import pickle

import numpy as np
import pytest

import quadrobust as qr


def test_params_keyword_construction_and_repr():
    p = qr.QuadrotorParams(mass=1.3, arm_length=0.2)
    assert p.mass == 1.3 and p.arm_length == 0.2 and p.inertia_zz == 0.15
    r = repr(p)
    assert r.startswith("QuadrotorParams(mass=1.3,") and "arm_length=0.2" in r
    assert eval(r, {"QuadrotorParams": qr.QuadrotorParams}) == p


@pytest.mark.parametrize("field", qr.QuadrotorParams.field_names)
def test_every_params_field_rejects_nan(field):
    with pytest.raises(ValueError, match=rf"QuadrotorParams\.{field} \(nan\)"):
        qr.QuadrotorParams(**{field: math.nan})


@pytest.mark.parametrize("field", ["mass", "inertia_xx", "inertia_yy", "inertia_zz", "arm_length",
                                   "gravity", "thrust_factor", "drag_factor", "rotor_speed_max"])
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_positive_fields_reject_zero_and_negative(field, value):
    with pytest.raises(ValueError, match=rf"QuadrotorParams\.{field} "):
        qr.QuadrotorParams(**{field: value})


@pytest.mark.parametrize("field", ["rotor_inertia", "rotor_speed_min", "motor_time_constant",
                                   "linear_drag"])
def test_nonnegative_fields_reject_negative(field):
    with pytest.raises(ValueError, match=rf"QuadrotorParams\.{field} .*>= 0"):
        qr.QuadrotorParams(**{field: -0.1})


def test_unknown_keyword_is_a_type_error():
    with pytest.raises(TypeError, match="unexpected keyword 'mas'"):
        qr.QuadrotorParams(mas=1.0)


def test_fields_set_later_are_validated_by_components():
    p = qr.QuadrotorParams()
    p.mass = -1.0
    with pytest.raises(ValueError, match=r"QuadrotorParams\.mass \(-1\)"):
        qr.Quadrotor(p)


@pytest.mark.parametrize("obj", [qr.QuadrotorParams(mass=1.2), qr.ParameterError(mass_scale=1.15),
                                 qr.PlantInput(wind_velocity=[1.0, 2.0, 3.0]),
                                 qr.QuadrotorState(position=[1, 2, 3], rotor_speeds=[1, 2, 3, 4])])
def test_pickle_and_copy_round_trip(obj):
    assert pickle.loads(pickle.dumps(obj)) == obj
    assert copy.deepcopy(obj) == obj


def test_parameter_error_applies_thesis_mass_error():
    nominal = qr.QuadrotorParams()
    truth = qr.ParameterError(mass_scale=1.15).apply(nominal)
    assert truth.mass == pytest.approx(1.15 * 1.15)
    assert truth.inertia_xx == nominal.inertia_xx


def test_state_parts_and_array():
    s = qr.QuadrotorState(position=[1, 2, 3], euler=[0.1, 0.2, 0.3])
    x = s.as_array()
    assert x.shape == (16,)
    np.testing.assert_array_equal(x[:3], [1, 2, 3])
    np.testing.assert_array_equal(s.euler, [0.1, 0.2, 0.3])
    assert qr.QuadrotorState.from_array(x) == s
    with pytest.raises(ValueError, match="16"):
        qr.QuadrotorState.from_array(np.zeros(15))
    s.velocity = [0.0, 0.0, -1.0]
    assert s.as_array()[5] == -1.0


def test_mixer_round_trip_and_saturation(params):
    mixer = qr.Mixer(params)
    u = np.array([params.hover_thrust(), 0.2, -0.1, 0.02])
    back = mixer.controls_from_squared_speeds(mixer.squared_speeds_from_controls(u))
    np.testing.assert_allclose(back, u, rtol=0, atol=1e-12)
    out = mixer.allocate([100.0, 0, 0, 0])
    assert out.saturated and list(out.clipped) == [1, 1, 1, 1]
    assert not mixer.allocate(u).saturated


@pytest.mark.parametrize("layout", ["C", "F"])
def test_simulate_hover_accepts_c_and_f_order(plant, layout):
    n = 2000
    controls = np.asarray(np.tile([plant.params.hover_thrust(), 0, 0, 0], (n, 1)), order=layout)
    start = plant.hover_state([0.0, 0.0, 3.0], yaw=0.2)
    out = plant.simulate(start, controls, dt=1e-3, substeps=2)
    assert out["time"].shape == (n + 1,)
    assert out["state"].shape == (n + 1, 16)
    assert out["realised_controls"].shape == (n, 4)
    assert out["clipped"].shape == (n, 4)
    np.testing.assert_allclose(out["state"][-1, :12], start.as_array()[:12], atol=1e-10)


def test_simulate_with_wind_and_disturbance(plant):
    n = 1000
    controls = np.tile([plant.params.hover_thrust(), 0, 0, 0], (n, 1))
    wind = np.tile([2.0, 0.0, 0.0], (n, 1))
    out = plant.simulate(plant.hover_state([0, 0, 3]), controls, 1e-3, wind_velocity=wind)
    assert out["state"][-1, 3] > 0.0  # the wind pushes along +x
    with pytest.raises(ValueError, match="disturbance has 3 rows"):
        plant.simulate(plant.hover_state([0, 0, 3]), controls, 1e-3, disturbance=np.zeros((3, 6)))


def test_simulate_divergence_says_when_and_why(plant):
    controls = np.tile([plant.params.hover_thrust(), 0.0, 0.6, 0.0], (3000, 1))
    with pytest.raises(qr.DivergenceError, match=r"diverged at t = .* pitch"):
        plant.simulate(plant.hover_state([0, 0, 3]), controls, 1e-3)


def test_bad_dt_and_nonfinite_controls_are_value_errors(plant):
    controls = np.zeros((10, 4))
    with pytest.raises(ValueError, match=r"dt \(0\)"):
        plant.simulate(qr.QuadrotorState(), controls, 0.0)
    controls[3, 1] = np.nan
    with pytest.raises(ValueError, match="controls must be finite"):
        plant.simulate(qr.QuadrotorState(), controls, 1e-3)


def test_rotation_helpers(rng):
    e = rng.uniform(-1, 1, 3)
    r = qr.rotation_matrix(e)
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-14)
    np.testing.assert_allclose(qr.body_rate_matrix(e) @ qr.euler_rate_matrix(e), np.eye(3), atol=1e-12)


def test_derivative_at_hover_is_zero(plant):
    s = plant.hover_state([0, 0, 1])
    inp = qr.PlantInput(rotor_speed_command=s.rotor_speeds)
    np.testing.assert_allclose(plant.derivative(s, inp), np.zeros(16), atol=1e-12)


def test_plant_params_are_a_copy_not_a_back_door(plant):
    p = plant.params
    p.mass = -1.0
    assert plant.params.mass == 1.15
