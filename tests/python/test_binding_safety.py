"""Safety of the Python bindings, over every class of ``quadrobust._core`` (issue 11):

- every pickle protocol round-trips every picklable class (protocols 0 and 1 used to
  abort the interpreter), and the others raise TypeError at every protocol;
- an object made by ``Cls.__new__(Cls)`` and never initialised refuses every use with a
  TypeError naming its class (it used to hand raw memory to C++: garbage or a segfault),
  while ``__new__`` + ``__setstate__`` (pickle, ``RunResult.load``) keeps working;
- ``__setstate__`` on a live params object applies the state, validated (it used to be
  silently ignored); other classes refuse it;
- ``eval(repr(x), vars(quadrobust)) == x`` for every params class, defaults and not.

The classes are found by introspection, so a class added later is covered by the same
tests; the few that cannot be built from their defaults have a factory in ``FACTORIES``
(a test fails, naming the class, when one is missing).
"""

from __future__ import annotations

import copy
import json
import os
import pickle
import subprocess
import sys

import numpy as np
import pytest

import quadrobust
import quadrobust._core as core

BOUND = {
    name: cls
    for name, cls in vars(core).items()
    if isinstance(cls, type) and not issubclass(cls, BaseException)
}
PARAMS = {name: cls for name, cls in BOUND.items() if "field_names" in vars(cls)}
PICKLABLE = {name: cls for name, cls in BOUND.items() if "__getstate__" in vars(cls)}
ENUMS = {name: cls for name, cls in BOUND.items() if "__members__" in dir(cls)}


def _scenario_run(duration=0.02):
    s = core.Scenario.hover()
    s.duration = duration
    return core.simulate(s)


def _qfilter():
    return core.QFilter(core.QFilterParams(kind="thesis", n_bandpass=2), 1e-3)


def _periodic():
    return core.Scenario.hover().periodic


def _mixer():
    return core.Mixer(core.QuadrotorParams())


def _allocator():
    return core.AttitudeAllocator(core.AttitudeAllocatorParams(), 1e-3)


def _position_controller():
    return core.PositionController(core.PositionControllerParams(), 1e-3)


def _sliding_mode():
    return core.SlidingModeAttitudeController(core.SlidingModeParams(), 1e-3)


def _nested():
    return core.NestedAttitudeController(core.NestedAttitudeParams(), 1e-3)


def _cascade():
    return core.CascadeEstimator(core.CascadeEstimatorParams(), 1e-3)


