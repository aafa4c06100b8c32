"""Sweeps: grid expansion, dotted paths, errors, and the same numbers on any executor."""

import multiprocessing
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest

import quadrobust as qr
from quadrobust.sweep import expand_grid, get_path, set_path


@pytest.fixture(scope="module")
def base():
    s = qr.Scenario.hover()
    s.duration = 6.0
    return s


def test_expand_grid_is_the_cartesian_product():
    points = expand_grid({"a": [1, 2], "b": ["x", "y", "z"]})
    assert len(points) == 6 and points[0] == {"a": 1, "b": "x"} and points[-1] == {"a": 2, "b": "z"}
    with pytest.raises(ValueError, match="'a' has no values"):
        expand_grid({"a": []})


def test_dotted_paths_reach_nested_fields_and_dob_shortcuts(base):
    s = qr.Scenario.hover()
    set_path(s, "position_dob.n_bandpass", 3)
    assert s.position_dob.q.n_bandpass == 3 and get_path(s, "position_dob.q.n_bandpass") == 3
    set_path(s, "position_control.max_tilt", 0.4)
    assert s.position_control.max_tilt == 0.4
    set_path(s, "attitude_dob.mode", "none")
    assert s.attitude_dob.mode == qr.DobMode.none
    with pytest.raises(ValueError, match=r"no field 'n_bandpas'.*valid: .*n_bandpass"):
        set_path(s, "position_dob.n_bandpas", 3)
    with pytest.raises(ValueError, match="Scenario has no field 'positon_dob'"):
        get_path(s, "positon_dob.n_bandpass")


def test_sweep_rows_columns_and_bad_values(base):
    df = qr.sweep(base, {"position_dob.n_bandpass": [0, 3], "position_dob.bandwidth": [20.0, 30.0]},
                  seeds=[1, 2])
    assert len(df) == 8
    assert {"position_dob.n_bandpass", "position_dob.bandwidth", "seed", "status", "rms_x",
            "max_psi", "xy_hull_area", "wall_seconds"} <= set(df.columns)
    assert (df.status == "ok").all() and (df.rms_x > 0).all()
    assert not df.attrs["interrupted"]
    with pytest.raises(ValueError, match="n_bandpass"):
        qr.sweep(base, {"position_dob.n_bandpass": [-1]})


def test_same_seeds_same_numbers_on_any_executor(base):
    grid = {"position_dob.n_bandpass": [0, 5]}
    threads = qr.sweep(base, grid, seeds=[1, 2])
    with ThreadPoolExecutor(max_workers=1) as one:
        serial = qr.sweep(base, grid, seeds=[1, 2], executor=one)
    # spawn: fork() of a process that has run threads is unsafe (and warns on Python >= 3.12)
    with ProcessPoolExecutor(max_workers=2, mp_context=multiprocessing.get_context("spawn")) as processes:
        procs = qr.sweep(base, grid, seeds=[1, 2], executor=processes)
    cols = [c for c in threads.columns if c.startswith(("rms_", "max_"))]
    np.testing.assert_array_equal(threads[cols].to_numpy(), serial[cols].to_numpy())
    np.testing.assert_array_equal(threads[cols].to_numpy(), procs[cols].to_numpy())
    assert threads.loc[0, "rms_x"] != threads.loc[1, "rms_x"]  # seeds differ
