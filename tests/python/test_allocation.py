"""The attitude-allocator bindings (thesis ch. 5): params construction, validation,
pickling and the string enum; allocate / allocate_many / analytical / reset, numpy
shapes, the fallback on non-finite input, and the bounds as seen from Python. The
numerics (closed form, SLSQP vs fast agreement, yaw drift) are tested in C++
(tests/cpp/allocation)."""

import copy
import math
import pickle

import numpy as np
import pytest

import quadrobust as qr

P = qr.AttitudeAllocatorParams
VECTOR_FIELDS = {"lower", "upper", "rate_limit"}
METHODS = ["analytical", "slsqp", "fast"]


def test_defaults_are_documented_and_round_trip():
    p = P()
    p.validate()
    assert p.method == qr.AllocationMethod.slsqp
    np.testing.assert_allclose(p.lower, [-math.radians(30), -math.radians(30), -math.pi, 0.0])
    np.testing.assert_allclose(p.upper, [math.radians(30), math.radians(30), math.pi, 36.0])
    np.testing.assert_array_equal(p.rate_limit, [3.0, 3.0, 1.0, 200.0])
    assert p.yaw_weight == 50.0
    assert p.min_vertical_acceleration == pytest.approx(0.3 * p.gravity)
    again = pickle.loads(pickle.dumps(P(method="fast", yaw_weight=2.0)))
    assert again == P(method="fast", yaw_weight=2.0)
    assert copy.deepcopy(again) == again
    assert again.to_dict()["yaw_weight"] == 2.0


def test_method_is_a_string_enum():
    p = P(method="analytical")
    assert p.method == qr.AllocationMethod.analytical
    p.method = "fast"
    assert p.method == qr.AllocationMethod.fast
    p.method = qr.AllocationMethod.slsqp
    assert p.method == qr.AllocationMethod.slsqp
    with pytest.raises(ValueError, match="AllocationMethod \\('sqp'\\) must be one of 'analytical', 'slsqp', 'fast'"):
        p.method = "sqp"
    assert qr.AllocationMethod("fast") == qr.AllocationMethod.fast


def test_warm_start_is_a_string_enum():
    p = P()
    assert p.warm_start == qr.AllocationStart.previous_or_closed_form
    p.warm_start = "previous"
    assert p.warm_start == qr.AllocationStart.previous
    assert pickle.loads(pickle.dumps(p)).warm_start == qr.AllocationStart.previous
    with pytest.raises(ValueError, match="AllocationStart \\('closed_form'\\) must be one of 'previous', "):
        p.warm_start = "closed_form"
    assert p.exact_fit_cost() == pytest.approx(0.5 * (p.tolerance / p.nominal_mass) ** 2)


@pytest.mark.parametrize("method", ["slsqp", "fast"])
def test_both_warm_starts_reach_the_same_solutions(method):
    # A noisy helix-like command sequence with a burst that saturates the rate box: the
    # closed-form start changes the work done, not the answer.
    rng = np.random.default_rng(8)
    t = np.arange(0.0, 3.0, 0.001)
    mu = np.column_stack([-0.5 * np.cos(0.5 * t), -0.5 * np.sin(0.5 * t), np.zeros_like(t)])
    mu += np.cumsum(rng.normal(0.0, 0.01, mu.shape), axis=0)
    mu[1500:1700] += rng.normal(0.0, 3.0, (200, 3))
    out = {}
    for start in ("previous", "previous_or_closed_form"):
        out[start] = qr.AttitudeAllocator(P(method=method, warm_start=start), 0.001).allocate_many(mu, 0.05)
        assert np.all(out[start]["converged"]) and not np.any(out[start]["fell_back"])
    a, b = out["previous"], out["previous_or_closed_form"]
    np.testing.assert_allclose(a["z"], b["z"], atol=1e-7)
    print(f"{method}: mean iterations from z_prev {a['iterations'].mean():.2f}, "
          f"from the better start {b['iterations'].mean():.2f}")
    assert b["iterations"].mean() < 0.5 * a["iterations"].mean()
    assert np.all(b["bound_active"][1500:1700])  # the burst did make the optimisers work


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"lower": [0.6, -0.5, -3.0, 0.0]}, r"AttitudeAllocatorParams\.lower\[0\] \(0\.6\) must be <= upper\[0\]"),
        ({"upper": [0.5, 0.5, 3.0, -1.0]}, r"AttitudeAllocatorParams\.lower\[3\] \(0\) must be <= upper\[3\] \(-1\)"),
        ({"rate_limit": [3.0, -3.0, 1.0, 200.0]}, r"AttitudeAllocatorParams\.rate_limit\[1\] \(-3\)"),
        ({"yaw_weight": -1.0}, r"AttitudeAllocatorParams\.yaw_weight \(-1\)"),
        ({"nominal_mass": 0.0}, r"AttitudeAllocatorParams\.nominal_mass \(0\)"),
        ({"nominal_mass": -1.0}, r"AttitudeAllocatorParams\.nominal_mass \(-1\)"),
        ({"gravity": 0.0}, r"AttitudeAllocatorParams\.gravity \(0\)"),
        ({"min_vertical_acceleration": 10.0}, r"AttitudeAllocatorParams\.min_vertical_acceleration \(10\)"),
        ({"max_iterations": 0}, r"AttitudeAllocatorParams\.max_iterations \(0\)"),
        ({"tolerance": 0.0}, r"AttitudeAllocatorParams\.tolerance \(0\)"),
        ({"upper": [2.0, 0.5, 3.0, 36.0]}, r"AttitudeAllocatorParams\.upper\[0\] \(2\) must be <= pi/2"),
        ({"lower": [-0.5, -0.5, -3.0, -1.0]}, r"AttitudeAllocatorParams\.lower\[3\] \(-1\) must be >= 0"),
    ],
)
def test_bad_params_raise_value_error_naming_the_field(kwargs, message):
    with pytest.raises(ValueError, match=message):
        P(**kwargs)