# Live objects of the classes that have no default construction (params classes and
# enums are built generically). Each returns a list: two different objects where a test
# needs to tell states apart.
FACTORIES = {
    "BatchRunResult": lambda: list(core.simulate_batch([_short_hover(0.01), _short_hover(0.02)])),
    "PeriodicSampler": lambda: [core.PeriodicSampler(core.PeriodicDisturbance.thesis(), 5e-4),
                                core.PeriodicSampler(core.PeriodicDisturbance.thesis_position(), 1e-3)],
    "SampledDisturbance": lambda: [core.SampledDisturbance(_SAMPLED),
                                   core.SampledDisturbance(core.SampledDisturbanceParams(
                                       time=[0.0, 2.0], values=np.full((2, 6), 0.5)))],
    "BiasAugmentedEkf": lambda: [core.BiasAugmentedEkf(core.BiasAugmentedEkfParams()),
                                 core.BiasAugmentedEkf(core.BiasAugmentedEkfParams(accel_bias_limit=0.5))],
    "SignalFrequencyEstimator": lambda: [core.SignalFrequencyEstimator(core.SignalFrequencyEstimatorParams(), 1e-3), core.SignalFrequencyEstimator(core.SignalFrequencyEstimatorParams(channels=1), 2e-3)],
    "RotorSpeedFrequencyEstimator": lambda: [core.RotorSpeedFrequencyEstimator(core.RotorSpeedFrequencyEstimatorParams(), 1e-3), core.RotorSpeedFrequencyEstimator(core.RotorSpeedFrequencyEstimatorParams(ratio=2.0), 1e-3)],
    "FrequencyLockDetector": lambda: [core.FrequencyLockDetector(core.FrequencyLockDetectorParams(), 1e-3), core.FrequencyLockDetector(core.FrequencyLockDetectorParams(window_time=2.0), 1e-3)],
    "ClosedLoop": lambda: [core.ClosedLoop(core.Scenario.hover())],
    "QuadrotorState": lambda: [core.QuadrotorState(position=[1.0, 2.0, 3.0], rotor_speeds=[1, 2, 3, 4]),
                               core.QuadrotorState(euler=[0.1, -0.2, 0.3])],
    "ImuMeasurement": lambda: [core.ImuMeasurement(accel=[0.0, 0.0, 9.8], yaw=0.5),
                               core.ImuMeasurement(gyro=[0.1, 0.2, 0.3])],
    "QFilter": lambda: [_qfilter(), core.QFilter(core.QFilterParams(), 2e-3, True)],
    "PeriodicDisturbance": lambda: [_periodic(), core.PeriodicDisturbance()],
    "SimulationLog": lambda: [_scenario_run(0.02), _scenario_run(0.01)],
    "MixerOutput": lambda: [_mixer().allocate([11.27, 0.1, 0.0, 0.0])],
    "Mixer": lambda: [_mixer()],
    "Quadrotor": lambda: [core.Quadrotor(core.QuadrotorParams())],
    "DrydenTurbulence": lambda: [core.DrydenTurbulence(core.DrydenParams(), 5.0, 1e-3)],
    "WindField": lambda: [core.WindField(core.WindParams(), 1e-3)],
    "Imu": lambda: [core.Imu(core.ImuParams(), 1e-3)],
    "PositionSensor": lambda: [core.PositionSensor(core.PositionSensorParams())],
    "PositionControlOutput": lambda: [
        _position_controller().update(core.PositionReference(), [0.0, 0.0, 0.1], [0.0, 0.0, 0.0])],
    "PositionController": lambda: [_position_controller()],
    "ReferenceAngleFilter": lambda: [core.ReferenceAngleFilter(core.ReferenceAngleFilterParams(), 1e-3)],
    "SlidingModeOutput": lambda: [
        _sliding_mode().update(core.AttitudeReference(), [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])],
    "SlidingModeAttitudeController": lambda: [_sliding_mode()],
    "StateEstimate": lambda: [core.StateEstimate()],
    "AttitudeEkf": lambda: [core.AttitudeEkf(core.AttitudeEkfParams())],
    "RateKalmanFilter": lambda: [core.RateKalmanFilter(core.RateKalmanFilterParams(), 1e-3)],
    "CascadeEstimator": lambda: [_cascade()],
    "AllocationResult": lambda: [_allocator().allocate([0.1, 0.0, 0.0], 0.0)],
    "AttitudeAllocator": lambda: [_allocator()],
    "NestedAttitudeOutput": lambda: [
        _nested().update(core.AttitudeReference(), [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])],
    "NestedAttitudeController": lambda: [_nested()],
    "RunMetrics": lambda: [_scenario_run(0.02).metrics(0.0)],
    "AccelerationDob": lambda: [core.AccelerationDob(core.QFilterParams(), 1e-3)],
    "VelocityDob": lambda: [core.VelocityDob(core.QFilterParams(), [0.11, 0.11, 0.15], 1e-3)],
}


def live_objects(name):
    """Live objects of the class: a factory's, or the enum's first two members, or a
    params class's default and a non-default variant."""
    cls = BOUND[name]
    if name in FACTORIES:
        return FACTORIES[name]()
    if name in ENUMS:
        return list(cls.__members__.values())[:2]
    if name in PARAMS:
        return [cls(), *variants(cls)[:1]]
    raise AssertionError(f"no factory for {name}: add one to FACTORIES in {__file__}")


def test_every_bound_class_can_be_built_here():
    missing = [n for n in BOUND if n not in FACTORIES and n not in ENUMS and n not in PARAMS]
    assert missing == [], f"add a factory for {missing} to FACTORIES in {__file__}"
    stale = sorted(set(FACTORIES) - set(BOUND))
    assert stale == [], f"FACTORIES names classes that _core no longer has: {stale}"


# ---- comparing states -------------------------------------------------------------

