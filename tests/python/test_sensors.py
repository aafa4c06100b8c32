"""Binding surface of the sensors area: IMU and position sensor.

The numerics (noise levels, random walks, wrapping) are tested in
tests/cpp/sensors; here: shapes, keywords, repr, pickling, errors, the at-rest
accelerometer reading through the Python API, and reproducibility.
"""

import copy
import math
import pickle

import numpy as np
import pytest

import quadrobust as qr

N_REST = 20000


@pytest.fixture(scope="module")
def hover():
    """Hover state of the default plant and its state derivative (a_world = 0)."""
    plant = qr.Quadrotor(qr.QuadrotorParams())
    state = plant.hover_state([0.5, -1.0, 2.0])
    deriv = plant.derivative(state, qr.PlantInput(rotor_speed_command=state.rotor_speeds))
    return plant, state, np.asarray(deriv)


def tiled(state, deriv, n):
    return np.tile(state.as_array(), (n, 1)), np.tile(deriv, (n, 1))


# ---- parameters ----------------------------------------------------------------


def test_imu_params_keyword_construction_and_repr():
    p = qr.ImuParams(gyro_noise_density=1e-4, accel_bias=[0.1, -0.2, 0.3], gravity=9.81)
    assert p.gyro_noise_density == 1e-4
    np.testing.assert_array_equal(p.accel_bias, [0.1, -0.2, 0.3])
    assert p.gravity == 9.81
    assert qr.ImuParams().gravity == qr.QuadrotorParams().gravity
    text = repr(p)
    assert text.startswith("ImuParams(")
    assert "gyro_noise_density=0.0001" in text and "accel_bias=[0.1, -0.2, 0.3]" in text
    assert eval(text, {"ImuParams": qr.ImuParams}) == p
    assert set(qr.ImuParams.field_names) == set(p.to_dict())
    with pytest.raises(TypeError, match="gyro_noise"):
        qr.ImuParams(gyro_noise=1.0)


def test_position_sensor_params_keyword_construction_and_repr():
    p = qr.PositionSensorParams(noise_std=[0.01, 0.02, 0.03], bias=[0.0, 0.0, 0.1])
    np.testing.assert_array_equal(p.noise_std, [0.01, 0.02, 0.03])
    assert repr(p) == "PositionSensorParams(noise_std=[0.01, 0.02, 0.03], bias=[0.0, 0.0, 0.1])"
    assert eval(repr(p), {"PositionSensorParams": qr.PositionSensorParams}) == p


@pytest.mark.parametrize(
    "params",
    [
        qr.ImuParams(yaw_bias=0.2, mag_bias=[1e-3, 0.0, -2e-3], accel_bias_random_walk=0.0),
        qr.PositionSensorParams(noise_std=[0.1, 0.2, 0.3]),
    ],
    ids=["ImuParams", "PositionSensorParams"],
)
def test_params_pickle_and_copy_round_trip(params):
    again = pickle.loads(pickle.dumps(params))
    assert again == params and type(again) is type(params)
    assert copy.deepcopy(params) == params


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("accel_noise_density", -1.0, r"ImuParams\.accel_noise_density \(-1\) must be finite and >= 0"),
        ("accel_bias_random_walk", math.nan, r"ImuParams\.accel_bias_random_walk \(nan\)"),
        ("gyro_noise_density", -1e-4, r"ImuParams\.gyro_noise_density \(-0\.0001\)"),
        ("gyro_bias_random_walk", math.inf, r"ImuParams\.gyro_bias_random_walk \(inf\)"),
        ("mag_noise_density", -1.0, r"ImuParams\.mag_noise_density \(-1\)"),
        ("yaw_noise_std", -0.1, r"ImuParams\.yaw_noise_std \(-0\.1\)"),
        ("yaw_bias", math.nan, r"ImuParams\.yaw_bias \(nan\)"),
        ("gravity", 0.0, r"ImuParams\.gravity \(0\) must be finite and > 0"),
        ("accel_bias", [0.0, math.nan, 0.0], r"ImuParams\.accel_bias\[1\] \(nan\)"),
        ("gyro_bias", [math.inf, 0.0, 0.0], r"ImuParams\.gyro_bias\[0\] \(inf\)"),
        ("magnetic_field", [0.0, 0.0, math.nan], r"ImuParams\.magnetic_field\[2\] \(nan\)"),
        ("mag_bias", [math.nan, 0.0, 0.0], r"ImuParams\.mag_bias\[0\] \(nan\)"),
    ],
)
def test_imu_params_bad_value_raises_value_error_naming_field(field, value, message):
    with pytest.raises(ValueError, match=message):
        qr.ImuParams(**{field: value})
    p = qr.ImuParams()
    setattr(p, field, value)  # attribute assignment is not validated ...
    with pytest.raises(ValueError, match=message):
        p.validate()  # ... validate() and the Imu constructor are
    with pytest.raises(ValueError, match=message):
        qr.Imu(params=p, dt=0.001)


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("noise_std", [-0.01, 0.01, 0.01], r"PositionSensorParams\.noise_std\[0\] \(-0\.01\) must be finite and >= 0"),
        ("noise_std", [0.01, 0.01, math.nan], r"PositionSensorParams\.noise_std\[2\] \(nan\)"),
        ("bias", [0.0, math.inf, 0.0], r"PositionSensorParams\.bias\[1\] \(inf\)"),
    ],
)
def test_position_params_bad_value_raises_value_error_naming_field(field, value, message):
    with pytest.raises(ValueError, match=message):
        qr.PositionSensorParams(**{field: value})
    p = qr.PositionSensorParams()
    setattr(p, field, value)
    with pytest.raises(ValueError, match=message):
        qr.PositionSensor(params=p)


