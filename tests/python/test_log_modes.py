"""What a run keeps (every step, every k-th step, metrics only), the scenario's bounds on
duration, dt, substeps and the log's size, and Ctrl-C during simulate()."""

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

import quadrobust as qr


def _hover(duration=8.0, **fields):
    s = qr.Scenario.hover()
    s.duration = duration
    for k, v in fields.items():
        setattr(s, k, v)
    return s


def _metrics_tuple(m):
    return ([m.rms[k] for k in ("x", "y", "z", "phi", "theta", "psi")]
            + [m.max[k] for k in ("x", "y", "z", "phi", "theta", "psi")]
            + [m.xy_hull_area, m.xy_ellipse_area, m.samples])


def test_decimated_and_metrics_only_runs_give_the_full_runs_metrics():
    full = qr.simulate(_hover())
    assert not full.diverged, full.message
    reference = np.array(_metrics_tuple(full.metrics()), dtype=float)
    # the loop's metrics equal those recomputed from the full-rate rows
    np.testing.assert_array_equal(reference, _metrics_tuple(full.metrics(window_start=5.0)))
    for every in (10, 100):
        log = qr.simulate(_hover(log_every=every))
        assert log.steps == full.steps and len(log.time) == -(-full.steps // every)
        np.testing.assert_array_equal(log.position, full.position[::every])
        np.testing.assert_allclose(_metrics_tuple(log.metrics()), reference, rtol=1e-12, atol=0)
    only = qr.simulate(_hover(log_series=False))
    assert len(only.time) == 0 and only.position.shape == (0, 3) and only.steps == full.steps
    np.testing.assert_allclose(_metrics_tuple(only.metrics()), reference, rtol=1e-12, atol=0)


def test_another_window_needs_the_full_rate_log():
    log = qr.simulate(_hover(log_every=10))
    with pytest.raises(ValueError, match="full-rate"):
        log.metrics(window_start=2.0)
    with pytest.raises(ValueError, match="no series"):
        qr.simulate(_hover(log_series=False)).metrics(window_start=2.0)
    short = qr.simulate(_hover(duration=2.0))
    with pytest.raises(ValueError, match="no samples at t >= .*5 s.*2000 steps"):
        short.metrics()
    assert short.metrics(window_start=1.0).samples == 1000


def test_hover_areas_only_for_hover_runs():
    helix = qr.Scenario.helix()
    helix.duration = 6.0
    m = qr.simulate(helix).metrics()
    assert np.isnan(m.xy_hull_area) and np.isnan(m.xy_ellipse_area)
    assert m.rms["x"] > 0
    assert qr.simulate(_hover(duration=6.0)).metrics().xy_hull_area > 0


@pytest.mark.parametrize("field, value, needle", [
    ("duration", 31160040665049.92, "Scenario.duration"),
    ("duration", 1e20, "Scenario.duration"),
    ("duration", 1e5, "max_log_megabytes"),
    ("duration", 1e9, "Scenario.duration"),
    ("dt", 1e-300, "Scenario.dt"),
    ("dt", 1.0, "Scenario.dt"),
    ("substeps", 10 ** 6, "Scenario.substeps"),
    ("substeps", 2 ** 31 - 1, "Scenario.substeps"),
    ("log_every", 0, "Scenario.log_every"),
    ("metrics_window_start", -1.0, "Scenario.metrics_window_start"),
    ("max_log_megabytes", 0.0, "Scenario.max_log_megabytes"),
])
def test_bounds_are_checked_before_anything_is_allocated(field, value, needle):
    s = qr.Scenario.hover()
    setattr(s, field, value)
    with pytest.raises(ValueError, match=needle):
        s.validate()
    with pytest.raises(ValueError, match=needle):
        qr.simulate(s)


def test_log_size_message_names_size_limit_and_the_way_out():
    s = _hover(duration=1e5)
    with pytest.raises(ValueError) as err:
        s.validate()
    text = str(err.value)
    assert "MiB" in text and "4096" in text and "log_every" in text and "log_series" in text
    s.log_every = 1000
    s.validate()
    assert s.log_rows() == 100_000
    s.log_series = False
    assert s.log_rows() == 0 and s.log_bytes() == 0


def test_memory_of_a_metrics_only_run_does_not_grow_with_its_duration():
    # The log of a metrics-only run holds no rows whatever its length (the loop's own
    # state is a few kilobytes); a decimated log holds one row in log_every.
    for duration in (1.0, 1000.0):
        s = _hover(duration=duration, log_series=False)
        assert s.log_bytes() == 0
    assert _hover(duration=100.0, log_every=100).log_bytes() * 100 == pytest.approx(
        _hover(duration=100.0).log_bytes(), rel=1e-3)


def test_ctrl_c_interrupts_a_running_simulation():
    # A long metrics-only run on the main thread; SIGINT arrives after 0.3 s. Without the
    # poll, the run would finish (~40 s here) before Python saw the signal.
    s = _hover(duration=20000.0, log_series=False)
    timer = threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT))
    start = time.perf_counter()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        qr.simulate(s)
    elapsed = time.perf_counter() - start
    timer.join()
    assert elapsed < 3.0, elapsed


def test_worker_threads_are_not_polled_and_finish():
    from concurrent.futures import ThreadPoolExecutor
    with ThreadPoolExecutor(2) as pool:
        logs = list(pool.map(qr.simulate, [_hover(duration=1.0), _hover(duration=1.0)]))
    assert all(log.steps == 1000 and not log.interrupted for log in logs)


def test_ctrl_c_in_a_script_exits_like_python_does():
    # The same from a fresh interpreter: KeyboardInterrupt propagates, exit code 130-like.
    code = textwrap.dedent("""
        import os, signal, threading, quadrobust as qr
        s = qr.Scenario.hover(); s.duration = 20000.0; s.log_series = False
        threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
        try:
            qr.simulate(s)
        except KeyboardInterrupt:
            print("interrupted")
    """)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and "interrupted" in done.stdout, done.stderr
