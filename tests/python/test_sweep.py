"""Sweeps: grid expansion, dotted paths, errors, progress bars, Ctrl-C, and the same
numbers on any executor (threads, spawned processes, a Dask cluster)."""

import copy
import multiprocessing
import os
import pickle
import signal
import sys
import threading
import time
from concurrent.futures import Executor, Future, ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pandas as pd
import pytest

import quadrobust as qr
from quadrobust.experiments import run_summary
from quadrobust.progress import progress_bar, progress_default
from quadrobust.sweep import SweepInterrupted, expand_grid, get_path, save_table, set_path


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


# ---- values of the wrong type, tables on disk ------------------------------------------

def test_wrong_value_type_says_what_the_field_takes():
    s = qr.Scenario.hover()
    with pytest.raises(TypeError, match=r"'position_dob.n_bandpass': cannot set 2.5 \(float\); "
                                        r"the field takes int \(now 5\)"):
        set_path(s, "position_dob.n_bandpass", 2.5)
    with pytest.raises(ValueError, match=r"sweep path 'position_dob.mode': DobMode \('bogus'\)"):
        set_path(s, "position_dob.mode", "bogus")
    assert s.position_dob.q.n_bandpass == 5  # untouched


def test_tables_round_trip_exactly_and_bad_outputs_are_refused(base, tmp_path, monkeypatch):
    import json
    import pandas as pd

    df = qr.sweep(base, {"position_dob.mode": ["none", "observer"]}, seeds=[3])
    back = pd.read_csv(save_table(df, tmp_path / "s.csv"))
    pd.testing.assert_frame_equal(back, df, check_exact=True)
    rows = json.loads(save_table(df, tmp_path / "s.json").read_text())
    assert [r["rms_x"] for r in rows] == df.rms_x.tolist()  # float-exact, not 10 digits
    assert rows[0]["position_dob.mode"] == "none" and rows[1]["seed"] == 3
    with pytest.raises(ValueError, match=r"must end in \.csv, \.parquet, \.json"):
        save_table(df, tmp_path / "s.xlsx")
    with pytest.raises(ValueError, match="does not exist"):
        save_table(df, tmp_path / "missing" / "s.csv")
    import importlib.util
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "pyarrow" else real(name, *a))
    with pytest.raises(ValueError, match=r"\.parquet needs pyarrow"):
        save_table(df, tmp_path / "s.parquet")


# ---- progress bars --------------------------------------------------------------------

def test_progress_bar_draws_only_when_asked_or_watched(base, capsys, monkeypatch):
    grid = {"position_dob.n_bandpass": [0, 3]}
    qr.sweep(base, grid, seeds=[1, 2], progress=True)
    err = capsys.readouterr().err
    print(err.replace("\r", "\n").strip().splitlines()[-1])
    assert "sweep" in err and "4/4" in err and "100%" in err
    qr.sweep(base, grid, seeds=[1], progress=False)
    assert capsys.readouterr().err == ""
    # default: stderr here is captured (not a terminal), so no bar ...
    assert not progress_default()
    qr.sweep(base, grid, seeds=[1])
    assert capsys.readouterr().err == ""

    # ... and a terminal turns it on
    class Tty:
        def isatty(self):
            return True

    monkeypatch.setattr(sys, "stderr", Tty())
    assert progress_default()


def test_progress_helper_counts_even_when_hidden(capsys):
    with progress_bar(5, "reproduce", enabled=False) as bar:
        for _ in range(5):
            bar.update(1)
    assert bar.n == 5 and not bar.enabled and capsys.readouterr().err == ""
    with pytest.raises(KeyboardInterrupt), progress_bar(3, "reproduce", enabled=True) as shown:
        shown.update(2)
        raise KeyboardInterrupt
    err = capsys.readouterr().err
    assert shown.n == 2 and "reproduce" in err and "2/3" in err  # closed, and left at 2/3


# ---- Ctrl-C ---------------------------------------------------------------------------

class _StallingExecutor(Executor):
    """Runs the first ``finish`` jobs at submission, never starts the others, and once
    all ``total`` are submitted sends SIGINT to the main thread (a real Ctrl-C)."""

    def __init__(self, finish, total):
        self.finish, self.total, self.submitted, self.stalled = finish, total, 0, []

    def submit(self, fn, *args, **kwargs):
        future = Future()
        if self.submitted < self.finish:
            future.set_result(fn(*args, **kwargs))
        else:
            self.stalled.append(future)
        self.submitted += 1
        if self.submitted == self.total:
            threading.Timer(0.2, signal.pthread_kill,
                            (threading.main_thread().ident, signal.SIGINT)).start()
        return future


