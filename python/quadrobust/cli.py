"""The ``quadrobust`` command line: reproduce the thesis, run, sweep and benchmark.

``quadrobust reproduce --out DIR`` is the main job: every thesis experiment the
library has (Tables 8.2-8.7) with figures, into DIR/report.md. ``run`` flies one
preset and prints its metrics, ``sweep`` runs a parameter grid, ``bench`` measures
the simulator and the attitude allocators, ``replay LOG --out DIR`` runs a PX4 flight
log (``.ulg`` or ``.npz``) through the chapter 6 estimator and compares it with EKF2,
and ``hover`` is the open-loop plant demo (calm air, then Dryden gusts plus eq 8.1
with no controller).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

from . import _core as qr
from ._core import simulate as _core_simulate

#: The top-level ``--help`` text (the module docstring is reST, for the API docs).
DESCRIPTION = ("The quadrobust command line: reproduce the thesis's chapter 8 experiments, fly "
               "one preset, sweep a parameter grid, benchmark the simulator.")

#: The command-line flags of :func:`quadrobust.experiments.configure`'s Q keywords.
DOB_FLAGS = {"n_bandpass": "--n-bandpass", "bandwidth": "--bandwidth", "order": "--order",
             "cutoff": "--cutoff"}

#: The hover demo keeps every state in memory (about 0.6 KB per step): at most this many
#: steps (1000 s at the default 1 ms).
HOVER_MAX_STEPS = 1_000_000


def finite_float(text: str) -> float:
    """argparse type: a finite float (no nan, no inf)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number")
    return value


def positive_float(text: str) -> float:
    """argparse type: a finite float > 0."""
    value = finite_float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return value


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return value


def seed_int(text: str) -> int:
    """argparse type: a seed, an integer in 0 .. 2**64 - 1 (Scenario.seed is a uint64)."""
    from .experiments import MAX_SEED

    try:
        value = int(text)
    except ValueError:
        value = None
    if value is None or not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"{text!r} must be an integer in 0 .. 2**64 - 1 "
                                         f"(= {MAX_SEED})")
    return value


def scenario_from_options(preset: str, dob: str | None = None, attitude: str | None = None,
                          allocation: str | None = None, **q_options):
    """The scenario ``quadrobust run`` and ``sweep`` fly, and the name of its DOB variant.

    The attitude stack is set first (:func:`quadrobust.experiments.configure_stack`), so
    :func:`~quadrobust.experiments.configure` then knows whether there is an attitude
    DOB. Without ``dob`` the preset's variant is kept; Q options given without ``dob``
    apply to it.

    Parameters
    ----------
    preset : {'hover', 'helix', 'helix_af', 'figure_eight'}
    dob, attitude, allocation : str, optional
    **q_options
        ``n_bandpass``, ``bandwidth``, ``order``, ``cutoff`` (None: not given).

    Returns
    -------
    tuple of (Scenario, str)

    Raises
    ------
    ValueError
        An option the variant does not take, named by its flag (``--order``).
    """
    from . import experiments

    scenario = experiments.configure_stack(experiments.preset(preset), attitude=attitude,
                                           allocation=allocation)
    name = dob if dob is not None else experiments.dob_variant(scenario)
    try:
        experiments.check_variant_options(name, q_options, DOB_FLAGS)
    except ValueError as err:
        if dob is not None:
            raise
        raise ValueError(f"{err} (the {preset} preset's; choose a variant with --dob)") from None
    if dob is not None or any(v is not None for v in q_options.values()):
        scenario = experiments.configure(scenario, name, **q_options)
    return scenario, name


def _preset_dob_help() -> str:
    """What --dob defaults to on each preset, read from the presets themselves."""
    from . import experiments

    parts = []
    for name in experiments.PRESETS:
        s = experiments.preset(name)
        variant = experiments.dob_variant(s)
        q = s.position_dob.q
        if variant in ("thesis", "notch"):
            variant += f" N={q.n_bandpass} 2sigma={q.bandwidth:g}"
        elif variant == "binomial":
            variant += f" k={q.order}"
        where = ("position DOB only (nested loops)"
                 if s.attitude_controller == qr.AttitudeControllerKind.nested else "both DOBs")
        parts.append(f"{name}: {variant}, {where}")
    return "; ".join(parts)


