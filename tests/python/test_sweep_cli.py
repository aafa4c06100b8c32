"""``quadrobust sweep``: the table it writes is the Python sweep's, values are parsed to
the field types, and every bad argument exits non-zero with a message, no traceback."""

import argparse
import json
import subprocess
import sys

import pandas as pd
import pytest

import quadrobust as qr
from quadrobust import experiments
from quadrobust.sweep_cli import add_sweep_parser, parse_seeds, parse_value, run_sweep_command


def _parser():
    parser = argparse.ArgumentParser(prog="quadrobust")
    add_sweep_parser(parser.add_subparsers(dest="command", required=True))
    return parser


def _run(argv):
    return run_sweep_command(_parser().parse_args(["sweep", *argv]))


def _wired():
    from quadrobust import cli
    return any(isinstance(a, argparse._SubParsersAction) and "sweep" in a.choices
               for a in cli.build_parser()._actions)


def test_values_are_read_as_int_float_bool_or_string():
    assert [parse_value(v) for v in ("3", "-2", "2.5", "1e-3", "true", "False", "observer")] == \
        [3, -2, 2.5, 1e-3, True, False, "observer"]
    assert type(parse_value("3")) is int and type(parse_value("3.0")) is float
    assert parse_seeds("3") == [1, 2, 3] and parse_seeds("5:8") == [5, 6, 7]
    assert parse_seeds("4,7,9") == [4, 7, 9] and parse_seeds("7,") == [7]


def test_csv_table_is_the_python_sweep(tmp_path, capsys):
    out = tmp_path / "sweep.csv"
    assert _run(["hover", "--grid", "position_dob.q.n_bandpass=0,3", "--grid",
                 "position_dob.q.bandwidth=20,30", "--seeds", "2", "--duration", "6",
                 "--workers", "2", "--no-progress", "--out", str(out)]) == 0
    std = capsys.readouterr()
    print(std.out.strip())
    assert "8 runs (4 grid points x 2 seeds, 8 ok)" in std.out and str(out) in std.out
    assert std.err == ""  # --no-progress
    table = pd.read_csv(out)
    base = experiments.preset("hover")  # no --dob: the preset's observers
    base.duration = 6.0
    expected = qr.sweep(base, {"position_dob.q.n_bandpass": [0, 3],
                               "position_dob.q.bandwidth": [20, 30]},
                        seeds=[1, 2], window_start=1.5)  # min(5, duration / 4), as `run`
    pd.testing.assert_frame_equal(table.drop(columns="wall_seconds"),
                                  expected.drop(columns="wall_seconds"), check_exact=True)


