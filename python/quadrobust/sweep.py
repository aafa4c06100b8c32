"""Parameter sweeps over scenarios, on threads by default or on any executor.

Each run is one C++ call that releases the GIL, so the default thread pool uses
every core; any :class:`concurrent.futures.Executor` (a process pool, a Dask
``client.get_executor()``) works the same, because scenarios pickle. Seeds are
part of each job, so the same grid and seeds give the same numbers on any
executor and worker count.

A progress bar (:mod:`quadrobust.progress`) is shown when stderr is a terminal or
in a notebook. Ctrl-C stops the sweep: runs not started are cancelled, the ones
that finished come back (and with ``save_partial=path`` are written to a file),
with a :class:`SweepInterrupted` warning.
"""

from __future__ import annotations

import copy
import itertools
import json
import math
import os
import warnings
from concurrent.futures import Executor, ThreadPoolExecutor, as_completed
from pathlib import Path
from typing import Any, Iterable, Mapping

from . import _core
from .experiments import METRIC_KEYS, check_seed, check_window
from .progress import progress_bar

__all__ = ["sweep", "expand_grid", "set_path", "get_path", "save_table", "table_format",
           "SweepInterrupted"]

#: File formats of :func:`save_table`, by extension.
TABLE_FORMATS = (".csv", ".parquet", ".json")


class SweepInterrupted(UserWarning):
    """Warned when a sweep stops early (Ctrl-C) and returns only the finished runs."""


def _children(obj: Any) -> list[str]:
    names = getattr(type(obj), "field_names", None)
    if names is not None:
        return list(names)
    return [n for n in dir(obj) if not n.startswith("_") and not callable(getattr(obj, n))]


def _resolve(obj: Any, part: str, path: str) -> Any:
    """obj.part, or obj.q.part for a DobSettings (so 'position_dob.n_bandpass' works)."""
    if part in _children(obj):
        return getattr(obj, part)
    raise ValueError(f"sweep path {path!r}: {type(obj).__name__} has no field {part!r}; "
                     f"valid: {', '.join(_valid(obj))}")


def _valid(obj: Any) -> list[str]:
    names = _children(obj)
    if isinstance(obj, _core.DobSettings):
        names += _children(obj.q)
    return names


def _split(obj: Any, path: str) -> tuple[list[Any], list[str]]:
    parts = path.split(".")
    chain, names = [obj], []
    for i, part in enumerate(parts):
        current = chain[-1]
        if isinstance(current, _core.DobSettings) and part not in _children(current):
            if part in _children(current.q):
                chain.append(current.q)
                names.append("q")
                current = chain[-1]
        if i == len(parts) - 1:
            if part not in _children(current):
                raise ValueError(f"sweep path {path!r}: {type(current).__name__} has no field "
                                 f"{part!r}; valid: {', '.join(_valid(current))}")
            names.append(part)
        else:
            chain.append(_resolve(current, part, path))
            names.append(part)
    return chain, names


def get_path(obj: Any, path: str) -> Any:
    """The value at a dotted path, e.g. ``get_path(s, 'position_dob.n_bandpass')``."""
    chain, names = _split(obj, path)
    return getattr(chain[-1], names[-1])


def set_path(obj: Any, path: str, value: Any) -> None:
    """Set a dotted path in place; nested structs are written back up the chain."""
    chain, names = _split(obj, path)
    try:
        setattr(chain[-1], names[-1], value)
    except TypeError:
        # pybind11's "incompatible function arguments" dumps the whole struct; say what fits
        current = getattr(chain[-1], names[-1])
        if type(value) is int and type(current) is int:  # an int outside the C++ type's range
            raise ValueError(f"sweep path {path!r}: {value} is out of the field's integer "
                             f"range (now {current!r})") from None
        raise TypeError(f"sweep path {path!r}: cannot set {value!r} ({type(value).__name__}); "
                        f"the field takes {type(current).__name__} (now {current!r})") from None
    except ValueError as err:  # e.g. an enum string: "DobMode ('x') must be one of ..."
        raise ValueError(f"sweep path {path!r}: {err}") from None
    for parent, name, child in zip(reversed(chain[:-1]), reversed(names[:-1]), reversed(chain[1:])):
        setattr(parent, name, child)