def _hover(args: argparse.Namespace) -> dict:
    params = qr.QuadrotorParams()
    plant = qr.Quadrotor(params)
    steps = args.duration / args.dt
    if not steps < HOVER_MAX_STEPS + 0.5:  # before round(): the ratio may be inf
        raise ValueError(f"--duration / --dt ({args.duration:g} s / {args.dt:g} s) is {steps:.3g} "
                         f"steps; the hover demo keeps every state in memory and takes at most "
                         f"{HOVER_MAX_STEPS} steps")
    dt, n = args.dt, int(round(steps))
    start = plant.hover_state([0.0, 0.0, args.altitude])
    controls = np.tile([params.hover_thrust(), 0.0, 0.0, 0.0], (n, 1))
    t0 = time.perf_counter()
    calm = plant.simulate(start, controls, dt, substeps=1)
    calm_drift = float(np.abs(calm["state"][-1, :3] - start.position).max())

    report = {"duration_s": n * dt, "dt_s": dt, "steps": n, "calm_max_drift_m": calm_drift}
    if args.gust != "none":
        dryden = getattr(qr.DrydenParams, args.gust)(altitude=args.altitude)
        wind = qr.WindField(qr.WindParams(mean_velocity=[args.mean_wind, 0.0, 0.0],
                                          turbulence_enabled=True, turbulence=dryden),
                            dt=dt, seed=args.seed)
        air = wind.generate(n)
        # eq 8.1 held over each step at its midpoint
        periodic = qr.PeriodicDisturbance.thesis_position()
        disturbance = periodic.evaluate_series((np.arange(n) + 0.5) * dt)
        gusty = plant.simulate(start, controls, dt, substeps=1, wind_velocity=air,
                               disturbance=disturbance)
        offset = gusty["state"][-1, :3] - start.position
        turbulence = wind.turbulence
        report.update({
            "gust": args.gust,
            "gust_correlation_time_s": list(map(float, turbulence.scale_lengths
                                                / turbulence.advection_speed)),
            "gust_sigma_m_s": list(map(float, dryden.sigma())),
            "gust_air_velocity_std_m_s": list(map(float, air.std(axis=0))),
            "disturbed_final_offset_m": list(map(float, offset)),
        })
    imu = qr.Imu(qr.ImuParams(), dt=dt, seed=args.seed)
    deriv = plant.derivative(start, qr.PlantInput(rotor_speed_command=start.rotor_speeds))
    samples = imu.sample_series(np.tile(start.as_array(), (n, 1)), np.tile(deriv, (n, 1)))
    report["imu_accel_mean_at_hover_m_s2"] = list(map(float, samples["accel"].mean(axis=0)))
    report["wall_seconds"] = time.perf_counter() - t0
    return report


def _print_hover(r: dict) -> None:
    print(f"quadrobust hover: open-loop flight at U1 = m g for {r['duration_s']:.1f} s "
          f"({r['steps']} RK4 steps of {r['dt_s'] * 1e3:.1f} ms); no controller yet")
    print(f"  calm air: max drift from the start point {r['calm_max_drift_m']:.2e} m "
          "(hover is an equilibrium)")
    if "gust" in r:
        s = ", ".join(f"{v:.2f}" for v in r["gust_sigma_m_s"])
        m = ", ".join(f"{v:.2f}" for v in r["gust_air_velocity_std_m_s"])
        o = ", ".join(f"{v:+.2f}" for v in r["disturbed_final_offset_m"])
        tau = ", ".join(f"{v:.1f}" for v in r["gust_correlation_time_s"])
        print(f"  {r['gust']} Dryden gusts + eq 8.1: sigma u, v, w = {s} m/s, sampled std {m} m/s")
        print(f"    (correlation times L/V = {tau} s: a record much shorter than that shows "
              "less than sigma)")
        print(f"    final offset X, Y, Z = {o} m: without a controller the vehicle is blown away")
    a = ", ".join(f"{v:.3f}" for v in r["imu_accel_mean_at_hover_m_s2"])
    print(f"  IMU at hover: mean specific force (body x, y, z) = {a} m/s^2 (+g on body z)")
    print(f"  wall time {r['wall_seconds']:.3f} s")