def test_ctrl_c_returns_and_saves_what_finished(base, tmp_path):
    import pandas as pd

    grid = {"position_dob.n_bandpass": [0, 3, 5]}
    pool = _StallingExecutor(finish=4, total=6)
    with pytest.warns(SweepInterrupted, match=r"the 4 of 6 runs that finished; saved to .*part"):
        df = qr.sweep(base, grid, seeds=[1, 2], executor=pool, save_partial=tmp_path / "part.csv",
                      batch_size=1)
    assert df.attrs["interrupted"] and df.attrs["runs_total"] == 6 and len(df) == 4
    assert df["position_dob.n_bandpass"].tolist() == [0, 0, 3, 3]
    assert df.seed.tolist() == [1, 2, 1, 2]
    assert all(f.cancelled() for f in pool.stalled)  # the runs not started never will be
    saved = pd.read_csv(tmp_path / "part.csv")
    pd.testing.assert_frame_equal(saved, df, check_exact=True)
    full = qr.sweep(base, grid, seeds=[1, 2])
    pd.testing.assert_frame_equal(df.drop(columns="wall_seconds"),
                                  full.iloc[:4].drop(columns="wall_seconds"), check_exact=True)


def test_nothing_finished_gives_an_empty_table_with_the_columns(base):
    pool = _StallingExecutor(finish=0, total=2)
    with pytest.warns(SweepInterrupted, match="the 0 of 2 runs"):
        df = qr.sweep(base, {"duration": [6.0]}, seeds=[1, 2], executor=pool, batch_size=1)
    assert len(df) == 0 and {"duration", "seed", "rms_x", "wall_seconds"} <= set(df.columns)


# ---- same numbers on any executor; pickling; speed-up ----------------------------------

def _numbers(df):
    return df.drop(columns="wall_seconds")


def test_scenarios_and_results_pickle_cleanly(base):
    s = copy.deepcopy(base)
    set_path(s, "position_dob.q.bandwidth", 20.0)
    back = pickle.loads(pickle.dumps(s))
    assert back == s and back.position_dob.q.bandwidth == 20.0
    summary = run_summary(s, 5.0)
    assert pickle.loads(pickle.dumps(summary)) == summary
    df = qr.sweep(base, {"position_dob.n_bandpass": [0, 3]}, seeds=[1])
    again = pickle.loads(pickle.dumps(df))
    pd.testing.assert_frame_equal(again, df, check_exact=True)
    assert again.attrs == {"interrupted": False, "runs_total": 2}


def test_one_or_two_threads_same_numbers_and_the_speed_up(base):
    s = copy.deepcopy(base)
    s.duration = 20.0
    grid = {"position_dob.n_bandpass": [0, 3, 5], "position_dob.bandwidth": [20.0, 30.0]}
    times = {}
    frames = {}
    for workers in (1, 2):
        with ThreadPoolExecutor(max_workers=workers) as pool:
            t0 = time.perf_counter()
            frames[workers] = qr.sweep(s, grid, seeds=[1, 2], executor=pool)
            times[workers] = time.perf_counter() - t0
    pd.testing.assert_frame_equal(_numbers(frames[1]), _numbers(frames[2]), check_exact=True)
    print(f"12 runs of 20 s: 1 thread {times[1]:.3f} s, 2 threads {times[2]:.3f} s, "
          f"speed-up {times[1] / times[2]:.2f}x on {os.cpu_count()} cores")


def test_dask_local_cluster_gives_the_threaded_numbers(base):
    distributed = pytest.importorskip("distributed")
    # N > 0 at both points: with N = 0 (classical DOB) the bandwidth would change nothing
    grid = {"position_dob.n_bandpass": [3, 5], "position_dob.bandwidth": [20.0, 30.0]}
    seeds = [1, 2]
    threads = qr.sweep(base, grid, seeds=seeds)
    t0 = time.perf_counter()
    # dashboard_address=None turns the dashboard off, but the scheduler's HTTP server
    # (health, metrics) would still take port 8787; when another run (a parallel pytest)
    # holds it, distributed warns and leaks a socket. Port 0 = any free port.
    http_anywhere = {"dashboard_address": "127.0.0.1:0"}
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None, scheduler_kwargs=http_anywhere) as cluster, \
            distributed.Client(cluster) as client:
        started = time.perf_counter() - t0
        t1 = time.perf_counter()
        dask = qr.sweep(base, grid, seeds=seeds, executor=client.get_executor())
        ran = time.perf_counter() - t1
        workers = len(client.scheduler_info()["workers"])
    total = time.perf_counter() - t0
    print(f"dask LocalCluster: {workers} worker processes up in {started:.2f} s, "
          f"{len(dask)} runs in {ran:.2f} s, closed after {total:.2f} s")
    assert workers == 2 and cluster.status.name == "closed"
    pd.testing.assert_frame_equal(_numbers(dask), _numbers(threads), check_exact=True)
    assert dask.rms_x.nunique() == len(dask)  # seeds and grid points really differ