def expand_grid(grid: Mapping[str, Iterable[Any]]) -> list[dict[str, Any]]:
    """Every combination of the grid's values, in key order (first key slowest)."""
    keys = list(grid)
    values = [list(grid[k]) for k in keys]
    for k, v in zip(keys, values):
        if not v:
            raise ValueError(f"sweep grid {k!r} has no values")
    return [dict(zip(keys, combo)) for combo in itertools.product(*values)]


def table_format(path) -> str:
    """The format :func:`save_table` would write ``path`` in; raise if it cannot.

    Checked before a sweep starts, so a bad ``--out`` fails in a second, not after
    the runs.

    Parameters
    ----------
    path : str or path-like
        Ends in ``.csv``, ``.parquet`` (needs pyarrow) or ``.json``; its directory
        must exist.

    Returns
    -------
    str
        The extension, lower case (``'.csv'``, ``'.parquet'`` or ``'.json'``).

    Raises
    ------
    ValueError
        For any other extension, a missing directory, or ``.parquet`` without pyarrow.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in TABLE_FORMATS:
        raise ValueError(f"output file ({str(path)!r}) must end in "
                         f"{', '.join(TABLE_FORMATS)}")
    if suffix == ".parquet":
        import importlib.util
        if importlib.util.find_spec("pyarrow") is None:
            raise ValueError(f"output file ({str(path)!r}): writing .parquet needs pyarrow "
                             "(pip install pyarrow); .csv and .json need nothing extra")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise ValueError(f"output file ({str(path)!r}): directory {str(parent)!r} does not exist")
    return suffix


def _plain(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None  # NaN (diverged run) -> null: JSON has no NaN
    if hasattr(value, "item"):  # numpy scalar
        return _plain(value.item())
    return value


def save_table(frame, path) -> Path:
    """Write a sweep's DataFrame in the format its extension names.

    Parameters
    ----------
    frame : pandas.DataFrame
        One row per run, as :func:`sweep` returns.
    path : str or path-like
        ``.csv`` (no index column), ``.parquet`` (pyarrow) or ``.json`` (a list of
        row objects; NaN written as null). Floats are written to round-trip exactly.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    path = Path(path)
    suffix = table_format(path)
    if suffix == ".csv":
        frame.to_csv(path, index=False)
    elif suffix == ".parquet":
        frame.to_parquet(path, index=False, engine="pyarrow")
    else:
        # not DataFrame.to_json: it rounds floats to 10 digits by default
        rows = [{str(k): _plain(v) for k, v in row.items()} for row in frame.to_dict("records")]
        path.write_text(json.dumps(rows, indent=1, allow_nan=False) + "\n")
    return path


def _row(label: dict, r: dict) -> dict:
    row = dict(label)
    row["status"] = r["status"]
    for stat in ("rms", "max"):
        for key, value in r[stat].items():
            row[f"{stat}_{key}"] = value
    row["xy_hull_area"] = r["xy_hull_area"]
    row["xy_ellipse_area"] = r["xy_ellipse_area"]
    row["wall_seconds"] = r["wall_seconds"]
    return row


def _columns(keys: Iterable[str]) -> list[str]:
    metrics = [f"{stat}_{k}" for stat in ("rms", "max") for k in METRIC_KEYS]
    return [*keys, "seed", "status", *metrics, "xy_hull_area", "xy_ellipse_area", "wall_seconds"]


def _describe(label: Mapping[str, Any]) -> str:
    """A run's grid point and seed as ``path=value, ..., seed=N``."""
    return ", ".join(f"{k}={v!r}" if isinstance(v, str) else f"{k}={v}" for k, v in label.items())


