"""The command line: the hover demo runs, reports physics that can be checked,
and bad arguments exit non-zero with a message rather than a traceback."""

import json
import subprocess
import sys

import pytest

from quadrobust.cli import main


def test_hover_json_reports_equilibrium_and_gust_statistics(capsys):
    assert main(["hover", "--duration", "2", "--json", "--gust", "moderate", "--seed", "3"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["steps"] == 2000
    assert report["calm_max_drift_m"] < 1e-9          # hover is an equilibrium
    assert report["imu_accel_mean_at_hover_m_s2"][2] == pytest.approx(9.8, abs=0.01)
    assert len(report["disturbed_final_offset_m"]) == 3
    # with no controller, gusts plus eq 8.1 move the vehicle measurably
    assert max(abs(v) for v in report["disturbed_final_offset_m"]) > 1e-3


def test_hover_text_output(capsys):
    assert main(["hover", "--duration", "0.5", "--gust", "none"]) == 0
    out = capsys.readouterr().out
    assert "open-loop flight" in out and "IMU at hover" in out


def test_same_seed_same_report(capsys):
    main(["hover", "--duration", "1", "--json", "--seed", "5"])
    a = json.loads(capsys.readouterr().out)
    main(["hover", "--duration", "1", "--json", "--seed", "5"])
    b = json.loads(capsys.readouterr().out)
    a.pop("wall_seconds"), b.pop("wall_seconds")
    assert a == b


@pytest.mark.parametrize("args", [["hover", "--duration", "-1"], ["hover", "--gust", "hurricane"],
                                  ["fly"], ["hover", "--altitude", "1.0"]])
def test_bad_arguments_exit_nonzero_without_traceback(args):
    done = subprocess.run([sys.executable, "-m", "quadrobust", *args], capture_output=True, text=True)
    assert done.returncode != 0
    assert "Traceback" not in done.stderr
    assert "error" in done.stderr


def test_reproduce_quick_writes_the_report_tables_and_figures(tmp_path):
    out = tmp_path / "rep"
    done = subprocess.run([sys.executable, "-m", "quadrobust", "reproduce", "--out", str(out), "--quick",
                           "--no-progress"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    report = (out / "report.md").read_text()
    for table in ("8.2", "8.3", "8.4", "8.5", "8.6", "8.7"):
        assert f"## Table {table}" in report
        assert (out / "tables" / f"table_{table.replace('.', '_')}.csv").exists()
    assert "thesis Proposed Method" in report and "Wall time" in report and "numpy:" in report
    pngs = list((out / "figures").rglob("*.png"))
    assert len(pngs) >= 20 and all(p.stat().st_size > 1000 for p in pngs)
    assert list((out / "q_design").glob("*.png"))
    for name in ("hover", "helix", "helix_af"):
        scenario = json.loads((out / "scenarios" / f"{name}.json").read_text())
        assert scenario["dt"] == 0.001
    # every image the report links exists
    import re
    for link in re.findall(r"\]\(([^)]+\.png)\)", report):
        assert (out / link).exists(), link


@pytest.mark.parametrize("args", [["reproduce"], ["reproduce", "--out", "x", "--seeds", "0"],
                                  ["run", "helix", "--attitude", "pid"],
                                  ["run", "helix", "--allocation", "qp"],
                                  ["bench", "--allocations", "0"]])
def test_more_bad_arguments_exit_nonzero_without_traceback(args):
    done = subprocess.run([sys.executable, "-m", "quadrobust", *args], capture_output=True, text=True)
    assert done.returncode != 0
    assert "Traceback" not in done.stderr and "error" in done.stderr


@pytest.mark.parametrize("command", ["hover", "run", "bench", "reproduce", "sweep"])
def test_every_command_has_help(command):
    done = subprocess.run([sys.executable, "-m", "quadrobust", command, "--help"], capture_output=True,
                          text=True)
    assert done.returncode == 0 and "usage: quadrobust" in done.stdout