def same_state(a, b) -> bool:
    """Deep equality of pickle states: arrays by value, bound objects by their state."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.shape == b.shape and a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True)
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same_state(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(map(same_state, a, b))
    if type(a).__name__ in PICKLABLE:
        return type(a) is type(b) and same_state(a.__getstate__(), b.__getstate__())
    if isinstance(a, float) and isinstance(b, float) and np.isnan(a) and np.isnan(b):
        return True
    return type(a) is type(b) and a == b


# ---- non-default params -----------------------------------------------------------

def _candidates(value):
    """Non-default values to try for a field whose default is `value`."""
    if isinstance(value, bool):
        return [not value]
    if isinstance(value, int):
        return [value + 1, value + 2, max(value - 1, 0)]
    if isinstance(value, float):
        return [value * 1.25 + 0.125, value * 0.8, value + 1e-3, value * 1.01]
    if isinstance(value, str):  # QFilterParams.kind
        return [k for k in ("notch", "binomial", "thesis") if k != value]
    if isinstance(value, (list, np.ndarray)):  # vectors and matrices
        scaled = np.asarray(value, dtype=float) * 1.25 + 0.125
        return [scaled.tolist(), (np.asarray(value, dtype=float) * 0.9).tolist()]
    if type(value).__name__ in ENUMS:
        return [m for m in type(value).__members__.values() if m != value]
    if type(value).__name__ in PARAMS:
        return variants(type(value))[:2]
    return []


_VARIANTS: dict[type, list] = {}


def _short_hover(duration):
    s = core.Scenario.hover()
    s.duration = duration
    return s


_SAMPLED = core.SampledDisturbanceParams(time=[0.0, 1.0], values=np.ones((2, 6)))
#: Params classes whose fields only validate together (no one-field change is valid).
_COUPLED_VARIANTS = {core.SampledDisturbanceParams: lambda: [_SAMPLED]}


def variants(cls):
    """Valid non-default objects of a params class: one per field that has a non-default
    value passing validate(), then all those values at once (if that validates)."""
    if cls not in _VARIANTS:
        _VARIANTS[cls] = []  # a class that contains itself would stop here
        found, changes = [], {}
        for field in cls.field_names:
            default = getattr(cls(), field)
            for candidate in _candidates(default):
                obj = cls()
                try:
                    setattr(obj, field, candidate)
                    if hasattr(obj, "validate"):
                        obj.validate()
                except (TypeError, ValueError):
                    continue
                if obj != cls():
                    found.append(obj)
                    changes[field] = candidate
                    break
        if len(changes) > 1:
            try:
                found.append(cls(**changes))
            except (TypeError, ValueError):
                pass
        found += _COUPLED_VARIANTS.get(cls, lambda: [])()
        _VARIANTS[cls] = found
    return _VARIANTS[cls]


def test_every_params_class_has_non_default_variants():
    for name, cls in PARAMS.items():
        assert variants(cls), f"no valid non-default {name} found"
    # Most fields of the big classes do get a non-default value (the tests below use them).
    assert len(variants(core.Scenario)) >= 20
    assert len(variants(core.QuadrotorParams)) >= len(core.QuadrotorParams.field_names)


# ---- 1. every pickle protocol -----------------------------------------------------

PROTOCOLS = list(range(pickle.HIGHEST_PROTOCOL + 1))


@pytest.mark.parametrize("protocol", PROTOCOLS)
@pytest.mark.parametrize("name", sorted(PICKLABLE))
def test_every_pickle_protocol_round_trips(name, protocol):
    objects = live_objects(name)
    if name in PARAMS:
        objects += variants(PARAMS[name])
    if name == "Scenario":
        objects += [core.Scenario.hover(), core.Scenario.helix(), core.Scenario.helix_af()]
    for obj in objects:
        back = pickle.loads(pickle.dumps(obj, protocol=protocol))
        assert type(back) is type(obj)
        assert same_state(back.__getstate__(), obj.__getstate__()), (name, protocol)
        if "__eq__" in vars(type(obj)):
            assert back == obj


@pytest.mark.parametrize("name", sorted(PICKLABLE))
def test_pickles_unchanged_from_protocol_2_on(name):
    """Protocol 2+ pickles are what they were (copyreg.__newobj__ + the state), so files
    written before load and files written now load in an older build."""
    import copyreg
    obj = live_objects(name)[0]
    func, args, state = obj.__reduce_ex__(2)[:3]
    assert func is copyreg.__newobj__ and args == (type(obj),)
    assert same_state(state, obj.__getstate__())
    assert same_state(obj.__reduce__()[2], state)


@pytest.mark.parametrize("protocol", PROTOCOLS)
@pytest.mark.parametrize("name", sorted(set(BOUND) - set(PICKLABLE)))
def test_classes_without_pickle_support_raise_type_error(name, protocol):
    for obj in live_objects(name):
        with pytest.raises(TypeError, match=f"cannot pickle '{name}' object"):
            pickle.dumps(obj, protocol=protocol)
        with pytest.raises(TypeError, match=f"cannot pickle '{name}' object"):
            obj.__reduce__()


def test_copy_and_deepcopy_go_through_the_same_state():
    log = _scenario_run(0.02)
    for clone in (copy.copy(log), copy.deepcopy(log)):
        assert same_state(clone.__getstate__(), log.__getstate__())
    # deepcopy's memo holds each object being rebuilt before its __setstate__: still fine.
    things = [log, core.Scenario.helix(), core.DobMode.observer, _qfilter(), {"p": core.QuadrotorParams()}]
    clone = copy.deepcopy(things)
    assert clone[1] == things[1] and clone[2] == things[2] and clone[4] == things[4]


# ---- 2. objects that were never initialised ---------------------------------------

# Run in a child process: on a build without the guard a call can crash the interpreter,
# and the parent then reports which class (and attribute) did it instead of dying.
_WORKER = r'''
import json, sys
import quadrobust
import quadrobust._core as core

REFUSAL = "was not initialised"

def report(**kw):
    print(json.dumps(kw), flush=True)

def outcome(call):
    """'refused', 'arity' (pybind11 found no overload of that many arguments), 'returned'
    or 'raised <type>: <message>'."""
    try:
        result = call()
    except (TypeError, ValueError) as e:
        text = str(e)
        if REFUSAL in text:
            return "refused"
        if "incompatible function arguments" in text or "incompatible constructor arguments" in text:
            return "arity"
        return f"raised {type(e).__name__}: {text[:200]}"
    except Exception as e:
        return f"raised {type(e).__name__}: {str(e)[:200]}"
    # An operator pybind11 finds no overload for answers NotImplemented, without a call.
    return "arity" if result is NotImplemented else "returned"

def judge(label, outcomes, problems, must_refuse=True):
    """Every call must be refused or find no overload; one at least must be refused,
    unless the function may take no argument at all (must_refuse=False)."""
    bad = [o for o in outcomes if o not in ("refused", "arity")]
    if bad:
        problems.append(f"{label}: {bad[0]}")
    elif must_refuse and "refused" not in outcomes:
        problems.append(f"{label}: never refused ({outcomes})")

def bound_attributes(cls):
    """(name, attribute) of the class and its bound bases, as defined in their dicts."""
    seen = set()
    for klass in cls.__mro__:
        if klass is object:
            continue
        for name, attr in vars(klass).items():
            if name not in seen:
                seen.add(name)
                yield name, attr

SKIP = {"__init__", "__setstate__", "__new__", "__init_subclass__", "__subclasshook__"}
ARITIES = range(0, 7)

def check_class(name):
    cls = getattr(core, name)
    obj = cls.__new__(cls)
    problems, checked = [], []
    for attr_name, attr in bound_attributes(cls):
        if attr_name in SKIP:
            continue
        report(cls=name, attribute=attr_name)
        if isinstance(attr, property):
            if type(attr).__name__ == "pybind11_static_property":
                continue  # reads the class, not the object
            judge(f"{name}.{attr_name} (get)", [outcome(lambda: getattr(obj, attr_name))], problems)
            if attr.fset is not None:
                judge(f"{name}.{attr_name} (set)", [outcome(lambda: setattr(obj, attr_name, 0.0))], problems)
            checked.append(attr_name)
        elif type(attr).__name__ != "instancemethod":
            # Not a bound method: a static method, a class attribute (field_names, an enum
            # member), or a Python function attached to the class (it calls bound code).
            continue
        else:
            method = getattr(obj, attr_name)
            judge(f"{name}.{attr_name}()", [outcome(lambda n=n: method(*([0.0] * n))) for n in ARITIES],
                  problems)
            checked.append(attr_name)
    report(cls=name, done=True, problems=problems, checked=checked)

def check_functions(_):
    """Every module-level function, given uninitialised objects as every argument."""
    samples = [getattr(core, n).__new__(getattr(core, n)) for n in ("QuadrotorParams", "Scenario", "QFilterParams", "SimulationLog")]
    problems, checked = [], []
    functions = [(fname, f) for fname, f in vars(core).items() if type(f).__name__ == "builtin_function_or_method"]
    for cname, cls in vars(core).items():
        if isinstance(cls, type):
            functions += [(f"{cname}.{a}", getattr(cls, a)) for a, v in vars(cls).items() 
                          if isinstance(v, staticmethod) and type(v.__func__).__name__ == "builtin_function_or_method"]
    for fname, f in functions:
        for obj in samples:
            report(cls="<functions>", attribute=f"{fname}({type(obj).__name__})")
            judge(f"{fname}({type(obj).__name__}, ...)", [outcome(lambda n=n: f(*([obj] * n))) for n in range(1, 6)],
                  problems, must_refuse=False)
        checked.append(fname)
    # Constructors and setters that take another object: the argument is refused.
    report(cls="<functions>", attribute="constructors and setters")
    q = core.QFilterParams.__new__(core.QFilterParams)
    judge("QFilter(uninitialised params, dt)", [outcome(lambda: core.QFilter(q, 1e-3))], problems)
    judge("AccelerationDob(uninitialised params, dt)", [outcome(lambda: core.AccelerationDob(q, 1e-3))], problems)
    p = core.QuadrotorParams.__new__(core.QuadrotorParams)
    judge("Scenario(nominal=uninitialised)", [outcome(lambda: core.Scenario(nominal=p))], problems)
    s = core.Scenario()
    judge("scenario.nominal = uninitialised", [outcome(lambda: setattr(s, "nominal", p))], problems)
    judge("live == uninitialised", [outcome(lambda: core.QuadrotorParams() == p)], problems)
    h = core.HarmonicSeries.__new__(core.HarmonicSeries)
    judge("PeriodicDisturbance(series=[uninitialised])",
          [outcome(lambda: core.PeriodicDisturbance([h], [[1.0]] * 6))], problems)
    checked.append("constructors and setters")
    report(cls="<functions>", done=True, problems=problems, checked=checked)

for name in json.loads(sys.argv[1]):
    report(cls=name, begin=True)
    (check_functions if name == "<functions>" else check_class)(name)
'''


def _run_worker(names):
    """Results per class name; a class whose check killed the child is reported as a crash
    (with the attribute it was at), and the child is restarted after it."""
    env = dict(os.environ)
    package_root = os.path.dirname(os.path.dirname(os.path.abspath(quadrobust.__file__)))
    env["PYTHONPATH"] = os.pathsep.join([package_root, env.get("PYTHONPATH", "")])
    results, todo = {}, list(names)
    while todo:
        proc = subprocess.run([sys.executable, "-c", _WORKER, json.dumps(todo)], env=env,
                              capture_output=True, text=True, timeout=600)
        current, attribute = None, None
        for line in proc.stdout.splitlines():
            msg = json.loads(line)
            if msg.get("begin"):
                current, attribute = msg["cls"], None
            elif msg.get("done"):
                results[msg["cls"]] = {"problems": msg["problems"], "checked": msg["checked"]}
                current = None
            else:
                attribute = msg.get("attribute")
        if current is None:  # finished everything it was given
            if proc.returncode != 0:
                raise AssertionError(f"worker failed: {proc.stderr[-2000:]}")
            break
        results[current] = {"crash": f"the interpreter died (exit {proc.returncode}) at "
                                     f"{current}.{attribute}: {proc.stderr.strip()[-300:]}"}
        todo = todo[todo.index(current) + 1:]
    return results


@pytest.fixture(scope="module")
def uninitialised_results():
    return _run_worker(sorted(BOUND) + ["<functions>"])


@pytest.mark.parametrize("name", sorted(BOUND) + ["<functions>"])
def test_uninitialised_object_refuses_every_use(name, uninitialised_results):
    result = uninitialised_results[name]
    assert "crash" not in result, result.get("crash")
    assert result["problems"] == []
    assert result["checked"], f"nothing of {name} was checked"


def test_uninitialised_error_names_the_class():
    log = core.SimulationLog.__new__(core.SimulationLog)
    with pytest.raises(TypeError, match=r"^SimulationLog object was not initialised .*metrics"):
        log.metrics()
    q = core.QFilter.__new__(core.QFilter)
    with pytest.raises(TypeError, match=r"^QFilter object was not initialised"):
        q.update(1.0)
    with pytest.raises(TypeError, match=r"^QFilter object was not initialised"):
        core.QFilter.update(q, 1.0)  # through the class, too
    with pytest.raises(TypeError, match=r"^Scenario object was not initialised"):
        core.simulate(core.Scenario.__new__(core.Scenario))


@pytest.mark.parametrize("name", sorted(PICKLABLE))
def test_new_then_setstate_still_restores(name):
    """What pickle and RunResult.load do: Cls.__new__(Cls), then __setstate__(state)."""
    cls = BOUND[name]
    for obj in live_objects(name):
        fresh = cls.__new__(cls)
        fresh.__setstate__(obj.__getstate__())
        assert same_state(fresh.__getstate__(), obj.__getstate__())
        repr(fresh)  # initialised now: usable


def test_run_result_round_trip_through_a_file(tmp_path):
    scenario = core.Scenario.hover()
    scenario.duration = 0.05
    result = quadrobust.run(scenario)
    path = tmp_path / "run.npz"
    result.save(path)
    back = quadrobust.RunResult.load(path)
    assert np.array_equal(back.log.position, result.log.position)
    assert back.scenario == result.scenario


# ---- 3. __setstate__ on a live object ---------------------------------------------

@pytest.mark.parametrize("name", sorted(PARAMS))
def test_setstate_on_a_live_params_object_applies_the_state(name):
    cls = PARAMS[name]
    for target in variants(cls):
        live = cls()
        live.__setstate__(target.__getstate__())
        assert live == target
        assert same_state(live.__getstate__(), target.__getstate__())


def test_setstate_on_a_live_object_sets_only_the_given_fields():
    p = core.QuadrotorParams(arm_length=0.3)
    p.__setstate__({"mass": 2.0})
    assert p.mass == 2.0 and p.arm_length == 0.3
    assert p == core.QuadrotorParams(mass=2.0, arm_length=0.3)


@pytest.mark.parametrize("state, error, match", [
    ({"mass": -1.0}, ValueError, "mass"),
    ({"mass": 2.0, "no_such_field": 1.0}, TypeError, "no_such_field"),
    ({"mass": "heavy"}, TypeError, None),
    ([("mass", 2.0)], TypeError, "must be a dict"),
])
def test_setstate_on_a_live_object_is_all_or_nothing(state, error, match):
    p = core.QuadrotorParams(arm_length=0.3)
    with pytest.raises(error, match=match):
        p.__setstate__(state)
    assert p == core.QuadrotorParams(arm_length=0.3)


def test_setstate_on_a_live_nested_params_object():
    s = core.Scenario.hover()
    s.__setstate__({"duration": 3.0, "position_dob": core.DobSettings(mode="oracle")})
    assert s.duration == 3.0 and s.position_dob.mode == core.DobMode.oracle
    assert s.nominal == core.Scenario.hover().nominal
    with pytest.raises(ValueError, match="dt"):
        s.__setstate__({"dt": -1.0})
    assert s.dt == core.Scenario.hover().dt


@pytest.mark.parametrize("name", sorted(set(PICKLABLE) - set(PARAMS)))
def test_setstate_on_a_live_object_of_another_class_applies_or_refuses(name):
    first, second = live_objects(name)[:2]
    assert not same_state(first.__getstate__(), second.__getstate__())
    try:
        first.__setstate__(second.__getstate__())
    except TypeError as e:
        assert "already initialised" in str(e) and name in str(e)
        assert not same_state(first.__getstate__(), second.__getstate__())
    else:  # applied, not silently ignored
        assert same_state(first.__getstate__(), second.__getstate__())


# ---- 4. eval-able reprs -----------------------------------------------------------

def _eval(text):
    return eval(text, dict(vars(quadrobust)))


@pytest.mark.parametrize("name", sorted(PARAMS))
def test_repr_round_trips_through_eval(name):
    cls = PARAMS[name]
    objects = [cls(), *variants(cls)]
    if name == "Scenario":
        objects += [core.Scenario.hover(), core.Scenario.helix(), core.Scenario.helix_af()]
    for obj in objects:
        text = repr(obj)
        back = _eval(text)
        assert type(back) is cls
        assert back == obj, text
        assert repr(back) == text


def test_enums_in_reprs_are_code():
    assert "mode=DobMode.observer" in repr(core.DobSettings(mode="observer"))
    text = repr(core.AttitudeAllocatorParams(method="slsqp"))
    assert "method=AllocationMethod.slsqp" in text and "<" not in text
    assert "kind=ReferenceKind.helix" in repr(core.Scenario.helix().reference)
    assert "<" not in repr(core.Scenario.helix_af().cascade)


def test_non_finite_floats_in_reprs_are_code():
    p = core.QuadrotorParams()
    p.linear_drag = float("inf")  # not valid, but repr must still be code
    assert "linear_drag=float('inf')" in repr(p)
    p.linear_drag = float("nan")
    assert "linear_drag=float('nan')" in repr(p)