def _run(args: argparse.Namespace) -> dict:
    from . import experiments

    scenario, dob = scenario_from_options(args.preset, args.dob, args.attitude, args.allocation,
                                          n_bandpass=args.n_bandpass, bandwidth=args.bandwidth,
                                          order=args.order, cutoff=args.cutoff)
    scenario.seed = args.seed
    if args.duration is not None:
        scenario.duration = args.duration
    scenario.validate()
    report = experiments.run_summary(scenario, window_start=min(5.0, 0.25 * scenario.duration))
    reference = scenario.reference.kind.name
    if reference != "hover":  # the X-Y area of a tracking run means nothing
        report.pop("xy_hull_area", None)
        report.pop("xy_ellipse_area", None)
    report.update(preset=args.preset, seed=args.seed, dob=dob, dob_from_preset=args.dob is None,
                  reference=reference, attitude=_attitude_name(scenario),
                  allocation=scenario.allocation.method.name,
                  estimator=scenario.estimator_kind.name)
    return report


def _attitude_name(scenario) -> str:
    if scenario.attitude_controller == qr.AttitudeControllerKind.sliding_mode:
        return "smc"
    return "nested-af" if scenario.nested_attitude.k_lambda > 0 else "nested"


def _print_run(r: dict) -> None:
    dob = f"{r['dob']} (the preset's)" if r["dob_from_preset"] else r["dob"]
    print(f"quadrobust run {r['preset']} --dob {dob} --attitude {r['attitude']} "
          f"--allocation {r['allocation']} (seed {r['seed']}, estimator {r['estimator']}): "
          f"{r['steps']} steps in {r['wall_seconds']:.3f} s, status: {r['status']}")
    print("        " + "".join(f"{k:>11}" for k in ("x m", "y m", "z m", "phi deg", "theta deg",
                                                    "psi deg")))
    for stat in ("rms", "max"):
        print(f"  {stat.upper():>4}  " + "".join(f"{r[stat][k]:11.4f}" for k in
                                               ("x", "y", "z", "phi", "theta", "psi")))
    if r["reference"] == "hover":
        print(f"  X-Y area while hovering: hull {r['xy_hull_area']:.4f} m^2, "
              f"95 % ellipse {r['xy_ellipse_area']:.4f} m^2")


def _best_steps_per_second(scenario, repeat: int) -> tuple[int, float]:
    best = math.inf
    for _ in range(repeat):
        log = _core_simulate(scenario)
        best = min(best, log.wall_seconds)
    return int(log.steps), best


def _bench(args: argparse.Namespace) -> dict:
    """Every variant in one run of the program, so they share the machine's state."""
    from . import experiments

    cases = [("hover (ch. 7), thesis DOB N=5",
              experiments.configure(experiments.preset("hover"), "thesis", n_bandpass=5))]
    helix_af = experiments.preset("helix_af")
    for method in experiments.ALLOCATION_METHODS:
        cases.append((f"helix_af (ch. 6), {method} allocation",
                      experiments.configure_stack(helix_af, allocation=method)))
    for method in experiments.OPTIMISERS:  # the thesis's warm start at the previous solution alone
        scenario = experiments.configure_stack(helix_af, allocation=method)
        scenario.allocation.warm_start = "previous"
        cases.append((f"helix_af (ch. 6), {method}, start previous", scenario))
    # Frequency tracking (issue 14) beside the same design fixed, on the drifting and the
    # rotor-locked presets: the cost per step of the estimator and the retunes.
    for case in ("ramp", "rotor_locked"):
        base, w0 = experiments.tracking_cases()[case]
        cases.append((f"hover_{case}, notch fixed", experiments.fixed_position_q(base, "notch", w0)))
        cases.append((f"hover_{case}, notch tracking (signal)",
                      experiments.tracked(base, "notch", w0, "signal")))
        if case == "rotor_locked":
            cases.append((f"hover_{case}, notch tracking (rotor speed)",
                          experiments.tracked(base, "notch", w0, "rotor_speed")))
    starts = [(m, "previous_or_closed_form") for m in experiments.ALLOCATION_METHODS]
    starts += [(m, "previous") for m in experiments.OPTIMISERS]
    total = len(cases) + len(starts)
    simulator = []
    for i, (label, scenario) in enumerate(cases, 1):
        scenario.duration = args.duration
        _progress(f"[{i}/{total}] {label}: best of {args.repeat} x {args.duration:g} s")
        steps, best = _best_steps_per_second(scenario, args.repeat)
        simulator.append({"case": label, "steps": steps, "best_wall_seconds": best,
                          "steps_per_second": steps / best})
    allocation = []
    for i, (method, start) in enumerate(starts, len(cases) + 1):
        _progress(f"[{i}/{total}] {method} allocation, start {start}: {args.allocations} calls")
        timing = qr.benchmark_allocation(method, args.allocations, seed=1, warm_start=start)
        allocation.append({"method": method, "warm_start": start, **timing})
    return {"repeat": args.repeat, "simulator": simulator, "allocation": allocation}


