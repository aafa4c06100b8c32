"""Parameter sweeps over scenarios, on threads by default or on any executor.

Each run is one C++ call that releases the GIL, so the default thread pool uses
every core; any :class:`concurrent.futures.Executor` (a process pool, a Dask
``client.get_executor()``) works the same, because scenarios pickle. Seeds are
part of each job, so the same grid and seeds give the same numbers on any
executor and worker count.
"""

from __future__ import annotations

import copy
import itertools
import os
from concurrent.futures import Executor, ThreadPoolExecutor
from typing import Any, Iterable, Mapping

from . import _core
from .experiments import run_summary

__all__ = ["sweep", "expand_grid", "set_path", "get_path"]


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
    setattr(chain[-1], names[-1], value)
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


def sweep(base_scenario: _core.Scenario, grid: Mapping[str, Iterable[Any]],
          seeds: Iterable[int] = (1,), executor: Executor | None = None,
          window_start: float = 5.0, progress: bool = False):
    """Run every grid point for every seed; one DataFrame row per run.

    Parameters
    ----------
    base_scenario : Scenario
        Copied for each run; not modified.
    grid : mapping of dotted path -> values
        Paths address scenario fields (``'duration'``, ``'position_control.max_tilt'``);
        for a DOB slot the Q filter's fields can be named directly
        (``'position_dob.n_bandpass'`` is ``position_dob.q.n_bandpass``). An unknown path
        raises ValueError listing the valid names at that level.
    seeds : iterable of int
    executor : concurrent.futures.Executor, optional
        Default: a thread pool with one worker per core.
    window_start : float
        Start of the metrics window [s].
    progress : bool
        Show a tqdm progress bar (if tqdm is installed).

    Returns
    -------
    pandas.DataFrame
        Columns: the grid keys, ``seed``, ``status``, ``rms_<x..psi>``, ``max_<x..psi>``,
        ``xy_hull_area``, ``wall_seconds``. If interrupted (Ctrl-C), the runs finished so
        far, with ``df.attrs['interrupted'] = True``.
    """
    import pandas as pd

    points = expand_grid(grid)
    seeds = list(seeds)
    jobs, labels = [], []
    for point in points:
        s = copy.deepcopy(base_scenario)
        for path, value in point.items():
            set_path(s, path, value)
        for seed in seeds:
            job = copy.deepcopy(s)
            job.seed = seed
            job.validate()
            jobs.append(job)
            labels.append({**point, "seed": seed})
    own = executor is None
    pool = ThreadPoolExecutor(max_workers=os.cpu_count() or 1) if own else executor
    rows: list[dict] = []
    interrupted = False
    futures = [pool.submit(run_summary, job, window_start) for job in jobs]
    bar = None
    if progress:
        try:
            from tqdm.auto import tqdm
            bar = tqdm(total=len(futures), desc="sweep")
        except ImportError:
            bar = None
    try:
        for label, future in zip(labels, futures):
            r = future.result()
            row = dict(label)
            row["status"] = r["status"]
            for stat in ("rms", "max"):
                for key, value in r[stat].items():
                    row[f"{stat}_{key}"] = value
            row["xy_hull_area"] = r["xy_hull_area"]
            row["wall_seconds"] = r["wall_seconds"]
            rows.append(row)
            if bar is not None:
                bar.update(1)
    except KeyboardInterrupt:
        interrupted = True
        for f in futures:
            f.cancel()
    finally:
        if bar is not None:
            bar.close()
        if own:
            pool.shutdown(wait=not interrupted, cancel_futures=True)
    frame = pd.DataFrame(rows)
    frame.attrs["interrupted"] = interrupted
    return frame
