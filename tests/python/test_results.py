"""Run results: named arrays, tidy DataFrame, save/load round trip, pickling, and a
loader that trusts nothing in the file."""

import hashlib
import json
import math
import os
import pickle
import re
import subprocess
import sys
import textwrap
import zipfile

import numpy as np
import pytest

import quadrobust as qr
from quadrobust import results


@pytest.fixture(scope="module")
def result():
    s = qr.Scenario.hover()
    s.duration = 3.0
    return qr.run(s)


@pytest.fixture(scope="module")
def saved(result, tmp_path_factory):
    return result.save(tmp_path_factory.mktemp("run") / "run.npz")


def test_named_arrays_and_dataframe(result):
    n = result.steps
    assert result.position.shape == (n, 3) and result.time.shape == (n,)
    df = result.to_dataframe()
    assert len(df) == n
    assert {"time_s", "x_m", "x_ref_m", "phi_rad", "U1_N", "omega4_rad_s", "D_X_m_s2",
            "Dhat_psi_rad_s2", "status"} <= set(df.columns)
    np.testing.assert_array_equal(df["z_m"].to_numpy(), result.position[:, 2])
    assert result.metrics(1.0)["status"] == "ok"


def test_save_load_round_trip_is_identical(result, saved):
    again = qr.RunResult.load(saved)
    state, loaded = result.log.__getstate__(), again.log.__getstate__()
    assert state.keys() == loaded.keys()
    for name, value in state.items():
        if isinstance(value, np.ndarray):
            assert loaded[name].dtype == value.dtype
            np.testing.assert_array_equal(loaded[name], value)
        else:  # NaN metrics (this 3 s run has no step in the 5 s window) count as equal
            assert type(loaded[name]) is type(value), name
            np.testing.assert_equal(loaded[name], value, err_msg=name)
    assert again.scenario == result.scenario
    a, b = again.metrics(1.0), result.metrics(1.0)
    assert a["rms"] == b["rms"] and a["max"] == b["max"] and a["xy_hull_area"] == b["xy_hull_area"]


@pytest.mark.parametrize("keep", [{"log_every": 7}, {"log_series": False}])
def test_decimated_and_metrics_only_runs_round_trip(keep, tmp_path):
    s = qr.Scenario.hover()
    s.duration = 6.0
    for k, v in keep.items():
        setattr(s, k, v)
    r = qr.run(s)
    again = qr.RunResult.load(r.save(tmp_path / "run.npz"))
    assert again.log.steps == 6000 and len(again.time) == len(r.time)
    np.testing.assert_array_equal(again.position, r.position)
    np.testing.assert_equal(again.log.__getstate__()["metrics"], r.log.__getstate__()["metrics"])
    assert again.metrics()["rms"] == r.metrics()["rms"]


def test_save_appends_the_suffix_and_leaves_no_partial_file(result, tmp_path):
    path = result.save(tmp_path / "run")
    assert path == tmp_path / "run.npz" and sorted(os.listdir(tmp_path)) == ["run.npz"]


def test_the_file_stores_the_scenario_as_json_not_a_pickle(saved):
    with zipfile.ZipFile(saved) as zf:
        names = {f"{k}.npy" for k, v in results._log_format().items() if isinstance(v, results._ArraySpec)}
        assert set(zf.namelist()) == {"meta.npy"} | names
    with np.load(saved, allow_pickle=False) as f:
        meta = json.loads(f["meta"].tobytes())
    assert meta["format"] == "quadrobust-run-3"
    assert qr.Scenario.from_dict(meta["scenario"]["scenario"]) == qr.RunResult.load(saved).scenario
    assert meta["arrays"]["position"] == {"dtype": "<f8", "shape": [3000, 3]}
    assert len(meta["sha256"]) == 64


def test_log_pickles(result):
    log = pickle.loads(pickle.dumps(result.log))
    np.testing.assert_array_equal(log.position, result.position)
    assert log.steps == result.steps


# ------------------------------------------------------------------ the damaged-file corpus


def _members(path):
    """The run file's arrays and its meta (parsed)."""
    with np.load(path, allow_pickle=False) as f:
        arrays = {k: f[k] for k in f.files}
    meta = json.loads(arrays.pop("meta").tobytes())
    return meta, arrays