def _progress(message: str) -> None:
    """One progress line on stderr (stdout keeps only the result)."""
    print(f"quadrobust bench: {message}", file=sys.stderr, flush=True)


def _print_bench(r: dict) -> None:
    print(f"quadrobust bench (one thread, best of {r['repeat']}):")
    for row in r["simulator"]:
        print(f"  {row['case']:<50} {row['steps_per_second']:>12,.0f} closed-loop steps/s")
    print("  attitude allocation on helix commands (C++ loop; start: the optimisers' warm start):")
    for row in r["allocation"]:
        start = "-" if row["method"] == "analytical" else row["warm_start"]
        print(f"  {row['method']:<11} start {start:<24} {row['microseconds_per_call']:8.3f} us/call, "
              f"{row['mean_iterations']:.2f} iterations, {row['fallbacks']} fallbacks")


def build_parser() -> argparse.ArgumentParser:
    from . import experiments

    parser = argparse.ArgumentParser(prog="quadrobust", description=DESCRIPTION)
    sub = parser.add_subparsers(dest="command", required=True)
    hover = sub.add_parser("hover", help="open-loop hover demo of the plant, gusts and IMU")
    hover.add_argument("--duration", type=positive_float, default=10.0,
                       help="seconds to fly (default 10)")
    hover.add_argument("--dt", type=positive_float, default=1e-3, help="step [s] (default 0.001)")
    hover.add_argument("--altitude", type=finite_float, default=10.0,
                       help="hover altitude [m] (default 10)")
    hover.add_argument("--gust", choices=["none", "light", "moderate", "severe"], default="light",
                       help="MIL-F-8785C turbulence preset (default light)")
    hover.add_argument("--mean-wind", type=finite_float, default=3.0,
                       help="mean wind along world X [m/s] (default 3)")
    hover.add_argument("--seed", type=seed_int, default=1,
                       help="random seed, 0 .. 2**64 - 1 (default 1)")
    hover.add_argument("--json", action="store_true", help="print one JSON object")

    run = sub.add_parser("run", help="one closed-loop run of a thesis preset; prints the metrics")
    run.add_argument("preset", choices=list(experiments.PRESETS),
                     help="hover/helix: section 8.2 (chapter 7 stack); helix_af: section 8.1 "
                          "(chapter 6 stack)")
    run.add_argument("--dob", choices=list(experiments.DOB_VARIANTS),
                     help="disturbance observer variant (default: the preset's, "
                          f"{_preset_dob_help()})")
    run.add_argument("--attitude", choices=list(experiments.ATTITUDE_VARIANTS),
                     help="attitude controller: nested loops with / without acceleration feedback, "
                          "or sliding mode (default: the preset's)")
    run.add_argument("--allocation", choices=list(experiments.ALLOCATION_METHODS),
                     help="reference angles: closed form with fixed yaw, NLopt SLSQP, or the fast "
                          "solver (default: the preset's)")
    run.add_argument("--n-bandpass", type=positive_int,
                     help=f"band-pass count N, thesis and notch only "
                          f"(default {experiments.DEFAULT_N_BANDPASS})")
    run.add_argument("--bandwidth", type=positive_float,
                     help="band-pass bandwidth 2 sigma [rad/s], thesis and notch only (default "
                          f"{experiments.THESIS_DEFAULT_BANDWIDTH:g} thesis, "
                          f"{experiments.NOTCH_DEFAULT_BANDWIDTH:g} notch)")
    run.add_argument("--order", type=positive_int,
                     help=f"binomial order k, binomial only "
                          f"(default {experiments.BINOMIAL_DEFAULT_ORDER})")
    run.add_argument("--cutoff", type=positive_float,
                     help="position DOB low-pass cut-off g [rad/s], not for none/oracle "
                          "(default: the preset's 10)")
    run.add_argument("--seed", type=seed_int, default=1,
                     help="random seed, 0 .. 2**64 - 1 (default 1)")
    run.add_argument("--duration", type=positive_float,
                     help="run length [s] (default: the preset's 20 s)")
    run.add_argument("--json", action="store_true", help="print one JSON object")

    bench = sub.add_parser("bench", help="closed-loop steps/s of the presets and microseconds per "
                                         "attitude allocation")
    bench.add_argument("--duration", type=positive_float, default=20.0,
                       help="simulated seconds per run (default 20)")
    bench.add_argument("--repeat", type=positive_int, default=10,
                       help="runs; the best is reported (default 10)")
    bench.add_argument("--allocations", type=positive_int, default=200000,
                       help="allocations timed per method (default 200000)")
    bench.add_argument("--json", action="store_true", help="print one JSON object")

    rep = sub.add_parser("reproduce", help="every thesis experiment (Tables 8.2-8.7), figures and "
                                           "Q designs into DIR/report.md")
    rep.add_argument("--out", required=True, help="output directory")
    rep.add_argument("--quick", action="store_true", help="2 seeds of 10 s runs (under 20 s)")
    rep.add_argument("--seeds", type=positive_int, help="seeds per variant (default 10, quick 2)")
    rep.add_argument("--workers", type=positive_int, help="threads (default: one per core)")
    rep.add_argument("--no-progress", action="store_true", help="no progress bar")

    from .sweep_cli import add_sweep_parser
    add_sweep_parser(sub)
    from .montecarlo_cli import add_montecarlo_parser
    add_montecarlo_parser(sub)

    replay = sub.add_parser("replay", help="replay a PX4 flight log (.ulg or .npz) through the "
                                           "chapter 6 cascade; report vs EKF2 into DIR/report.md")
    replay.add_argument("log", help="the flight log: a PX4 .ulg (needs pyulog) or an .npz extract")
    replay.add_argument("--out", required=True, help="output directory")
    replay.add_argument("--allow-damaged", action="store_true",
                        help="read the readable part of a truncated or corrupt .ulg instead of "
                             "refusing it")
    replay.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def error_message(err: BaseException) -> str:
    """An exception as one line for ``quadrobust: error: ...``."""
    text = " ".join(str(err).split()) or type(err).__name__
    if isinstance(err, MemoryError):
        return (f"out of memory ({text}): the run's log does not fit; shorten --duration "
                "(or keep fewer log rows: Scenario.log_every)")
    return text


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "hover":
            if not args.duration >= args.dt:
                parser.error(f"--duration ({args.duration:g}) must be >= --dt ({args.dt:g})")
            report = _hover(args)
            print(json.dumps(report)) if args.json else _print_hover(report)
        elif args.command == "run":
            report = _run(args)
            print(json.dumps(_json_ready(report), allow_nan=False)) if args.json else _print_run(report)
        elif args.command == "bench":
            report = _bench(args)
            print(json.dumps(report)) if args.json else _print_bench(report)
        elif args.command == "reproduce":
            from .reproduce import reproduce
            path = reproduce(args.out, quick=args.quick,
                             seeds=range(1, args.seeds + 1) if args.seeds else None,
                             workers=args.workers, progress=False if args.no_progress else None)
            print(f"quadrobust reproduce: wrote {path}")
        elif args.command == "replay":
            from .flight_data import write_replay_report
            try:
                path = write_replay_report(args.log, args.out, strict=not args.allow_damaged,
                                           progress=False if args.no_progress else None)
            except ImportError as err:  # a .ulg without pyulog installed
                print(f"quadrobust: error: {error_message(err)}", file=sys.stderr)
                return 2
            print(f"quadrobust replay: wrote {path}")
        elif args.command == "sweep":
            from .sweep_cli import run_sweep_command
            return run_sweep_command(args)
        elif args.command == "montecarlo":
            from .montecarlo_cli import run_montecarlo_command
            return run_montecarlo_command(args)
    except (ValueError, OSError, MemoryError, qr.DivergenceError) as err:
        print(f"quadrobust: error: {error_message(err)}", file=sys.stderr)
        return 2
    return 0


def _json_ready(value):
    """NaN (a diverged run's metrics) as null: JSON has no NaN."""
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


if __name__ == "__main__":
    sys.exit(main())