@pytest.mark.parametrize("dt", [0.0, -0.01, math.nan])
def test_imu_rejects_bad_sample_period(dt):
    with pytest.raises(ValueError, match=r"Imu\.dt"):
        qr.Imu(params=qr.ImuParams(), dt=dt)


# ---- Imu -----------------------------------------------------------------------


def test_imu_keyword_construction_and_properties():
    p = qr.ImuParams(gyro_bias=[0.01, 0.0, 0.0], accel_bias=[0.0, 0.2, 0.0])
    imu = qr.Imu(params=p, dt=0.004, seed=3)
    assert imu.dt == 0.004 and imu.params == p
    np.testing.assert_array_equal(imu.gyro_bias, p.gyro_bias)
    np.testing.assert_array_equal(imu.accel_bias, p.accel_bias)
    assert imu.sample_count == 0
    assert imu.accel_noise_std == pytest.approx(p.accel_noise_density / math.sqrt(0.004), rel=1e-15)
    assert imu.gyro_noise_std == pytest.approx(p.gyro_noise_density / math.sqrt(0.004), rel=1e-15)
    assert imu.mag_noise_std == pytest.approx(p.mag_noise_density / math.sqrt(0.004), rel=1e-15)
    # params is a copy: writing to it cannot bypass validation or desynchronise the noise levels
    imu.params.gravity = -5.0
    imu.params.gyro_noise_density = 1.0
    assert imu.params == p
    sensor = qr.PositionSensor(params=qr.PositionSensorParams())
    sensor.params.noise_std = [-1.0, 0.0, 0.0]
    assert sensor.params == qr.PositionSensorParams()


def test_single_sample_measurement_is_readonly_with_repr(hover):
    _, state, deriv = hover
    imu = qr.Imu(params=qr.ImuParams(), dt=0.001, seed=1)
    m = imu.sample(state, deriv)
    assert m.accel.shape == (3,) and m.gyro.shape == (3,) and m.mag.shape == (3,)
    assert isinstance(m.yaw, float) and -math.pi < m.yaw <= math.pi
    assert repr(m).startswith("ImuMeasurement(accel=[") and "yaw=" in repr(m)
    with pytest.raises(AttributeError):
        m.yaw = 0.0
    assert imu.sample_count == 1
    again = pickle.loads(pickle.dumps(m))
    assert repr(again) == repr(m)
    built = qr.ImuMeasurement(accel=m.accel, gyro=m.gyro, mag=m.mag, yaw=m.yaw)
    assert repr(built) == repr(m)
    with pytest.raises(ValueError, match="16"):
        imu.sample(state, deriv[:15])


def test_sample_series_shapes_and_kept_apart_truth(hover):
    _, state, deriv = hover
    n = 37
    imu = qr.Imu(params=qr.ImuParams(), dt=0.001, seed=2)
    out = imu.sample_series(*tiled(state, deriv, n))
    assert set(out) == {"accel", "gyro", "mag", "yaw", "true_accel_bias", "true_gyro_bias"}
    for key in ("accel", "gyro", "mag", "true_accel_bias", "true_gyro_bias"):
        assert out[key].shape == (n, 3), key
        assert out[key].dtype == np.float64
    assert out["yaw"].shape == (n,)
    # the bias in the last sample is what the properties report
    np.testing.assert_array_equal(out["true_accel_bias"][-1], imu.accel_bias)
    np.testing.assert_array_equal(out["true_gyro_bias"][-1], imu.gyro_bias)
    assert imu.sample_count == n
    # the properties are snapshots, not views that move with later samples
    before = imu.gyro_bias
    imu.sample(state, deriv)
    assert not np.array_equal(before, imu.gyro_bias)
    np.testing.assert_array_equal(before, out["true_gyro_bias"][-1])
    # the truth passed in is untouched
    np.testing.assert_array_equal(state.as_array(), hover[1].as_array())