def test_json_keeps_bools_and_strings_and_stdout_gets_csv(tmp_path, capsys):
    out = tmp_path / "s.json"
    assert _run(["hover", "--grid", "wind.turbulence_enabled=true,false", "--grid",
                 "attitude_dob.mode=none,observer", "--duration", "6", "--out", str(out)]) == 0
    rows = json.loads(out.read_text())
    assert [(r["wind.turbulence_enabled"], r["attitude_dob.mode"]) for r in rows] == \
        [(True, "none"), (True, "observer"), (False, "none"), (False, "observer")]
    assert all(r["seed"] == 1 and r["status"] == "ok" for r in rows)
    # both fields reached the scenario: every combination flies differently
    assert len({r["rms_x"] for r in rows}) == 4
    capsys.readouterr()
    assert _run(["hover", "--dob", "none", "--grid", "duration=6", "--seeds", "4,"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith("duration,seed,status,rms_x") and lines[1].startswith("6,4,ok,")
    base = experiments.configure(experiments.preset("hover"), "none")
    base.duration = 6.0
    # the window is the base run's (preset: 20 s -> t >= 5 s), whatever the grid sets
    expected = qr.sweep(base, {"duration": [6]}, seeds=[4], window_start=5.0)
    assert float(lines[1].split(",")[3]) == float(expected.rms_x[0])  # --dob none reached it


@pytest.mark.skipif(not hasattr(qr.Scenario, "helix_af"), reason="chapter 6 stack not bound yet")
def test_dob_and_stack_options_set_the_starting_scenario(tmp_path, capsys):
    out = tmp_path / "s.csv"
    assert _run(["helix_af", "--dob", "classical", "--allocation", "analytical", "--grid",
                 "position_dob.q.cutoff=5,10", "--duration", "6", "--out", str(out)]) == 0
    base = experiments.configure(experiments.preset("helix_af"), "classical")
    dob = base.attitude_dob
    dob.mode = "none"  # the nested loops have no velocity DOB, as `quadrobust run`
    base.attitude_dob = dob
    base = experiments.configure_stack(base, allocation="analytical")
    base.duration = 6.0
    expected = qr.sweep(base, {"position_dob.q.cutoff": [5, 10]}, window_start=1.5)
    table = pd.read_csv(out)
    pd.testing.assert_frame_equal(table.drop(columns="wall_seconds"),
                                  expected.drop(columns="wall_seconds"), check_exact=True)
    assert table.rms_x[0] != table.rms_x[1]


@pytest.mark.parametrize("argv, needle", [
    (["--grid", "position_dob.q.n_bandpas=0,3"],
     "QFilterParams has no field 'n_bandpas'; valid: kind, cutoff, fundamental, n_bandpass"),
    (["--grid", "positon_dob.n_bandpass=3"], "Scenario has no field 'positon_dob'; valid: nominal"),
    (["--grid", "position_dob.n_bandpass=2.5"], "cannot set 2.5 (float); the field takes int"),
    (["--grid", "position_dob.mode=sometimes"], "DobMode ('sometimes') must be one of"),
    (["--grid", "position_dob.n_bandpass=-1"], "n_bandpass"),
    (["--grid", "duration=6", "--grid", "duration=7"], "--grid duration is given more than once"),
    (["--grid", "duration=6", "--out", "table.xlsx"], "must end in .csv, .parquet, .json"),
    (["--grid", "duration=6", "--out", "/no/such/dir/t.csv"], "does not exist"),
    (["--grid", "duration=6", "--duration", "-1"], "--duration (-1.0) must be > 0"),
    (["--grid", "duration=6", "--workers", "0"], "--workers (0) must be >= 1"),
    (["--grid", "duration=6", "--window-start", "-1"], "--window-start (-1.0) must be >= 0"),
])
def test_bad_values_exit_2_with_the_reason(argv, needle, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert _run(["hover", *argv]) == 2
    std = capsys.readouterr()
    assert needle in std.err and std.err.startswith("quadrobust: error: ")
    assert "Traceback" not in std.err and std.out == ""
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_parquet_without_pyarrow_is_a_clear_error(tmp_path, capsys, monkeypatch):
    import importlib.util
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "pyarrow" else real(name, *a))
    assert _run(["hover", "--grid", "duration=6", "--out", str(tmp_path / "t.parquet")]) == 2
    assert "writing .parquet needs pyarrow (pip install pyarrow)" in capsys.readouterr().err


@pytest.mark.parametrize("argv, needle", [
    ([], "the following arguments are required: --grid"),
    (["--grid", "duration"], "must look like PATH=V1,V2,..."),
    (["--grid", "duration=6,"], "every value after '=' must be non-empty"),
    (["--grid", "duration=6", "--seeds", "0"], "the seed count must be >= 1"),
    (["--grid", "duration=6", "--seeds", "many"], "must be a count N"),
    (["--grid", "duration=6", "--dob", "magic"], "invalid choice: 'magic'"),
])
def test_malformed_arguments_are_usage_errors(argv, needle, capsys):
    with pytest.raises(SystemExit) as exit_:
        _parser().parse_args(["sweep", "hover", *argv])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert needle in err and "usage: quadrobust sweep" in err and "Traceback" not in err


def test_interrupted_sweep_writes_what_finished_and_exits_130(tmp_path, capsys, monkeypatch):
    sweep_module = sys.modules["quadrobust.sweep"]  # the attribute quadrobust.sweep is the function
    real = sweep_module.sweep

    def stopped_after_two(*args, **kwargs):  # what sweep() returns after Ctrl-C
        frame = real(*args, **kwargs).iloc[:2].copy()
        frame.attrs.update(interrupted=True, runs_total=3)
        return frame

    monkeypatch.setattr(sweep_module, "sweep", stopped_after_two)
    out = tmp_path / "part.csv"
    assert _run(["hover", "--grid", "duration=6", "--seeds", "3", "--out", str(out)]) == 130
    assert "interrupted; wrote the 2 of 3 runs that finished" in capsys.readouterr().err
    assert pd.read_csv(out).seed.tolist() == [1, 2]


# ---- through the real entry point, once quadrobust.cli wires the subcommand ----------

@pytest.mark.skipif(not _wired(), reason="quadrobust.cli does not wire `sweep` yet")
def test_shell_command(tmp_path):
    out = tmp_path / "s.csv"
    done = subprocess.run([sys.executable, "-m", "quadrobust", "sweep", "hover", "--grid",
                           "position_dob.q.n_bandpass=0,3", "--seeds", "2", "--duration", "6",
                           "--out", str(out)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "4 runs" in done.stdout and len(pd.read_csv(out)) == 4


@pytest.mark.skipif(not _wired(), reason="quadrobust.cli does not wire `sweep` yet")
@pytest.mark.parametrize("argv", [["hover", "--grid", "position_dob.n_bandpas=3"],
                                  ["hover", "--grid", "duration"], ["hover"],
                                  ["hover", "--grid", "duration=6", "--out", "t.xlsx"]])
def test_shell_bad_arguments_exit_nonzero_without_traceback(argv, tmp_path):
    done = subprocess.run([sys.executable, "-m", "quadrobust", "sweep", *argv],
                          capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 2
    assert "error" in done.stderr and "Traceback" not in done.stderr


# ---- issue 11: windows, seeds, errors inside runs --------------------------------------

@pytest.mark.parametrize("argv, needle", [
    (["--grid", "position_dob.q.n_bandpass=0,3", "--duration", "6", "--window-start", "10"],
     "--window-start: window_start (10 s) is past the end of the run: duration 6 s, last step "
     "at t = 5.999 s"),
    (["--grid", "duration=4,8", "--window-start", "5"],
     "sweep run duration=4, seed=1: window_start (5 s) is past the end of the run: duration 4 s"),
    (["--grid", "duration=6", "--window-start", "inf"], "--window-start (inf) must be >= 0 and finite"),
    (["--grid", "duration=6", "--duration", "inf"], "--duration (inf) must be > 0 and finite"),
    (["--grid", "seed=1,2"], "sweep grid 'seed': the seeds come from seeds= (--seeds"),
    (["--grid", "duration=-6"], "sweep run duration=-6, seed=1: "),
    (["--grid", "position_dob.q.n_bandpass=99999999999"],
     "99999999999 is out of the field's integer range"),
])
def test_a_window_past_the_run_and_bad_points_exit_2_before_any_run(argv, needle, capsys,
                                                                     tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert _run(["hover", *argv, "--out", "t.csv"]) == 2
    std = capsys.readouterr()
    assert needle in std.err and std.err.startswith("quadrobust: error: ")
    assert std.err.count("\n") == 1 and std.out == ""
    assert list(tmp_path.iterdir()) == []  # nothing ran, nothing written


@pytest.mark.parametrize("text", ["-1:3", "5,-2", f"{2**64}", f"{2**64 - 1}:{2**64 + 1}",
                                  f"{2**64},", "1000000000"])
def test_seeds_outside_the_uint64_range_are_usage_errors(text, capsys):
    with pytest.raises(SystemExit) as exit_:
        _parser().parse_args(["sweep", "hover", "--grid", "duration=6", f"--seeds={text}"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "each in 0 .. 2**64 - 1" in err or "seeds; at most 100000" in err
    assert "Traceback" not in err
    assert parse_seeds(f"{2**64 - 1},") == [2**64 - 1]
    assert parse_seeds(f"{2**64 - 2}:{2**64}") == [2**64 - 2, 2**64 - 1]


def test_an_error_inside_a_run_names_its_grid_point_and_seed(capsys, monkeypatch):
    mc = sys.modules["quadrobust.monte_carlo"]  # where the sweep's tasks fly their runs
    real = mc.run_batch

    def fails_on_seed_2(jobs, window_start):
        if any(scenario.seed == 2 for _, scenario in jobs):
            raise MemoryError("std::bad_alloc")
        return real(jobs, window_start)

    monkeypatch.setattr(mc, "run_batch", fails_on_seed_2)
    assert _run(["hover", "--grid", "position_dob.q.n_bandpass=3", "--seeds", "2",
                 "--duration", "2", "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("quadrobust: error: out of memory (sweep run "
                          "position_dob.q.n_bandpass=3, seed=2: std::bad_alloc)")
    assert err.count("\n") == 1


def test_sweep_dob_is_applied_after_the_attitude_stack_as_run_does(capsys):
    # helix_af with the sliding-mode controller has an attitude DOB slot: --dob sets it too
    assert _run(["helix_af", "--dob", "thesis", "--attitude", "smc", "--grid", "duration=2",
                 "--window-start", "1"]) == 0
    row = capsys.readouterr().out.strip().splitlines()[1].split(",")
    stack = experiments.configure_stack(experiments.preset("helix_af"), attitude="smc")
    base = experiments.configure(stack, "thesis")
    assert base.attitude_dob.mode.name == "observer" and base.attitude_dob.q.n_bandpass == 5
    expected = qr.sweep(base, {"duration": [2]}, seeds=[1], window_start=1.0)
    assert float(row[3]) == float(expected.rms_x[0])