def _raise_naming_run(err: Exception, label: Mapping[str, Any], last: Mapping[str, Any] | None = None) -> None:
    """Re-raise a run's exception with its grid point and seed in front of the message (a
    task of several runs: its first and last)."""
    if last is None:
        message = f"sweep run {_describe(label)}: {err}"
    else:
        message = f"sweep runs {_describe(label)} .. {_describe(last)}: {err}"
    try:
        named = type(err)(message)
    except Exception:  # an exception type that does not take a message: keep it as it is
        raise err from None
    raise named from err


def sweep(base_scenario: _core.Scenario, grid: Mapping[str, Iterable[Any]],
          seeds: Iterable[int] = (1,), executor: Executor | None = None,
          window_start: float = 5.0, progress: bool | None = None, save_partial=None,
          batch_size: int | None = None):
    """Run every grid point for every seed; one DataFrame row per run.

    Parameters
    ----------
    base_scenario : Scenario
        Copied for each run; not modified.
    grid : mapping of dotted path -> values
        Paths address scenario fields (``'duration'``, ``'position_control.max_tilt'``);
        for a DOB slot the Q filter's fields can be named directly
        (``'position_dob.n_bandpass'`` is ``position_dob.q.n_bandpass``). An unknown path
        raises ValueError listing the valid names at that level; a value of the wrong
        type raises TypeError. Both happen before any run starts, as does the
        ValueError for a grid point that cannot fly (its message starts with
        ``sweep run <point>, seed=<n>:``). ``'seed'`` is not a grid key (use ``seeds``).
    seeds : iterable of int
        At least one, each in 0 .. 2**64 - 1 (ValueError otherwise).
    executor : concurrent.futures.Executor, optional
        Default: a thread pool with one worker per core, shut down on return. Any other
        executor (``ThreadPoolExecutor``, a spawn ``ProcessPoolExecutor``, Dask's
        ``client.get_executor()``) gives the same numbers; it is left running.
    window_start : float
        Start of the metrics window [s]; ValueError before any run if it is past the
        last step of a run.
    progress : bool, optional
        Show a progress bar (tqdm.auto); default: when stderr is a terminal or in a
        notebook (:func:`quadrobust.progress.progress_default`).
    save_partial : str or path-like, optional
        If the sweep stops early (Ctrl-C, or a run raises), write the rows that
        finished to this file (:func:`save_table` formats) before returning or
        re-raising. A sweep that completes writes nothing. An exception raised by
        a run is re-raised, same type, with the run's grid point and seed in front of
        its message.
    batch_size : int, optional
        Runs per task: each task flies its runs in one C++ call
        (:func:`quadrobust.simulate_batch`, metrics only), so the per-run Python cost
        (a future, a copy, a second validation) is paid once per task. Default: about
        100 000 control steps per task and at least 4 tasks per worker. Every batch size
        gives the same numbers; Ctrl-C and ``save_partial`` keep whole finished tasks.

    Returns
    -------
    pandas.DataFrame
        Rows in grid order (first key slowest, then seed). Columns: the grid keys,
        ``seed``, ``status``, ``rms_<x..psi>``, ``max_<x..psi>``, ``xy_hull_area``,
        ``xy_ellipse_area``, ``wall_seconds``. ``df.attrs['interrupted']`` says whether
        Ctrl-C stopped it; then only the finished runs are there (a
        :class:`SweepInterrupted` warning says how many), and ``df.attrs['runs_total']``
        is the number planned.
    """
    import pandas as pd

    if "seed" in grid:
        raise ValueError("sweep grid 'seed': the seeds come from seeds= (--seeds on the command "
                         "line), which would overwrite a grid's seed")
    points = expand_grid(grid)
    seeds = [check_seed(seed, "sweep seed") for seed in seeds]
    if not seeds:
        raise ValueError("sweep seeds: give at least one seed")
    if save_partial is not None:
        table_format(save_partial)
    jobs, labels = [], []
    for point in points:
        s = copy.deepcopy(base_scenario)
        for path, value in point.items():
            set_path(s, path, value)
        for seed in seeds:
            job = copy.deepcopy(s)
            job.seed = seed
            label = {**point, "seed": seed}
            try:
                job.validate()
                check_window(window_start, job)
            except ValueError as err:  # say which grid point cannot fly, before any run
                raise ValueError(f"sweep run {_describe(label)}: {err}") from None
            # what run_summary would fly: metrics of this window, computed in the loop
            job.metrics_window_start = window_start
            job.log_series = False
            jobs.append(job)
            labels.append(label)
    if batch_size is not None and (isinstance(batch_size, bool) or not isinstance(batch_size, int)
                                   or batch_size < 1):
        raise ValueError(f"sweep batch_size ({batch_size!r}) must be an integer >= 1")

    from .monte_carlo import auto_batch_size, run_batch  # (monte_carlo imports this module)

    results: list[dict | None] = [None] * len(jobs)
    futures: list = []
    chunks: list[range] = []

    def frame():
        rows = [_row(label, r) for label, r in zip(labels, results) if r is not None]
        out = pd.DataFrame(rows) if rows else pd.DataFrame(columns=_columns(grid))
        out.attrs["interrupted"] = interrupted
        out.attrs["runs_total"] = len(jobs)
        return out

    def store(chunk, summaries):
        for i, r in summaries:
            if r["status"].startswith("invalid"):  # validated above: a broken rule, say where
                raise RuntimeError(f"sweep run {_describe(labels[i])}: {r['status']}")
            results[i] = r

    def collect_done():
        for chunk, f in zip(chunks, futures):
            if f.done() and not f.cancelled() and f.exception() is None:
                store(chunk, f.result())

    own = executor is None
    workers = (os.cpu_count() or 1) if own else getattr(executor, "_max_workers", os.cpu_count() or 1)
    pool = ThreadPoolExecutor(max_workers=os.cpu_count() or 1) if own else executor
    if batch_size is None:
        steps = max((job.steps() * job.substeps for job in jobs), default=1)
        batch_size = auto_batch_size(steps, len(jobs), workers)
    interrupted = False
    try:
        with progress_bar(len(jobs), "sweep", progress) as bar:
            for start in range(0, len(jobs), batch_size):  # one by one: Ctrl-C here cancels them
                chunk = range(start, min(start + batch_size, len(jobs)))
                chunks.append(chunk)
                futures.append(pool.submit(run_batch, [(i, jobs[i]) for i in chunk], window_start))
            index = {f: k for k, f in enumerate(futures)}
            for f in as_completed(futures):
                chunk = chunks[index[f]]
                try:
                    summaries = f.result()
                except Exception as err:
                    _raise_naming_run(err, labels[chunk[0]],
                                      labels[chunk[-1]] if len(chunk) > 1 else None)
                store(chunk, summaries)
                bar.update(len(chunk))
    except KeyboardInterrupt:
        interrupted = True
        for f in futures:
            f.cancel()
        collect_done()
    except BaseException:
        for f in futures:
            f.cancel()
        if save_partial is not None:
            collect_done()
            save_table(frame(), save_partial)
        raise
    finally:
        if own:
            # after Ctrl-C do not wait for the runs in flight (each finishes on its own)
            pool.shutdown(wait=not interrupted, cancel_futures=True)
    out = frame()
    if interrupted:
        where = ""
        if save_partial is not None:
            where = f"; saved to {save_table(out, save_partial)}"
        warnings.warn(f"sweep interrupted: returning the {len(out)} of {len(jobs)} runs that "
                      f"finished{where}", SweepInterrupted, stacklevel=2)
    return out
