"""Scenarios as JSON: Scenario.to_dict/from_dict/to_json/from_json and PeriodicDisturbance's
plain-data form load back to equal objects, and a bad field is refused naming its path."""

import copy
import json

import numpy as np
import pytest

import quadrobust as qr
from quadrobust import experiments

# ------------------------------------------------------------------ what to round-trip


def _variants():
    """(label, scenario) for every preset, every DOB variant and every stack option."""
    out = []
    for name in experiments.PRESETS:
        base = experiments.preset(name)
        out.append((name, base))
        for dob in experiments.DOB_VARIANTS:
            out.append((f"{name}-dob-{dob}", experiments.configure(base, dob)))
        for attitude in experiments.ATTITUDE_VARIANTS:
            out.append((f"{name}-attitude-{attitude}", experiments.configure_stack(base, attitude=attitude)))
        for allocation in experiments.ALLOCATION_METHODS:
            out.append((f"{name}-allocation-{allocation}",
                        experiments.configure_stack(base, allocation=allocation)))
    return out


VARIANTS = _variants()


def _perturbed(d: dict) -> dict:
    """Every number x -> 1.03 x + 0.001, every bool flipped, every int + 1.

    One affine map for every number keeps the equalities Scenario.validate demands
    (every gravity alike, nominal mass and inertia copies equal to the model's)."""
    out = {}
    for key, value in d.items():
        if key == "periodic":
            out[key] = value
        elif isinstance(value, dict):
            out[key] = _perturbed(value)
        elif isinstance(value, bool):
            out[key] = not value
        elif isinstance(value, int):
            out[key] = value + 1
        elif isinstance(value, float):
            out[key] = value * 1.03 + 1e-3
        elif isinstance(value, list):
            out[key] = _perturbed_list(value)
        else:
            out[key] = value  # strings and enum names: set below
    return out


def _perturbed_list(values: list) -> list:
    """The same map on a (nested) list of numbers."""
    return [_perturbed_list(x) if isinstance(x, list) else x * 1.03 + 1e-3 for x in values]


def _everything_changed() -> dict:
    d = _perturbed(qr.Scenario().to_dict())
    d["periodic"] = (qr.PeriodicDisturbance.thesis()
                     + qr.PeriodicDisturbance.constant([0.1, 0.0, -0.3, 0.0, 0.0, 0.2])).to_dict()
    d["periodic"]["series"][0]["phases"] = [0.1 * j for j in range(10)]
    d["estimator_kind"] = "cascade"
    d["attitude_controller"] = "nested"  # so attitude_dob.mode must be 'none'
    d["allocation"]["method"] = "slsqp"
    d["allocation"]["warm_start"] = "previous"
    d["cascade"]["ekf"]["accel_gate_mode"] = "inflate"
    d["position_dob"]["mode"] = "oracle"
    d["attitude_dob"]["mode"] = "none"
    # both Q filters user-defined, so that their coefficient lists change too (the notch
    # and binomial kinds are covered by every preset x variant above)
    d["position_dob"]["q"].update(kind="transfer_function", numerator=[20.0, 100.0],
                                  denominator=[1.0, 20.0, 100.0])
    d["attitude_dob"]["q"].update(kind="transfer_function", numerator=[30.0],
                                  denominator=[1.0, 30.0])
    # a sampled reference with every optional array, so that they change from their
    # empty defaults (the times and positions are perturbed above; 2 samples)
    d["reference"].update(kind="sampled", sample_velocity=[0.5, -0.2, 0.1, 0.4, 0.0, -0.3],
                          sample_acceleration=[0.0, 0.1, 0.2, -0.1, 0.3, 0.0], sample_yaw=[0.1, 0.3])
    # the user's disturbance series and a schedule of events (both empty by default)
    d["sampled_disturbance"] = {"time": [0.0, 0.5, 2.0], "values": [0.1 * i for i in range(18)]}
    d["events"] = [qr.ScenarioEvent.gust(0.5, [1.0, 0.0, 0.5], 3.0).to_dict()
                   | {"wind_velocity": [0.0, 0.0, 0.0]},
                   qr.ScenarioEvent.dropout(0.2, 0.1, "imu").to_dict()]
    for event in d["events"]:
        event["kind"] = event["kind"].name
        event["sensor"] = event["sensor"].name
        for key in ("wind_velocity", "gust_amplitude"):
            event[key] = list(event[key])
    return d


