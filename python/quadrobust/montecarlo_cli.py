"""``quadrobust montecarlo``: a Monte Carlo campaign of a thesis preset from the shell.

Example::

    quadrobust montecarlo hover --n 200 --seed 7 --duration 10 \\
        --uncertain parameter_error.mass_scale='uniform(0.7,1.3)' \\
        --uncertain parameter_error.inertia_scale='uniform(0.7,1.3)' \\
        --uncertain wind.mean_velocity='scale(normal(1,0.2))' \\
        --variants classical,thesis,oracle --out mc.csv --summary mc_summary.csv

flies every sample with every variant (:func:`quadrobust.monte_carlo.monte_carlo`) on
a thread pool, streaming rows to ``--out`` (.csv, or .parquet with pyarrow); run the
same command again after an interruption and it resumes (``--no-resume`` starts
over). ``--summary`` writes :func:`quadrobust.monte_carlo.summarize`'s table.

Errors (bad spec, path, variant, file, a different campaign in ``--out``) exit with
status 2 and a one-line message before any run; Ctrl-C keeps the finished rows in
``--out`` and exits with 130.

Wiring into :mod:`quadrobust.cli`: ``add_montecarlo_parser(subparsers)`` in
``build_parser`` and ``return run_montecarlo_command(args)`` for ``args.command ==
"montecarlo"`` in ``main``.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time

from .sweep_cli import _error, add_base_options, check_base_options

__all__ = ["add_montecarlo_parser", "run_montecarlo_command", "parse_uncertain_item"]


def parse_uncertain_item(text: str) -> tuple[str, str]:
    """``PATH=SPEC`` as ``(path, spec text)`` (argparse ``type=``); the spec is parsed later,
    so its error names the path."""
    path, sep, spec = text.partition("=")
    path = path.strip()
    if not sep or not path or not spec.strip():
        raise argparse.ArgumentTypeError(f"{text!r} must look like PATH=SPEC, e.g. "
                                         "parameter_error.mass_scale=uniform(0.7,1.3)")
    return path, spec.strip()


def add_montecarlo_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``montecarlo`` subcommand to a ``parser.add_subparsers()`` object."""
    from . import experiments
    from .monte_carlo import SAMPLERS

    p = subparsers.add_parser(
        "montecarlo", help="Monte Carlo campaign of a preset over uncertain parameters; writes "
                           "a table (resumable) and a summary",
        description="Fly --n samples of the preset with the --uncertain parameters drawn from "
                    "their distributions, each by every --variants DOB variant (same draw and "
                    "seed), and write one row of metrics per run.")
    p.add_argument("preset", choices=experiments.PRESETS, help="the base scenario")
    p.add_argument("--n", type=int, required=True, help="samples (each flown by every variant)")
    p.add_argument("--seed", type=int, default=1, help="master seed, 0 .. 2**64 - 1 (default 1)")
    p.add_argument("--uncertain", action="append", type=parse_uncertain_item, default=[],
                   metavar="PATH=SPEC",
                   help="a dotted scenario path and its distribution: uniform(LO,HI), "
                        "normal(MEAN,STD), lognormal(MU,SIGMA), truncnormal(MEAN,STD,LO,HI), or "
                        "scale(...) around one for a factor on the preset's value (repeat)")
    p.add_argument("--variants", help="comma-separated DOB variants to fly each sample with "
                                      f"({', '.join(experiments.DOB_VARIANTS)}; default: the "
                                      "preset's own)")
    p.add_argument("--sampler", choices=SAMPLERS, default="random",
                   help="random (PCG64) or sobol (scrambled; needs scipy) (default random)")
    p.add_argument("--out", required=True, help="table: .csv or .parquet (needs pyarrow)")
    p.add_argument("--summary", help="summary table (per variant and metric): .csv, .json or "
                                     ".parquet")
    p.add_argument("--no-resume", action="store_true",
                   help="start over even if --out holds part of this campaign")
    p.add_argument("--batch-size", type=int, default=None,
                   help="runs per task, flown in one C++ call (default: about 100 000 control "
                        "steps per task, at least 4 tasks per worker)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on a Dask cluster: the scheduler's address (tcp://host:8786; needs "
                        "dask.distributed, and quadrobust on every worker); default: threads here")
    add_base_options(p, "of the base")
    return p




