"""What a Monte Carlo run costs besides its simulation (issue 16): prints figures, asserts nothing.

1. Per-run overhead against a bare ``quadrobust.simulate()`` (metrics-only, one after
   another on this thread) for hover runs of 1 s and 0.5 s: ``simulate_batch`` of the same
   scenarios, and ``monte_carlo`` on a one-thread pool (every Python step of a campaign:
   drawing, building each scenario, the batch call, tabulating, the CSV stream). CPU time,
   so a machine shared with other jobs does not inflate the figures.
2. ``--campaign N``: N hover runs of 10 s through ``monte_carlo`` on a Dask LocalCluster
   of 2 single-threaded worker processes: runs/s, the CPU spent beyond N bare runs per run,
   and the peak resident memory of the client, the scheduler and each worker.

    PYTHONPATH=build/<dir>/python python tests/tools/bench_monte_carlo.py [--runs 300] [--campaign 10000]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import quadrobust as qr
from quadrobust.monte_carlo import Uniform, monte_carlo

KNOT = 0.514444
UNCERTAINTY = {  # the robustness study's (notebooks/06_robustness.ipynb)
    "parameter_error.mass_scale": Uniform(0.7, 1.3),
    "parameter_error.inertia_scale": Uniform(0.7, 1.3),
    "parameter_error.thrust_factor_scale": Uniform(0.9, 1.1),
    "wind.turbulence.wind_speed_at_20ft": Uniform(15 * KNOT, 30 * KNOT),
}


def hover(duration: float) -> qr.Scenario:
    s = qr.Scenario.hover()
    s.duration = duration
    s.metrics_window_start = 0.25 * duration
    s.log_series = False
    return s


def campaign_scenarios(duration: float, n: int) -> list:
    """The scenarios monte_carlo flies for this campaign (same draws), built by hand."""
    from quadrobust.monte_carlo import draw_samples
    from quadrobust.sweep import set_path

    seeds, values = draw_samples(UNCERTAINTY, n, seed=1)
    out = []
    for i in range(n):
        s = hover(duration)
        for p in UNCERTAINTY:
            set_path(s, p, float(values[p][i]))
        s.seed = int(seeds[i])
        out.append(s)
    return out


def cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def overhead(runs: int, rounds: int = 5) -> None:
    print(f"per-run cost [us of CPU], {runs} hover runs, median of {rounds} interleaved rounds "
          "(the three of a round see the same machine load); overhead vs bare simulate()")
    monte_carlo(hover(0.5), UNCERTAINTY, n=2, seed=1, progress=False)  # imports, warm-up
    for duration in (1.0, 0.5):
        scenarios = campaign_scenarios(duration, runs)
        bare, batch, mc = [], [], []
        for _ in range(rounds):
            t0 = cpu()
            for s in scenarios:
                qr.simulate(s)
            bare.append((cpu() - t0) / runs)
            t0 = cpu()
            qr.simulate_batch(scenarios)
            batch.append((cpu() - t0) / runs)
            with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(1) as pool:
                t0 = cpu()  # the process: this thread and the pool's
                monte_carlo(hover(duration), UNCERTAINTY, n=runs, seed=1, executor=pool,
                            window_start=0.25 * duration, out=Path(tmp) / "mc.csv",
                            progress=False)
                mc.append((cpu() - t0) / runs)
        b = statistics.median(bare)
        rel_batch = statistics.median([t / r - 1 for t, r in zip(batch, bare)])
        rel_mc = statistics.median([t / r - 1 for t, r in zip(mc, bare)])
        print(f"  {duration:.1f} s runs: bare simulate() {1e6 * b:7.1f}   simulate_batch "
              f"{1e6 * statistics.median(batch):7.1f} ({100 * rel_batch:+.1f} %)   monte_carlo "
              f"{1e6 * statistics.median(mc):7.1f} ({100 * rel_mc:+.1f} %, "
              f"~{1e6 * rel_mc * b:.0f} us per run)")


def campaign(n: int, workers: int = 2) -> None:
    from dask.distributed import Client, LocalCluster

    def usage():
        r = resource.getrusage(resource.RUSAGE_SELF)
        return r.ru_utime + r.ru_stime, r.ru_maxrss / 1024.0  # s, MiB (Linux: kB)

    # every 10th sample of the campaign (its divergences end runs early, so any other set
    # of runs would cost a different mean)
    sample = campaign_scenarios(10.0, n)[::10]

    def bare_cost() -> float:
        t0 = time.thread_time()
        for s in sample:
            qr.simulate(s)
        return (time.thread_time() - t0) / len(sample)

    bare_before = bare_cost()
    print(f"\n{n} hover runs of 10 s, monte_carlo on a Dask LocalCluster ({workers} worker "
          f"processes x 1 thread) on {os.cpu_count()} cores, load average "
          f"{os.getloadavg()[0]:.1f} at the start")
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=None,
                      scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}) as cluster, \
            Client(cluster) as client, tempfile.TemporaryDirectory() as tmp:
        # LocalCluster runs its scheduler in this process: count that CPU once
        scheduler_here = client.run_on_scheduler(os.getpid) == os.getpid()
        before_w = client.run(usage)
        before_s = client.run_on_scheduler(usage)
        before_c = usage()
        t0 = time.perf_counter()
        table = monte_carlo(hover(10.0), UNCERTAINTY, n=n, seed=1, executor=client,
                            window_start=2.5, out=Path(tmp) / "mc.csv", progress=False)
        wall = time.perf_counter() - t0
        after_w = client.run(usage)
        after_s = client.run_on_scheduler(usage)
        after_c = usage()
    load = os.getloadavg()[0]
    bare = 0.5 * (bare_before + bare_cost())  # before and after: the load drifts
    worker_cpu = sum(after_w[w][0] - before_w[w][0] for w in after_w)
    client_cpu = after_c[0] - before_c[0]
    scheduler_cpu = 0.0 if scheduler_here else after_s[0] - before_s[0]
    total = worker_cpu + scheduler_cpu + client_cpu
    ok = int((table["status"] == "ok").sum())
    print(f"  bare simulate() of every 10th sample ({len(sample)} runs), serial: {1e3 * bare:.2f} ms of "
          f"CPU per run (mean of before and after); load average {load:.1f} at the end")
    print(f"  {len(table)} runs ({ok} ok, the rest diverged) in {wall:.1f} s wall: "
          f"{len(table) / wall:.1f} runs/s (ideal on {workers} idle cores at the bare cost: "
          f"{workers / bare:.1f} runs/s)")
    where = "client and scheduler (one process)" if scheduler_here else \
        f"client {client_cpu:.1f} s, scheduler {scheduler_cpu:.1f} s"
    print(f"  CPU: workers {worker_cpu:.1f} s ({1e3 * worker_cpu / n:.2f} ms per run, "
          f"{100 * (worker_cpu / n - bare) / bare:+.1f} % over bare), {where} "
          f"{client_cpu + scheduler_cpu:.1f} s; all processes {1e3 * total / n:.2f} ms per run, "
          f"{100 * (total / n - bare) / bare:+.1f} % over bare simulate()")
    print(f"  peak RSS [MiB]: client {after_c[1]:.0f}"
          + ("" if scheduler_here else f", scheduler {after_s[1]:.0f}")
          + ", workers " + ", ".join(f"{v[1]:.0f}" for v in after_w.values()))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=300, help="runs per overhead measurement")
    p.add_argument("--campaign", type=int, default=0, help="runs of the Dask campaign (0: none)")
    args = p.parse_args()
    overhead(args.runs)
    if args.campaign:
        campaign(args.campaign)


if __name__ == "__main__":
    main()