def _leaves(d, path=""):
    if isinstance(d, dict):
        for k, v in d.items():
            yield from _leaves(v, f"{path}.{k}" if path else k)
    else:
        yield path, d


# ------------------------------------------------------------------ round trips


@pytest.mark.parametrize("scenario", [s for _, s in VARIANTS], ids=[n for n, _ in VARIANTS])
def test_every_preset_and_variant_round_trips_through_dict_and_json(scenario):
    d = scenario.to_dict()
    text = json.dumps(d, allow_nan=False)  # plain JSON data, nothing else
    assert qr.Scenario.from_dict(json.loads(text)) == scenario
    assert qr.Scenario.from_dict(d) == scenario
    again = qr.Scenario.from_json(scenario.to_json())
    assert again == scenario
    assert repr(again) == repr(scenario)
    assert again.to_json() == scenario.to_json()  # stable: same text every time


def test_a_scenario_with_every_field_changed_round_trips():
    d = _everything_changed()
    s = qr.Scenario.from_dict(d)
    default = dict(_leaves(qr.Scenario().to_dict()))
    written = dict(_leaves(s.to_dict()))
    assert written.keys() == default.keys()
    unchanged = [k for k in default if written[k] == default[k]]
    # a new field must be added to _everything_changed; the only exception is the tracking
    # mode, which needs an observer slot with a thesis/notch Q (this dict flies an oracle and
    # user-defined Qs): test_tracking_settings_round_trip changes it
    assert unchanged == ["position_dob.tracking", "attitude_dob.tracking"]
    assert s.to_dict() == json.loads(json.dumps(d))  # from_dict set every field it was given
    assert qr.Scenario.from_json(s.to_json()) == s
    assert qr.Scenario.from_json(s.to_json(indent=None)) == s


@pytest.mark.parametrize("mode", ["signal", "rotor_speed"])
def test_tracking_settings_round_trip(mode):
    d = qr.Scenario.hover_drifting().to_dict()
    q = d["position_dob"]["q"]
    q.update(kind="notch", n_bandpass=5, bandwidth=20.0, fundamental=12.0)
    d["position_dob"]["tracking"] = mode
    d["position_dob"]["retune_threshold"] = 0.07
    d["position_dob"]["signal_tracking"].update(min_frequency=11.0, max_frequency=22.0,
                                                initial_frequency=12.5, n_harmonics=3)
    d["position_dob"]["rotor_speed_tracking"].update(ratio=0.05, min_frequency=11.0,
                                                     max_frequency=22.0, time_constant=0.02)
    s = qr.Scenario.from_dict(d)
    assert s.position_dob.tracking.name == mode
    assert s.to_dict() == json.loads(json.dumps(d))
    again = qr.Scenario.from_json(s.to_json())
    assert again == s and again.position_dob.tracking == s.position_dob.tracking
    assert again.position_dob.signal_tracking.n_harmonics == 3
    assert again.position_dob.rotor_speed_tracking.ratio == 0.05


def test_to_dict_is_plain_json_data_in_field_order():
    s = qr.Scenario.hover()
    d = s.to_dict()
    assert list(d) == list(qr.Scenario.field_names)
    assert list(d["nominal"]) == list(qr.QuadrotorParams.field_names)
    assert d["position_dob"]["mode"] == "observer" and d["estimator_kind"] == "pass_through"
    assert d["reference"]["center"] == list(s.reference.center)
    periodic = d["periodic"]
    assert list(periodic) == ["series", "gains", "offset"]
    assert periodic["series"][0] == {
        "fundamental": 15.0, "amplitudes": [1.0] * 10, "phases": [],
        "schedule": {"kind": "constant", "ramp_final": 0.0, "ramp_start": 0.0, "ramp_end": 0.0,
                     "step_times": [], "step_values": [], "wobble_amplitude": 0.0,
                     "wobble_rate": 0.0, "wobble_phase": 0.0, "rotor_ratio": 1.0}}
    assert len(periodic["gains"]) == 6 and all(len(row) == 2 for row in periodic["gains"])

    def plain(value):
        if isinstance(value, dict):
            return all(isinstance(k, str) and plain(v) for k, v in value.items())
        if isinstance(value, list):
            return all(plain(v) for v in value)
        return value is None or type(value) in (bool, int, float, str)

    assert plain(d)


