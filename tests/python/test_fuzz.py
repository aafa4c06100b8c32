"""Fuzz: scenarios built from the presets with a few fields set to ordinary or hostile
values (0, negative, NaN, inf, 1e-300, 1e300, huge integers, wrong types).

Whatever is generated:
  - nothing crashes or hangs;
  - every refusal is a ValueError (TypeError for a wrong Python type at assignment)
    with a non-empty message, or quadrobust.DivergenceError;
  - every accepted scenario flies to its end, or stops with ``log.diverged`` and a
    reason in ``log.message``; a run that did not diverge logs a finite state.

Reproducible: a fixed number of examples, derandomised (the examples depend only on this
file), no example database. Runs are kept short: the duration is set after the mutations
(unless a mutation set it), and a scenario of more than MAX_STEPS steps (or MAX_RK4_STEPS
RK4 steps) is only validated.
For a longer search: QUADROBUST_FUZZ_EXAMPLES=20000 QUADROBUST_FUZZ_SEED=<n> pytest ...
"""

import math
import os
import re

import numpy as np
from hypothesis import HealthCheck, Phase, given, seed, settings
from hypothesis import strategies as st

import quadrobust as qr

PRESETS = {"hover": qr.Scenario.hover, "helix": qr.Scenario.helix, "helix_af": qr.Scenario.helix_af,
           "figure_eight": qr.Scenario.figure_eight}
MAX_STEPS = 1000
MAX_RK4_STEPS = 20000  # steps x substeps: a mutated substeps must not make a case slow
DURATIONS = (0.05, 0.1, 0.2, 0.3)

HOSTILE = (
    0, 0.0, -1, -1.0, 1e-300, -1e-300, 1e300, -1e300, math.nan, math.inf, -math.inf,
    2**31 - 1, 2**31, 2**63, -(2**63) - 1, 10**6, "x", None, [], True,
)
FACTORS = (0.0, 0.01, 0.1, 0.5, 0.9, 1.1, 1.5, 2.0, 10.0, 100.0, 1e4, -1.0)


def _is_params(value):
    return hasattr(type(value), "field_names")


def _is_enum(value):
    return hasattr(type(value), "__members__")


def leaf_paths(obj, prefix=""):
    """Dotted paths of every settable leaf below obj (params objects are walked)."""
    paths = []
    for name in type(obj).field_names:
        value = getattr(obj, name)
        path = prefix + name
        if name == "periodic":
            paths.append(path)
            paths += [f"{path}.offset", f"{path}.gains"]
            for k, series in enumerate(value.series):
                paths += [f"{path}.series[{k}].{f}" for f in ("fundamental", "amplitudes", "phases")]
        elif _is_params(value):
            paths += leaf_paths(value, path + ".")
        else:
            paths.append(path)
    return paths


PATHS = {name: sorted(leaf_paths(make())) for name, make in PRESETS.items()}


def get_path(obj, path):
    for token in path.split("."):
        match = re.fullmatch(r"(\w+)\[(\d+)\]", token)
        obj = getattr(obj, match.group(1))[int(match.group(2))] if match else getattr(obj, token)
    return obj


def set_path(scenario, path, value):
    """Applies one mutation. value is ("set", v) or ("entry", i, v) for one vector entry."""
    if path.startswith("periodic."):
        _set_periodic(scenario, path[len("periodic."):], value)
        return
    *parents, name = path.split(".")
    obj = scenario
    for token in parents:
        obj = getattr(obj, token)
    if value[0] == "entry":
        vector = np.array(getattr(obj, name), dtype=float)
        if vector.size == 0:  # an empty list (a Q filter's coefficients): give it one entry
            vector = np.array([value[2]], dtype=float)
        else:
            vector[value[1]] = value[2]
        setattr(obj, name, vector)
    else:
        setattr(obj, name, value[1])


def _set_periodic(scenario, rest, value):
    pd = scenario.periodic
    series, gains, offset = list(pd.series), np.array(pd.gains), np.array(pd.offset)
    new = value[1] if value[0] == "set" else None
    if rest == "offset":
        offset = _entry(offset, value)
    elif rest == "gains":
        gains = _entry(gains.reshape(-1), value).reshape(gains.shape) if value[0] == "entry" else new
    else:
        k, field = re.fullmatch(r"series\[(\d+)\]\.(\w+)", rest).groups()
        item = series[int(k)]
        current = getattr(item, field)
        setattr(item, field, _entry(np.array(current, dtype=float), value).tolist()
                if value[0] == "entry" else new)
        series[int(k)] = item
    scenario.periodic = qr.PeriodicDisturbance(series, gains=gains, offset=offset)


def _entry(array, value):
    if value[0] != "entry":
        return value[1]
    out = np.array(array, dtype=float)
    if out.size:
        out.reshape(-1)[value[1] % out.size] = value[2]
    return out


def _scalar(current):
    """Values for a scalar leaf: ordinary ones near the current value, or hostile ones."""
    hostile = st.sampled_from(HOSTILE)
    if isinstance(current, bool):
        ordinary = st.booleans()
    elif _is_enum(current):
        members = list(type(current).__members__)
        ordinary = st.sampled_from([getattr(type(current), m) for m in members] + members)
    elif isinstance(current, str):
        ordinary = st.sampled_from(["thesis", "notch", "binomial", "lowpass", ""])
    elif isinstance(current, int):
        ordinary = st.integers(-2, 12) | st.sampled_from([2 * current, current + 1, 100, 1000, 10**5])
    else:
        ordinary = st.sampled_from([current * f for f in FACTORS]) | st.floats(-1e3, 1e3)
    return st.one_of(ordinary, hostile)