def _write(path, meta, arrays, reseal=False):
    """A run file with this meta and these arrays; ``reseal``: with a matching checksum
    (so the check under test is not the checksum's)."""
    if reseal:
        meta = dict(meta)
        meta["sha256"] = results._digest(meta, arrays)
    raw = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    np.savez_compressed(path, meta=raw, **arrays)
    return path


def _edit_meta(change, reseal=True):
    def build(saved, target):
        meta, arrays = _members(saved)
        change(meta)
        return _write(target, meta, arrays, reseal)
    return build


def _edit_array(name, change, reseal=True, shape_in_meta=True):
    def build(saved, target):
        meta, arrays = _members(saved)
        arrays[name] = change(arrays[name])
        if shape_in_meta:
            meta["arrays"][name] = {"dtype": arrays[name].dtype.str, "shape": list(arrays[name].shape)}
        return _write(target, meta, arrays, reseal)
    return build


def _truncated(fraction):
    def build(saved, target):
        data = saved.read_bytes()
        target.write_bytes(data[: int(len(data) * fraction)])
        return target
    return build


def _flip_byte_in(member):
    """One byte of a member's compressed data changed in place (the zip's CRC catches it)."""
    def build(saved, target):
        data = bytearray(saved.read_bytes())
        with zipfile.ZipFile(saved) as zf:
            info = zf.getinfo(member)
        header = 30 + len(info.filename.encode()) + len(info.extra)
        data[info.header_offset + header + info.compress_size // 2] ^= 0xFF
        target.write_bytes(bytes(data))
        return target
    return build


def _old_format(saved, target):
    meta, arrays = _members(saved)
    old = {"format": "quadrobust-run-2", "version": "0.1.0", "steps": meta["log"]["steps"]}
    np.savez_compressed(target, meta=np.frombuffer(json.dumps(old).encode(), dtype=np.uint8),
                        scenario=np.frombuffer(pickle.dumps(qr.Scenario.hover()), dtype=np.uint8),
                        **arrays)
    return target


def _missing_array(saved, target):
    meta, arrays = _members(saved)
    del arrays["euler"]
    return _write(target, meta, arrays, reseal=False)


def _extra_member(saved, target):
    meta, arrays = _members(saved)
    return _write(target, meta, {**arrays, "x": np.ones(2)}, reseal=True)


def _scenario_42(meta):
    meta["scenario"] = 42


CORPUS = {
    "not a zip": (lambda saved, t: (t.write_text("time,x\n0,1\n"), t)[1], "not an .npz"),
    "empty file": (lambda saved, t: (t.write_bytes(b""), t)[1], "not an .npz"),
    "truncated to 10 %": (_truncated(0.1), "not an .npz"),
    "truncated to 99 %": (_truncated(0.99), "not an .npz"),
    "foreign npz": (lambda saved, t: (np.savez(t, x=np.arange(3)), t)[1], "no 'meta' member"),
    "foreign meta": (lambda saved, t: (np.savez(t, meta=np.frombuffer(b'{"format": "x"}', np.uint8)), t)[1],
                     "not a quadrobust run file"),
    "meta not JSON": (lambda saved, t: (np.savez(t, meta=np.frombuffer(b"\x00{[", np.uint8)), t)[1],
                      "meta is not JSON"),
    "meta a list": (lambda saved, t: (np.savez(t, meta=np.frombuffer(b"[1]", np.uint8)), t)[1],
                    "must be a JSON object"),
    "meta float64": (lambda saved, t: (np.savez(t, meta=np.zeros(4)), t)[1], "meta is <f8"),
    "old format 2 (pickled scenario)": (_old_format, "format quadrobust-run-2.*Re-save it"),
    "scenario 42": (_edit_meta(_scenario_42), r"scenario does not load: scenario \(42\) must be a dict"),
    "scenario bad field": (_edit_meta(lambda m: m["scenario"]["scenario"].update(dt=-1.0)),
                           r"scenario does not load: scenario\.dt"),
    "meta entry missing": (_edit_meta(lambda m: m.pop("log")), "missing log"),
    "meta entry unknown": (_edit_meta(lambda m: m.update(extra=1)), "unknown extra"),
    "log entry missing": (_edit_meta(lambda m: m["log"].pop("message")), "lacks the log entry 'message'"),
    "log entry unknown": (_edit_meta(lambda m: m["log"].update(colour=1)), "names 'colour'"),
    "log entry wrong type": (_edit_meta(lambda m: m["log"].update(steps="3000")), r"log\.steps \('3000'\)"),
    "huge steps": (_edit_meta(lambda m: m["log"].update(steps=10**7)), r"log\.steps \(10000000\)"),
    "huge steps, scenario to match": (
        _edit_meta(lambda m: (m["log"].update(steps=10**7, log_every=2),
                              m["scenario"]["scenario"].update(duration=1e4, log_every=2))),
        "the arrays have 3000 rows; a run of 10000000 steps keeping one step in 2 has 5000000"),
    "huge rows in the meta": (_edit_meta(lambda m: [a.update(shape=[10**7] + a["shape"][1:])
                                                    for a in m["arrays"].values()]),
                              "the arrays have 10000000 rows; a run of 3000 steps keeping every step has 3000"),
    "huge steps and rows, scenario to match": (
        _edit_meta(lambda m: (m["log"].update(steps=10**7, log_every=2),
                              m["scenario"]["scenario"].update(duration=1e4, log_every=2),
                              [a.update(shape=[5 * 10**6] + a["shape"][1:]) for a in m["arrays"].values()])),
        r"array time has shape \(3000,\), the meta says \(5000000,\)"),
    "beyond max_megabytes": (
        _edit_meta(lambda m: (m["log"].update(steps=10**8), m["scenario"]["scenario"].update(duration=1e5),
                              m["scenario"]["scenario"].update(max_log_megabytes=1e5),
                              [a.update(shape=[10**8] + a["shape"][1:]) for a in m["arrays"].values()])),
        r"the arrays need [0-9.]+ MiB, more than max_megabytes \(4096 MiB"),
    "rows disagree": (_edit_meta(lambda m: m["arrays"]["time"].update(shape=[2999])), "rows"),
    "dtype in the meta": (_edit_meta(lambda m: m["arrays"]["status"].update(dtype="<i8")),
                          r"arrays\.status\.dtype \('<i8'\) must be '<i4'"),
    "float32 array": (_edit_array("position", lambda a: a.astype(np.float32)),
                      r"arrays\.position\.dtype \('<f4'\)"),
    "complex array": (_edit_array("controls", lambda a: a.astype(complex)),
                      r"arrays\.controls\.dtype \('<c16'\)"),
    "float32 array, meta unchanged": (_edit_array("position", lambda a: a.astype(np.float32),
                                                  shape_in_meta=False), "array position is <f4"),
    "object array": (_edit_array("time", lambda a: a.astype(object), shape_in_meta=False),
                     "damaged file|array time is"),
    "fortran order": (_edit_array("position", np.asfortranarray, shape_in_meta=False), "Fortran order"),
    "wrong columns": (_edit_array("position", lambda a: a[:, :2]),
                      r"arrays\.position\.shape \(\[3000, 2\]\)"),
    "short array, meta unchanged": (_edit_array("position", lambda a: a[:100], shape_in_meta=False),
                                    r"array position has shape \(100, 3\), the meta says \(3000, 3\)"),
    "missing array": (_missing_array, "array euler listed in the meta is missing"),
    "extra member": (_extra_member, "unexpected member 'x.npy'"),
    "checksum: array changed": (_edit_array("position", lambda a: a + 1e-12, reseal=False),
                                "checksum mismatch"),
    "checksum: message changed": (_edit_meta(lambda m: m["log"].update(message="fine"), reseal=False),
                                  "checksum mismatch"),
    "checksum: not a string": (_edit_meta(lambda m: m.update(sha256=7), reseal=False), "checksum mismatch"),
    "byte flipped in an array": (_flip_byte_in("position.npy"), "damaged file"),
    "byte flipped in the meta": (_flip_byte_in("meta.npy"), "damaged file|meta is not JSON"),
}


@pytest.mark.parametrize("case", list(CORPUS))
def test_every_damaged_or_foreign_file_is_one_value_error_naming_the_file(case, saved, tmp_path):
    build, message = CORPUS[case]
    path = build(saved, tmp_path / "bad.npz")
    with pytest.raises(ValueError) as info:
        qr.RunResult.load(path)
    text = str(info.value)
    assert text.startswith(f"{path}: "), text
    assert message is None or re.search(message, text), text


def test_a_missing_file_stays_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError):
        qr.RunResult.load(tmp_path / "nothing.npz")