def test_json_document_is_versioned():
    document = json.loads(qr.Scenario.helix().to_json())
    assert list(document) == ["format", "version", "scenario"]
    assert document["format"] == "quadrobust-scenario" and document["version"] == 1
    later = dict(document, version=2)
    with pytest.raises(ValueError, match="later quadrobust"):
        qr.Scenario.from_json(json.dumps(later))
    with pytest.raises(ValueError, match="format"):
        qr.Scenario.from_json(json.dumps(dict(document, format="something-else")))
    # The bare field dict loads too (hand-written files).
    assert qr.Scenario.from_json(json.dumps(document["scenario"])) == qr.Scenario.helix()


def test_left_out_fields_keep_the_default_or_the_base():
    s = qr.Scenario.from_dict({"duration": 3.0, "reference": {"radius": 2.0}})
    expected = qr.Scenario()
    expected.duration = 3.0
    expected.reference.radius = 2.0
    assert s == expected
    hover = qr.Scenario.hover()
    t = qr.Scenario.from_json('{"seed": 7}', base=hover)
    assert t.seed == 7 and t.periodic == hover.periodic and hover.seed == 1  # base untouched


# ------------------------------------------------------------------ refusals


def _with(change):
    d = qr.Scenario.hover().to_dict()
    change(d)
    return d


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda d: d.update(colour="red"), r"^scenario\.colour: Scenario has no field 'colour'"),
        (lambda d: d["nominal"].update(mas=1.0), r"^scenario\.nominal\.mas: QuadrotorParams has no field"),
        (lambda d: d["nominal"].update(mass="heavy"),
         r"^scenario\.nominal\.mass \('heavy'\) must be a number"),
        (lambda d: d["nominal"].update(mass=-1.0), r"^scenario\.nominal\.mass: QuadrotorParams\.mass \(-1\)"),
        (lambda d: d["nominal"].update(mass=True), r"^scenario\.nominal\.mass \(True\) must be a number"),
        (lambda d: d.update(substeps=1.5), r"^scenario\.substeps \(1\.5\) must be an integer"),
        (lambda d: d.update(seed=-1), r"^scenario\.seed \(-1\) is out of the range"),
        (lambda d: d.update(seed=2**64), r"^scenario\.seed \(18446744073709551616\) is out of the range"),
        (lambda d: d["wind"].update(turbulence_enabled="yes"),
         r"^scenario\.wind\.turbulence_enabled \('yes'\) must be true or false"),
        (lambda d: d["position_dob"].update(mode="psychic"),
         r"^scenario\.position_dob\.mode \('psychic'\) must be one of 'none', 'observer', 'oracle'"),
        (lambda d: d.update(estimator_kind=1), r"^scenario\.estimator_kind \(1\) must be one of"),
        (lambda d: d["position_dob"]["q"].update(kind="magic"), r"^scenario\.position_dob\.q\.kind"),
        (lambda d: d["position_dob"]["q"].update(cutoff=-3.0),
         r"^scenario\.position_dob\.q\.cutoff: .*QFilterParams\.cutoff \(-3\)"),
        (lambda d: d["reference"].update(center=[1.0, 2.0]),
         r"^scenario\.reference\.center \(shape \(2,\)\) must have shape \(3,\)"),
        (lambda d: d["reference"].update(center=[1.0, "2", 3.0]),
         r"^scenario\.reference\.center\[1\] \('2'\) must be a number"),
        (lambda d: d["reference"].update(center=5.0),
         r"^scenario\.reference\.center \(5\.0\) must be a list"),
        (lambda d: d.update(nominal=3), r"^scenario\.nominal \(3\) must be a dict of QuadrotorParams fields"),
        (lambda d: d.update(dt=0.0), r"^scenario\.dt: Scenario\.dt \(0\)"),
        (lambda d: d["imu"].update(gravity=9.0), r"^scenario\.imu\.gravity: "),
        (lambda d: d["cascade"]["ekf"].update(accel_gate=-1.0), r"^scenario\.cascade\.ekf\.accel_gate: "),
        (lambda d: d["periodic"].update(harmonics=3),
         r"^scenario\.periodic\.harmonics: PeriodicDisturbance has no entry"),
        (lambda d: d["periodic"]["series"][1].update(fundamental=-1.0),
         r"^scenario\.periodic\.series\[1\]\.fundamental: HarmonicSeries\.fundamental \(-1\)"),
        (lambda d: d["periodic"]["series"][0].update(period=1.0),
         r"^scenario\.periodic\.series\[0\]\.period: HarmonicSeries has no field"),
        (lambda d: d["periodic"].update(gains=[[1.0, 0.0]] * 5),
         r"^scenario\.periodic\.gains \(shape \(5, 2\)\) must have 6 rows"),
        (lambda d: d["periodic"].update(offset=[0.0] * 5), r"^scenario\.periodic\.offset \(shape \(5,\)\)"),
        (lambda d: d["periodic"].pop("gains"), r"^scenario\.periodic\.gains is missing"),
    ],
)
def test_bad_fields_are_refused_naming_the_dotted_path(change, message):
    with pytest.raises(ValueError, match=message):
        qr.Scenario.from_dict(_with(change))