def values_for(current):
    """("set", v) or ("entry", i, v) mutations suited to the current value's type."""
    if isinstance(current, (np.ndarray, list)):
        array = np.array(current, dtype=float)
        size = max(array.size, 1)
        first = float(array.reshape(-1)[0]) if array.size else 1.0
        entry = st.tuples(st.just("entry"), st.integers(0, size - 1), _scalar(first))
        whole = st.sampled_from([array * f for f in FACTORS]
                                + [np.full(array.shape, h) for h in (0.0, -1.0, math.nan, math.inf, 1e300)]
                                + [np.zeros(size + 1), "x", None, 5.0])
        return entry | st.tuples(st.just("set"), whole)
    if isinstance(current, tuple):  # Scenario.events: whole schedules, flyable or not
        E = qr.ScenarioEvent
        schedules = [[], [E.rotor_fault(0.05, 1, 0.8)], [E.mass(0.02, -0.1), E.gust(0.01, [2.0, 0.0, 0.0], 1.0)],
                     [E.dropout(0.0, 0.05, "imu"), E.wind(0.03, [0.0, 3.0, 0.0])], [E.mass(0.0, -50.0)],
                     [E.rotor_fault(1e9, 0, 0.5)], [3.0], "x", None, 5.0]
        return st.tuples(st.just("set"), st.sampled_from(schedules))
    if _is_params(current) or type(current).__name__ == "PeriodicDisturbance":
        return st.tuples(st.just("set"), st.sampled_from([None, 42, "x", qr.PeriodicDisturbance()]))
    return st.tuples(st.just("set"), _scalar(current))


@st.composite
def mutated_scenarios(draw):
    preset = draw(st.sampled_from(sorted(PRESETS)))
    reference = PRESETS[preset]()
    mutations = []
    for _ in range(draw(st.integers(1, 4))):
        path = draw(st.sampled_from(PATHS[preset]))
        mutations.append((path, draw(values_for(get_path(reference, path)))))
    return preset, mutations, draw(st.sampled_from(DURATIONS))


def check_scenario(preset, mutations, duration):
    """Builds, validates and (if short enough) flies one case; returns (what happened,
    the message). Raises AssertionError (or the unexpected exception) when a rule of the
    module docstring is broken."""
    scenario = PRESETS[preset]()
    for path, value in mutations:
        try:
            set_path(scenario, path, value)
        except (TypeError, ValueError) as err:
            assert str(err).strip(), f"{type(err).__name__} without a message setting {path}"
    if not any(p in ("duration", "dt") for p, _ in mutations):
        scenario.duration = duration
    if not any(p == "metrics_window_start" for p, _ in mutations):
        scenario.metrics_window_start = 0.0
    try:
        scenario.validate()
    except ValueError as err:
        assert str(err).strip(), "ValueError without a message from validate()"
        return "rejected", str(err)
    if scenario.steps() > MAX_STEPS or scenario.steps() * scenario.substeps > MAX_RK4_STEPS:
        return "accepted, not flown", ""
    try:
        log = qr.simulate(scenario)
    except qr.DivergenceError as err:
        assert str(err).strip()
        return "divergence error", str(err)
    except ValueError as err:
        # A rule only a component with its dt can check (validate() passed).
        assert str(err).strip(), "ValueError without a message from simulate()"
        return "rejected by simulate", str(err)
    if log.diverged:
        assert "diverged" in log.message and len(log.message) > len("diverged"), log.message
        assert 0 < log.steps <= scenario.steps()
        return "diverged", log.message
    assert log.steps == scenario.steps(), (log.steps, scenario.steps(), log.message)
    assert np.isfinite(log.position).all() and np.isfinite(log.euler).all()
    return "flew", log.message


_EXAMPLES = int(os.environ.get("QUADROBUST_FUZZ_EXAMPLES", "500"))
_SEED = os.environ.get("QUADROBUST_FUZZ_SEED")


def _maybe_seeded(test):
    return seed(int(_SEED))(test) if _SEED else test


@_maybe_seeded
@settings(max_examples=_EXAMPLES, derandomize=_SEED is None, database=None, deadline=None,
          phases=[Phase.explicit, Phase.generate, Phase.shrink],  # no example patches written
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(mutated_scenarios())
def test_generated_scenarios_fail_cleanly_or_fly(case):
    check_scenario(*case)


def test_the_paths_reach_every_params_field():
    # The generator must be able to touch every field, nested ones included.
    hover = PATHS["hover"]
    for path in ("nominal.mass", "wind.turbulence.altitude", "cascade.ekf.accel_gate",
                 "position_dob.q.order", "periodic.series[1].amplitudes", "duration", "seed"):
        assert path in hover
    scenario = qr.Scenario.hover()
    set_path(scenario, "position_dob.q.order", ("set", 3))
    set_path(scenario, "position_control.kp", ("entry", 1, 2.5))
    set_path(scenario, "periodic.series[0].fundamental", ("set", 20.0))
    assert scenario.position_dob.q.order == 3
    assert scenario.position_control.kp[1] == 2.5
    assert scenario.periodic.series[0].fundamental == 20.0