# ---- issue 11: seeds, windows and errors name the run ----------------------------------

@pytest.mark.parametrize("seeds", [[-5], [1, 2**64], [1.5], ["2"]])
def test_seeds_outside_the_uint64_range_are_refused_before_any_run(base, seeds):
    with pytest.raises(ValueError, match=r"sweep seed \(.*\) must be an integer in 0 \.\. 2\*\*64 - 1"):
        qr.sweep(base, {"duration": [6.0]}, seeds=seeds)


def test_a_grid_seed_would_be_overwritten_so_it_is_refused(base):
    with pytest.raises(ValueError, match="sweep grid 'seed'"):
        qr.sweep(base, {"seed": [1, 2]})


def test_a_window_past_a_runs_end_names_the_grid_point_before_any_run(base):
    started = []
    with ThreadPoolExecutor(1) as pool:
        class Watching(Executor):
            def submit(self, fn, *args, **kwargs):
                started.append(args)
                return pool.submit(fn, *args, **kwargs)

        with pytest.raises(ValueError, match=r"^sweep run duration=3.0, seed=1: window_start "
                                             r"\(5 s\) is past the end of the run: duration 3 s"):
            qr.sweep(base, {"duration": [6.0, 3.0]}, executor=Watching())
    assert started == []


def test_an_invalid_grid_point_is_named(base):
    with pytest.raises(ValueError, match=r"^sweep run position_dob.q.cutoff=-1.0, seed=2: .*cutoff"):
        qr.sweep(base, {"position_dob.q.cutoff": [5.0, -1.0]}, seeds=[2])
    with pytest.raises(ValueError, match=r"'position_dob.n_bandpass': 4294967296 is out of the "
                                         r"field's integer range"):
        qr.sweep(base, {"position_dob.n_bandpass": [2**32]})


def test_an_exception_inside_a_run_names_its_grid_point_and_seed(base, monkeypatch):
    mc = sys.modules["quadrobust.monte_carlo"]
    real = mc.run_batch

    def broken(jobs, window_start):
        for _, scenario in jobs:
            if scenario.position_dob.q.n_bandpass == 3 and scenario.seed == 2:
                raise RuntimeError("solver failed")
        return real(jobs, window_start)

    monkeypatch.setattr(mc, "run_batch", broken)
    with pytest.raises(RuntimeError, match=r"^sweep run position_dob.n_bandpass=3, seed=2: "
                                           r"solver failed$"):
        qr.sweep(base, {"position_dob.n_bandpass": [0, 3]}, seeds=[1, 2], batch_size=1)
    # in a task of several runs the message names the task's first and last run
    with pytest.raises(RuntimeError, match=r"^sweep runs position_dob.n_bandpass=3, seed=1 \.\. "
                                           r"position_dob.n_bandpass=3, seed=2: solver failed$"):
        qr.sweep(base, {"position_dob.n_bandpass": [0, 3]}, seeds=[1, 2], batch_size=2)


def test_every_batch_size_gives_the_per_run_numbers(base):
    grid = {"position_dob.n_bandpass": [0, 3], "position_dob.q.cutoff": [8.0, 12.0]}
    tables = [_numbers(qr.sweep(base, grid, seeds=[1, 2, 3], batch_size=b)) for b in (None, 1, 5, 100)]
    for t in tables[1:]:
        pd.testing.assert_frame_equal(t, tables[0], check_exact=True)
    # each row is what run_summary gives for that run alone
    for row in tables[0].itertuples():
        s = copy.deepcopy(base)
        q = s.position_dob.q
        q.n_bandpass, q.cutoff = row._1, row._2
        s.position_dob.q = q
        s.seed = row.seed
        alone = run_summary(s, 5.0)
        assert (row.rms_x, row.max_psi, row.status) == (alone["rms"]["x"], alone["max"]["psi"], alone["status"])
    with pytest.raises(ValueError, match=r"sweep batch_size \(0\) must be an integer >= 1"):
        qr.sweep(base, grid, batch_size=0)


def test_metrics_only_and_decimated_runs_sweep_with_any_window(base):
    # the window is computed in the loop, so no full-rate log is needed for it
    df = qr.sweep(base, {"log_series": [True, False], "log_every": [1, 10]}, window_start=1.5)
    assert (df.status == "ok").all()
    metrics = df.drop(columns=["log_series", "log_every", "wall_seconds"])
    assert (metrics.nunique() == 1).all(), metrics