def test_save_refuses_a_log_its_scenario_cannot_have_made(result, tmp_path):
    other = qr.RunResult(result.log, qr.Scenario.hover())
    other.scenario.duration = 1.0  # 1000 steps; the log has 3000
    with pytest.raises(ValueError,
                       match=r"RunResult.save: the log does not fit its scenario: .*steps \(3000\)"):
        other.save(tmp_path / "x.npz")
    assert not list(tmp_path.iterdir())


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="needs RLIMIT_AS and /proc")
def test_huge_steps_fail_before_allocating(saved, tmp_path):
    """A small file claiming 1e7 steps (5.8 GB of log) must be refused before the log is
    allocated: run the load under an address-space limit of 1 GiB above what the
    interpreter already uses, where that allocation cannot succeed."""
    meta, arrays = _members(saved)
    meta["log"]["steps"] = 10**7
    meta["log"]["log_every"] = 2
    # A scenario of 1e7 steps that validates (it keeps every other step: 2.8 GB), so only the
    # size checks stand between the file and a 5.8 GB allocation of steps rows.
    meta["scenario"]["scenario"].update(duration=1e4, log_every=2)
    path = _write(tmp_path / "huge.npz", meta, arrays, reseal=True)
    script = textwrap.dedent(f"""
        import resource, quadrobust as qr
        qr.results._log_format()
        with open("/proc/self/status") as f:
            vm = [int(line.split()[1]) * 1024 for line in f if line.startswith("VmSize")][0]
        resource.setrlimit(resource.RLIMIT_AS, (vm + 2**30, resource.RLIM_INFINITY))
        try:
            qr.RunResult.load({str(path)!r})
        except ValueError as e:
            print("ValueError:", e)
        except BaseException as e:
            print("OTHER", type(e).__name__, e)
        else:
            print("LOADED")
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120,
                         env={**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"})
    assert out.stdout.startswith("ValueError:"), out.stdout + out.stderr
    assert "the arrays have 3000 rows; a run of 10000000 steps" in out.stdout, out.stdout


def test_checksum_covers_the_arrays_bytes(saved):
    meta, arrays = _members(saved)
    assert meta["sha256"] == results._digest(meta, arrays)
    arrays["time"] = arrays["time"].copy()
    arrays["time"][5] = np.nextafter(arrays["time"][5], 1.0)  # one ulp
    assert meta["sha256"] != results._digest(meta, arrays)
    assert hashlib.sha256(b"").hexdigest() != meta["sha256"]


def test_random_damage_is_a_value_error_or_loads_the_same_run(saved, tmp_path):
    """300 files cut, overwritten or spliced at random places (fixed seed): each either
    raises ValueError naming the file or, when the damage missed everything the file
    means (a zip header's version byte, say), loads the very same run."""
    import random

    data = saved.read_bytes()
    reference = qr.RunResult.load(saved).log.__getstate__()
    rng = random.Random(20240611)
    target = tmp_path / "damaged.npz"
    loaded = 0
    for i in range(300):
        damaged = bytearray(data)
        if i % 3 == 0:
            damaged = damaged[: rng.randrange(len(damaged))]
        elif i % 3 == 1:
            for _ in range(rng.randint(1, 4)):
                damaged[rng.randrange(len(damaged))] = rng.randrange(256)
        else:
            at = rng.randrange(len(damaged))
            damaged[at:at] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 50)))
        target.write_bytes(bytes(damaged))
        try:
            state = qr.RunResult.load(target).log.__getstate__()
        except ValueError as exc:
            assert str(exc).startswith(f"{target}: "), exc
            continue
        loaded += 1
        for name, value in reference.items():
            if isinstance(value, np.ndarray):
                np.testing.assert_array_equal(state[name], value)
            else:
                assert _same(state[name], value), name
    assert loaded < 30  # nearly every damage is noticed


def _same(a, b) -> bool:
    """Equality that counts NaN equal to NaN, through dicts and lists (a run's metrics
    hold NaN for what its window cannot give)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b