@pytest.mark.parametrize("field", [f for f in P.field_names if f not in ("method", "warm_start", "max_iterations")])
def test_every_float_field_rejects_nan(field):
    value = [math.nan] * 4 if field in VECTOR_FIELDS else math.nan
    index = r"\[0\]" if field in VECTOR_FIELDS else ""
    with pytest.raises(ValueError, match=rf"AttitudeAllocatorParams\.{field}{index} \(nan\)"):
        P(**{field: value})


def test_constructor_checks_dt_and_unknown_keywords():
    with pytest.raises(ValueError, match=r"AttitudeAllocator\.dt \(0\)"):
        qr.AttitudeAllocator(P(), 0.0)
    with pytest.raises(TypeError, match="unexpected keyword 'yaw_wieght'"):
        P(yaw_wieght=1.0)


@pytest.mark.parametrize("method", METHODS)
def test_allocate_accepts_array_likes_and_returns_numpy(method):
    a = qr.AttitudeAllocator(P(method=method), 0.01)
    for mu in ([0.5, -0.2, 0.1], np.array([[0.5], [-0.2], [0.1]]), np.array([[0.5, -0.2, 0.1]]),
               np.asfortranarray(np.array([[0.5, -0.2, 0.1]]))):
        r = a.allocate(mu, 0.05)
        assert isinstance(r.z, np.ndarray) and r.z.shape == (4,)
        assert r.mu_applied.shape == (3,)
        np.testing.assert_allclose(r.mu_applied, qr.allocation_output(r.z), atol=1e-12)
        assert not r.fell_back
    with pytest.raises(ValueError, match=r"AttitudeAllocator\.allocate\.mu \(shape \(4,\)\) must have 3 entries"):
        a.allocate([1.0, 2.0, 3.0, 4.0], 0.0)
    assert "AllocationResult(z=[" in repr(r)
    assert a.solve_count == 4


@pytest.mark.parametrize("method", METHODS)
def test_bounds_and_rate_limits_hold_for_infeasible_commands(method):
    p = P(method=method)
    dt = 0.005
    a = qr.AttitudeAllocator(p, dt)
    rng = np.random.default_rng(4)
    mu = np.concatenate([
        rng.normal(0.0, 2.0, (200, 3)),
        np.tile([0.0, 0.0, -20.0], (200, 1)),            # falls faster than gravity
        np.tile([500.0, -300.0, 0.0], (200, 1)),         # far beyond the tilt bound
        np.tile([0.0, 0.0, 50.0], (200, 1)),             # beyond the thrust bound
    ])
    out = a.allocate_many(mu, 0.1)
    z = out["z"]
    assert z.shape == (800, 4) and out["mu_applied"].shape == (800, 3)
    assert np.all(np.isfinite(z))
    slack = 1e-12 * (1 + np.abs(z))
    assert np.all(z >= np.asarray(p.lower) - slack) and np.all(z <= np.asarray(p.upper) + slack)
    steps = np.abs(np.diff(np.vstack([a.hover_solution(), z]), axis=0))
    assert np.all(steps <= np.asarray(p.rate_limit) * dt + slack)
    assert np.max(np.abs(z[:, :2])) == pytest.approx(math.radians(30))  # the tilt bound is reached
    assert z[-1, 3] == pytest.approx(36.0)
    assert np.all(out["bound_active"][400:])
    if method != "analytical":  # it floors mu_Z + g instead of shedding all thrust
        assert z[399, 3] == 0.0 and np.all(out["bound_active"][200:400])
    assert not np.any(out["fell_back"])
    print(f"{method}: mean iterations {out['iterations'].mean():.2f}, converged {out['converged'].mean():.3f}")


def test_methods_agree_on_a_reachable_command():
    # From a warm start next to the optimum, every method finds the closed form.
    z = {}
    for method in METHODS:
        a = qr.AttitudeAllocator(P(method=method), 1.0)  # wide rate box
        r = a.allocate([1.0, -0.5, 0.3], 0.2)
        assert r.converged and not r.bound_active
        np.testing.assert_allclose(r.mu_applied, [1.0, -0.5, 0.3], atol=1e-9)
        z[method] = r.z
    np.testing.assert_allclose(z["slsqp"], z["fast"], atol=1e-9)
    np.testing.assert_allclose(z["analytical"], z["fast"], atol=1e-9)
    assert z["fast"][2] == pytest.approx(0.2)


