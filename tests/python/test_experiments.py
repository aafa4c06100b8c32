"""experiments.configure: each DOB variant flies what its name says on every preset (for
both DOB slots where the stack has them), options a variant does not use are refused,
and the metrics window must lie inside the run."""

import math

import pytest

import quadrobust as qr
from quadrobust import experiments

# The Q each variant must fly when no option is given: (field -> value).
NAMED_Q = {
    "classical": {"kind": "thesis", "n_bandpass": 0},
    "binomial": {"kind": "binomial", "order": 2},
    "thesis": {"kind": "thesis", "n_bandpass": 5, "bandwidth": 30.0},
    "notch": {"kind": "notch", "n_bandpass": 5, "bandwidth": 20.0},
}


def _slots(scenario):
    """The DOB slots the scenario's attitude stack uses (the nested loops have no attitude DOB)."""
    if scenario.attitude_controller == qr.AttitudeControllerKind.nested:
        return ["position_dob"]
    return ["position_dob", "attitude_dob"]


def _value(v):
    return v.name if hasattr(v, "name") else v


@pytest.mark.parametrize("preset", experiments.PRESETS)
@pytest.mark.parametrize("dob", experiments.DOB_VARIANTS)
def test_every_variant_flies_the_named_q_on_every_preset(preset, dob):
    base = experiments.preset(preset)
    s = experiments.configure(base, dob)
    for name in _slots(s):
        slot, before = getattr(s, name), getattr(base, name)
        if dob in ("none", "oracle"):
            assert slot.mode.name == dob, name
            continue
        assert slot.mode.name == "observer", name
        for field, value in NAMED_Q[dob].items():
            assert _value(getattr(slot.q, field)) == value, (name, field)
        # what the variant does not define stays the scenario's
        assert slot.q.cutoff == before.q.cutoff and slot.q.fundamental == before.q.fundamental
    if preset == "helix_af":  # the nested loops: no attitude DOB is switched on
        assert s.attitude_dob.mode.name == "none"
    assert experiments.dob_variant(s) == dob


@pytest.mark.parametrize("preset", experiments.PRESETS)
def test_given_options_reach_every_slot_and_cutoff_only_the_position_dob(preset):
    base = experiments.preset(preset)
    s = experiments.configure(base, "thesis", n_bandpass=3, bandwidth=20.0, cutoff=7.0)
    b = experiments.configure(base, "binomial", order=3)
    for name in _slots(s):
        q = getattr(s, name).q
        assert (_value(q.kind), q.n_bandpass, q.bandwidth) == ("thesis", 3, 20.0)
        assert _value(getattr(b, name).q.kind) == "binomial" and getattr(b, name).q.order == 3
    assert s.position_dob.q.cutoff == 7.0
    if "attitude_dob" in _slots(s):
        assert s.attitude_dob.q.cutoff == base.attitude_dob.q.cutoff


def test_thesis_on_helix_af_is_not_the_classical_dob():
    # the bug: helix_af's n_bandpass = 0 was kept, so 'thesis' flew the classical DOB
    base = experiments.preset("helix_af")
    base.duration = 3.0
    thesis = experiments.run_summary(experiments.configure(base, "thesis"), 1.0)
    notch = experiments.run_summary(experiments.configure(base, "notch"), 1.0)
    classical = experiments.run_summary(experiments.configure(base, "classical"), 1.0)
    assert thesis["status"] == notch["status"] == classical["status"] == "ok"
    assert thesis["rms"]["x"] != classical["rms"]["x"]
    assert notch["rms"]["x"] != classical["rms"]["x"]


@pytest.mark.parametrize("dob, option, value", [
    ("thesis", "order", 3), ("notch", "order", 2),
    ("classical", "n_bandpass", 5), ("classical", "bandwidth", 30.0), ("classical", "order", 2),
    ("binomial", "n_bandpass", 3), ("binomial", "bandwidth", 10.0),
    ("none", "n_bandpass", 5), ("none", "bandwidth", 20.0), ("none", "order", 2),
    ("none", "cutoff", 5.0), ("oracle", "cutoff", 5.0), ("oracle", "bandwidth", 20.0),
])
def test_options_the_variant_does_not_use_are_refused(dob, option, value):
    with pytest.raises(ValueError, match=rf"^{option} \({value!r}\) does not apply to the "
                                         rf"'{dob}' DOB variant"):
        experiments.configure(experiments.preset("hover"), dob, **{option: value})


@pytest.mark.parametrize("dob", ["thesis", "notch"])
def test_zero_band_passes_is_the_classical_variant_not_this_one(dob):
    with pytest.raises(ValueError, match=r"n_bandpass \(0\) must be >= 1 .*'classical'"):
        experiments.configure(experiments.preset("hover"), dob, n_bandpass=0)


def test_a_window_past_the_end_of_the_run_is_an_error():
    s = experiments.preset("hover")
    s.duration = 2.0
    with pytest.raises(ValueError, match=r"window_start \(5 s\) is past the end of the run: "
                                         r"duration 2 s, last step at t = 1.999 s"):
        experiments.run_summary(s, 5.0)
    log = qr.simulate(s)
    with pytest.raises(ValueError, match=r"window_start \(2 s\) is past the end of the run: "
                                         r"2000 steps, the last at t = 1.999 s"):
        experiments.summarize(log, 2.0)
    assert experiments.summarize(log, 1.999)["status"] == "ok"  # the last step alone
    with pytest.raises(ValueError, match=r"window_start \(nan\) must be a finite number"):
        experiments.run_summary(s, math.nan)


def test_a_diverged_run_still_summarises_as_nan():
    s = experiments.configure(experiments.preset("hover"), "none")
    s.duration = 3.0
    s.periodic = qr.PeriodicDisturbance.constant([0, 0, 0, 400.0, 0, 0])
    r = experiments.run_summary(s, 2.5)  # it diverges before the window
    assert r["status"].startswith("diverged") and math.isnan(r["rms"]["x"])


@pytest.mark.parametrize("seed", [-1, 2**64, 1.5, "3", True])
def test_seeds_outside_the_uint64_range_are_refused(seed):
    with pytest.raises(ValueError, match=r"must be an integer in 0 \.\. 2\*\*64 - 1"):
        experiments.check_seed(seed)
    assert experiments.check_seed(2**64 - 1) == 2**64 - 1