def test_from_json_refuses_what_is_not_json():
    with pytest.raises(ValueError, match="not JSON"):
        qr.Scenario.from_json("{duration: 3}")
    with pytest.raises(ValueError, match="NaN is not a JSON number"):
        qr.Scenario.from_json('{"duration": NaN}')
    with pytest.raises(ValueError, match=r"^scenario \(\[1, 2\]\) must be a dict"):
        qr.Scenario.from_json("[1, 2]")


def test_to_json_refuses_non_finite_values():
    s = qr.Scenario.hover()
    s.max_position_error = float("inf")
    with pytest.raises(ValueError, match=r"scenario\.max_position_error \(inf\) is not finite"):
        s.to_json()


# ------------------------------------------------------------------ PeriodicDisturbance


PERIODICS = [
    qr.PeriodicDisturbance(),
    qr.PeriodicDisturbance.thesis(),
    qr.PeriodicDisturbance.constant(np.arange(6.0)),
    qr.PeriodicDisturbance.sum_of_sines(2, amplitudes=[1.0, 0.5], frequencies=[2.0, 9.0], phases=[0.0, 1.0])
    + qr.PeriodicDisturbance.thesis_attitude(),
    qr.PeriodicDisturbance().add_series(qr.HarmonicSeries(fundamental=3.0, amplitudes=[1.0, -2.0],
                                                          phases=[0.5, -0.25]),
                                        gains=[0.1, 0.2, 0.3, 0.4, 0.5, 0.6]),
]


@pytest.mark.parametrize("periodic", PERIODICS, ids=["zero", "thesis", "constant", "sum", "shared"])
def test_periodic_disturbance_plain_data_and_repr_round_trip(periodic):
    d = periodic.to_dict()
    assert qr.PeriodicDisturbance.from_dict(json.loads(json.dumps(d, allow_nan=False))) == periodic
    assert eval(repr(periodic), vars(qr)) == periodic
    t = np.linspace(0.0, 1.0, 17)
    np.testing.assert_array_equal(qr.PeriodicDisturbance.from_dict(d).evaluate_series(t),
                                  periodic.evaluate_series(t))


def test_periodic_disturbance_from_dict_refusals():
    with pytest.raises(ValueError, match=r"^PeriodicDisturbance \(\[\]\) must be a dict"):
        qr.PeriodicDisturbance.from_dict([])
    bad = copy.deepcopy(PERIODICS[1].to_dict())
    bad["series"][0]["amplitudes"] = [1.0, None]
    with pytest.raises(ValueError, match=r"^PeriodicDisturbance\.series\[0\]\.amplitudes\[1\] \(None\)"):
        qr.PeriodicDisturbance.from_dict(bad)
