"""Does the linear analysis predict which regime-map points the nonlinear loop flies?

For every point of ``experiments.regime_map``'s grid (hover preset; position-DOB cut-off
g in {5, 10, 20} rad/s x position-loop bandwidth {1, 2, 3} rad/s x the 7 variants) this
compares ``analysis.linearize(s, 'x').stable`` with the simulator: each point flown for
100 s with seeds 1-3 and everything of the preset on (gusts, eq 8.1/8.2, noise, biases,
mass error). A run counts as unstable when it diverged, when its RMS e_X over the last
20 s is more than 3x that over 5-25 s, or when that late RMS exceeds 1 m (a limit cycle
reached early; ``analysis.error_growth``); the point is unstable when most of its seeds
are. Prints one line per point and the agreement rate, for the default linearisation and
for the exact one at e = 0, and exits with an error when the README's statement (agreement
at all 63 points) does not hold.

    PYTHONPATH=build/<yours>/python python tests/tools/analysis_regime_agreement.py \
        [--seeds 3] [--duration 100]

Takes about 5 min on this 2-core machine.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from quadrobust import analysis, experiments


def exact_alpha(scenario) -> float:
    return float(scenario.attitude_control.alpha[1])  # the pitch channel flies X


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--duration", type=float, default=100.0)
    args = ap.parse_args()
    start = time.time()
    grid = analysis.regime_scenarios()
    rows = []
    jobs = []
    for g, w, label, s in grid:
        r = analysis.linearize(s, "x")
        exact = analysis.linearize(s, "x", smc_error_amplitude=0.0)
        rows.append((g, w, label, r, exact))
        for seed in range(1, args.seeds + 1):
            s_run = experiments.with_seed(s, seed)
            s_run.duration = args.duration
            jobs.append(s_run)
    with ThreadPoolExecutor() as pool:
        runs = list(pool.map(analysis.error_growth, jobs))
    agree = agree_exact = agree_runs = 0
    disagreements = []
    sliding_only = []  # points where the exact linearisation is unstable only by the sliding pair
    print(f"{'g':>5} {'w':>4} {'variant':18} {'linear':9} {'max Re p':>9} {'PM deg':>7} "
          f"{'sim':9} {'growth per seed':24} {'RMS late m per seed'}")
    for k, (g, w, label, r, exact) in enumerate(rows):
        block = runs[k * args.seeds:(k + 1) * args.seeds]
        sim_stable = sum(b["stable"] for b in block) * 2 > len(block)
        agree_runs += sum(b["stable"] == r.stable for b in block)
        # the exact linearisation's poles apart from the sliding pair +-j sqrt(alpha)
        sqrt_alpha = math.sqrt(exact_alpha(grid[k][3]))
        others = [p for p in exact.poles_continuous
                  if not (abs(abs(p.imag) - sqrt_alpha) < 0.5 and abs(p.real) < 0.01)]
        if not exact.stable and max(p.real for p in others) < 0:
            sliding_only.append((g, w, label))
        growth = float(np.max(r.poles_continuous.real))
        ok = sim_stable == r.stable
        agree += ok
        agree_exact += sim_stable == exact.stable
        if not ok:
            disagreements.append((g, w, label))
        gtxt = " ".join("div" if b["diverged"] else f"{b['growth']:.2f}" for b in block)
        rtxt = " ".join("nan" if b["diverged"] else f"{b['rms_late']:.3g}" for b in block)
        print(f"{g:5g} {w:4g} {label:18} {'stable' if r.stable else 'UNSTABLE':9} {growth:9.3f} "
              f"{r.phase_margin:7.2f} {'stable' if sim_stable else 'UNSTABLE':9} {gtxt:24} {rtxt}"
              f"{'' if ok else '   <- disagree'}")
    n = len(rows)
    print(f"\nagreement (default linearisation, SMC power terms at the attitude noise "
          f"amplitude): {agree}/{n} = {100 * agree / n:.1f} %")
    print(f"per run: {agree_runs}/{n * args.seeds} = {100 * agree_runs / (n * args.seeds):.1f} %")
    print(f"agreement (exact linearisation at e = 0): {agree_exact}/{n} = {100 * agree_exact / n:.1f} %; "
          f"at {len(sliding_only)} points it is unstable only through the sliding pair "
          f"+-j sqrt(alpha) (|Re| < 0.01 1/s), which the |e|^eta term damps in the nonlinear law")
    print("disagreements:", disagreements or "none")
    print(f"{time.time() - start:.0f} s")
    # What the README states from this tool: the whole grid (3 cut-offs x 3 bandwidths x
    # 7 variants), and the default linearisation's verdict agreeing at every point.
    problems = []
    if n != 63:
        problems.append(f"the grid has {n} points, not the regime map's 63")
    if disagreements:
        problems.append(f"the verdict disagrees at {len(disagreements)} point(s): {disagreements}")
    if problems:
        sys.exit("analysis_regime_agreement: " + "; ".join(problems) + " (README, 'Linear analysis')")


if __name__ == "__main__":
    main()