def run_montecarlo_command(args: argparse.Namespace) -> int:
    """Run a parsed ``quadrobust montecarlo`` command line; return the exit status
    (0 done, 2 bad argument with a one-line message, 130 interrupted)."""
    import warnings
    from concurrent.futures import ThreadPoolExecutor

    from ._core import DivergenceError
    from .cli import error_message, scenario_from_options
    from .monte_carlo import monte_carlo, parse_spec, summarize
    from .sweep import SweepInterrupted, save_table, table_format

    paths = [path for path, _ in args.uncertain]
    duplicated = sorted({p for p in paths if paths.count(p) > 1})
    if duplicated:
        return _error(f"--uncertain {duplicated[0]} is given more than once")
    if args.n < 1:
        return _error(f"--n ({args.n}) must be >= 1")
    problem = check_base_options(args)
    if problem:
        return _error(problem)
    if args.batch_size is not None and args.batch_size < 1:
        return _error(f"--batch-size ({args.batch_size}) must be >= 1")
    variants = None
    if args.variants is not None:
        variants = [v.strip() for v in args.variants.split(",")]
        if any(not v for v in variants) or len(set(variants)) != len(variants):
            return _error(f"--variants ({args.variants!r}) must be distinct comma-separated names")
    try:
        uncertainty = {path: parse_spec(path, spec) for path, spec in args.uncertain}
        table_format(args.out)
        if args.summary is not None:
            table_format(args.summary)
        base, _ = scenario_from_options(args.preset, args.dob, args.attitude, args.allocation)
        if args.duration is not None:
            base.duration = args.duration
        base.validate()
        workers = args.workers or os.cpu_count() or 1
        t0 = time.perf_counter()
        with contextlib.ExitStack() as stack:
            if args.scheduler is not None:
                try:
                    from dask.distributed import Client
                except ImportError:
                    raise ImportError("--scheduler needs dask.distributed (pip install "
                                      "'dask[distributed]')") from None
                pool = stack.enter_context(Client(args.scheduler))
                workers = sum(pool.nthreads().values())
                where = f"threads of the Dask cluster at {args.scheduler}"
            else:
                pool = stack.enter_context(ThreadPoolExecutor(max_workers=workers))
                where = "threads"
            stack.enter_context(warnings.catch_warnings())
            warnings.simplefilter("ignore", SweepInterrupted)  # reported below as a message
            table = monte_carlo(base, uncertainty, n=args.n, seed=args.seed, executor=pool,
                                variants=variants, out=args.out, resume=not args.no_resume,
                                progress=args.progress, sampler=args.sampler,
                                window_start=args.window_start, batch_size=args.batch_size)
        wall = time.perf_counter() - t0
        if table.attrs["interrupted"]:
            print(f"quadrobust montecarlo: interrupted; {len(table)} of "
                  f"{table.attrs['runs_total']} runs are in {args.out} (run again to resume)",
                  file=sys.stderr)
            return 130
        if args.summary is not None:
            save_table(summarize(table, seed=args.seed), args.summary)
    except (ValueError, TypeError, OSError, MemoryError, ImportError, DivergenceError) as err:
        return _error(error_message(err))
    except KeyboardInterrupt:
        print("quadrobust montecarlo: interrupted", file=sys.stderr)
        return 130
    ok = int((table["status"] == "ok").sum())
    extra = f", summary -> {args.summary}" if args.summary else ""
    print(f"quadrobust montecarlo {args.preset}: {len(table)} runs ({args.n} samples x "
          f"{len(table.attrs['variants'])} variants, {ok} ok) in {wall:.2f} s on {workers} "
          f"{where} -> {args.out}{extra}")
    return 0