@pytest.mark.parametrize("method", METHODS)
def test_nan_command_gives_the_held_bounded_analytical_solution(method):
    a = qr.AttitudeAllocator(P(method=method), 0.001)
    a.allocate([1.0, 0.0, 0.0], 0.0)
    held = a.previous
    expected = a.analytical([math.nan, 0.0, 0.0], 0.0)
    r = a.allocate([math.nan, 0.0, 0.0], 0.0)
    assert r.fell_back and not r.converged
    np.testing.assert_array_equal(r.z, expected.z)
    np.testing.assert_array_equal(r.z, held)
    assert np.all(np.isfinite(r.mu_applied)) and math.isnan(r.cost)
    assert r.solver_code == (-5 if method == "slsqp" else qr.AllocationResult.NON_FINITE_INPUT)
    assert a.fallback_count == 1
    assert not a.allocate([1.0, 0.0, 0.0], 0.0).fell_back  # recovers


def test_reset_validates_and_counters_survive():
    a = qr.AttitudeAllocator(P(method="fast"), 0.01)
    a.allocate([0.0, 0.0, 0.0], 0.0)
    a.reset([0.1, -0.1, 1.0, 20.0])
    np.testing.assert_array_equal(a.previous, [0.1, -0.1, 1.0, 20.0])
    np.testing.assert_allclose(a.box_upper(), [0.13, -0.07, 1.01, 22.0])
    with pytest.raises(ValueError, match=r"AttitudeAllocator\.reset\.z0\[1\] \(0\.9\) must lie within"):
        a.reset([0.0, 0.9, 0.0, 10.0])
    with pytest.raises(ValueError, match=r"AttitudeAllocator\.reset\.z0 \(shape \(3,\)\)"):
        a.reset([0.0, 0.0, 0.0])
    a.reset()
    np.testing.assert_allclose(a.previous, [0.0, 0.0, 0.0, 1.15 * 9.8])
    assert a.solve_count == 1


def test_allocate_many_matches_allocate_and_checks_shapes():
    mu = np.random.default_rng(1).normal(0.0, 1.0, (50, 3))
    yaw = np.linspace(0.0, 0.1, 50)
    one = qr.AttitudeAllocator(P(method="fast"), 0.002)
    many = copy.copy(one)
    z_loop = np.array([one.allocate(m, y).z for m, y in zip(mu, yaw)])
    out = many.allocate_many(mu, yaw)
    np.testing.assert_array_equal(out["z"], z_loop)
    assert out["converged"].dtype == bool and out["solver_code"].dtype.kind == "i"
    with pytest.raises(ValueError, match=r"allocate_many\.mu \(shape \(50,\)\) must have shape \(N, 3\)"):
        many.allocate_many(mu[:, 0], 0.0)
    with pytest.raises(ValueError, match=r"allocate_many\.yaw_reference \(shape \(3,\)\)"):
        many.allocate_many(mu, [0.0, 0.1, 0.2])


def test_yaw_drifts_without_the_yaw_term():
    # The thesis's cost (yaw_weight = 0): a rotating feasible command is followed exactly,
    # but yaw wanders away from its reference; with the default weight it stays.
    t = np.arange(0.0, 10.0, 0.001)
    mu = np.column_stack([3 * np.cos(0.5 * t), 3 * np.sin(0.5 * t), np.zeros_like(t)])
    drift = {}
    for w in (0.0, 50.0):
        p = P(method="fast", yaw_weight=w, warm_start="previous")  # the thesis's warm start
        out = qr.AttitudeAllocator(p, 0.001).allocate_many(mu, 0.0)
        assert np.max(np.abs(out["mu_applied"][1000:] - mu[1000:])) < 1e-6
        drift[w] = np.max(np.abs(out["z"][:, 2]))
    print(f"max |psi - psi_ref|: w = 0: {drift[0.0]:.3f} rad, w = 50: {drift[50.0]:.2e} rad")
    assert drift[0.0] > 1.0 and drift[50.0] < 2e-3


def test_model_helpers():
    z = np.array([0.1, -0.2, 0.3, 12.0])
    b = qr.allocation_output(z)
    r = qr.rotation_matrix(z[:3]) if hasattr(qr, "rotation_matrix") else None
    if r is not None:
        np.testing.assert_allclose(b, r[:, 2] * 12.0 / 1.15 - [0, 0, 9.8], atol=1e-12)
    j = qr.allocation_jacobian(z)
    assert j.shape == (3, 4)
    h = 1e-6
    numeric = (qr.allocation_output(z + [0, 0, 0, h]) - qr.allocation_output(z - [0, 0, 0, h])) / (2 * h)
    np.testing.assert_allclose(j[:, 3], numeric, atol=1e-8)