def test_sample_series_accepts_any_memory_layout(hover):
    _, state, deriv = hover
    states, derivs = tiled(state, deriv, 64)
    states[:, 9:12] = np.linspace(-1.0, 1.0, 64 * 3).reshape(64, 3)  # varying body rates
    ref = qr.Imu(params=qr.ImuParams(), dt=0.001, seed=9).sample_series(states, derivs)
    fortran = qr.Imu(params=qr.ImuParams(), dt=0.001, seed=9).sample_series(
        np.asfortranarray(states), np.asfortranarray(derivs)
    )
    wide_s = np.zeros((64, 32))
    wide_s[:, ::2] = states
    wide_d = np.zeros((64, 32))
    wide_d[:, ::2] = derivs
    strided = qr.Imu(params=qr.ImuParams(), dt=0.001, seed=9).sample_series(wide_s[:, ::2], wide_d[:, ::2])
    for key in ref:
        np.testing.assert_array_equal(fortran[key], ref[key], err_msg=key)
        np.testing.assert_array_equal(strided[key], ref[key], err_msg=key)


def test_sample_series_rejects_bad_shapes(hover):
    _, state, deriv = hover
    states, derivs = tiled(state, deriv, 10)
    imu = qr.Imu(params=qr.ImuParams(), dt=0.001)
    with pytest.raises(ValueError, match=r"states has shape \(10, 15\)"):
        imu.sample_series(states[:, :15], derivs)
    with pytest.raises(ValueError, match="rows"):
        imu.sample_series(states, derivs[:9])
    with pytest.raises(ValueError, match="state_derivatives"):
        imu.sample_series(states, derivs[:, :12])
    assert imu.sample_count == 0


def test_at_rest_accelerometer_reads_plus_g_on_body_z(hover):
    plant, state, deriv = hover
    assert np.abs(deriv[3:6]).max() < 1e-9  # the plant is in equilibrium
    params = qr.ImuParams(accel_bias_random_walk=0.0, gravity=plant.params.gravity)
    imu = qr.Imu(params=params, dt=0.001, seed=12)
    accel = imu.sample_series(*tiled(state, deriv, N_REST))["accel"]
    tol = 4.0 * imu.accel_noise_std / math.sqrt(N_REST)  # four standard errors
    np.testing.assert_allclose(accel.mean(axis=0), [0.0, 0.0, plant.params.gravity], rtol=0, atol=tol)


def test_same_seed_identical_different_seed_differs_reset_restarts(hover):
    _, state, deriv = hover
    states, derivs = tiled(state, deriv, 500)
    a = qr.Imu(params=qr.ImuParams(), dt=0.001, seed=77).sample_series(states, derivs)
    imu_b = qr.Imu(params=qr.ImuParams(), dt=0.001, seed=77)
    b = imu_b.sample_series(states, derivs)
    c = qr.Imu(params=qr.ImuParams(), dt=0.001, seed=78).sample_series(states, derivs)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
        assert not np.array_equal(a[key], c[key]), key
    imu_b.reset(seed=77)
    assert imu_b.sample_count == 0
    again = imu_b.sample_series(states, derivs)
    for key in a:
        np.testing.assert_array_equal(again[key], a[key], err_msg=key)


# ---- PositionSensor --------------------------------------------------------------


def test_position_sensor_surface(hover):
    _, state, _ = hover
    params = qr.PositionSensorParams(noise_std=[0.01, 0.01, 0.02], bias=[0.1, 0.0, -0.1])
    sensor = qr.PositionSensor(params=params, seed=4)
    np.testing.assert_array_equal(sensor.bias, params.bias)
    assert sensor.params == params
    single = sensor.sample(state)
    assert single.shape == (3,)
    states = np.tile(state.as_array(), (300, 1))
    series = sensor.sample_series(states)
    assert series.shape == (300, 3) and series.dtype == np.float64
    sensor.reset(seed=4)
    np.testing.assert_array_equal(sensor.sample(state), single)
    same = qr.PositionSensor(params=params, seed=4).sample_series(states)
    other = qr.PositionSensor(params=params, seed=5).sample_series(states)
    np.testing.assert_array_equal(same, qr.PositionSensor(params=params, seed=4).sample_series(states))
    assert not np.array_equal(same, other)
    np.testing.assert_array_equal(
        qr.PositionSensor(params=params, seed=4).sample_series(np.asfortranarray(states)), same
    )
    with pytest.raises(ValueError, match=r"\(300, 3\)"):
        sensor.sample_series(states[:, :3])


# ---- docstrings --------------------------------------------------------------------


@pytest.mark.parametrize(
    "cls", [qr.ImuParams, qr.PositionSensorParams, qr.ImuMeasurement, qr.Imu, qr.PositionSensor]
)
def test_every_public_member_has_a_docstring(cls):
    assert cls.__doc__ and cls.__doc__.strip()
    missing = []
    for name, member in vars(cls).items():
        if name.startswith("_") and name != "__init__":
            continue
        if name == "field_names":
            continue  # a plain tuple of names added by ParamsClass
        doc = getattr(member, "__doc__", None) or ""
        if isinstance(member, property):
            body = doc.strip()
        else:
            # pybind11 puts the signature first; the docstring follows it
            body = "\n".join(line for line in doc.splitlines() if "(self" not in line).strip()
        if not body:
            missing.append(name)
    assert not missing, f"{cls.__name__} members without a docstring: {missing}"
