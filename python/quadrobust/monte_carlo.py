"""Monte Carlo campaigns over model uncertainty, with summaries and figures.

:func:`monte_carlo` flies ``n`` samples of a base scenario whose uncertain fields
(dotted paths, as in :func:`quadrobust.sweep.sweep`) are drawn from distributions,
each sample flown by every variant with the same draw and run seed (a paired
comparison). Runs are metrics-only and batched: each executor task builds its
scenarios from the variant's base and the drawn numbers, and flies them in one
:func:`quadrobust.simulate_batch` call (C++, GIL released, no series kept), so memory
stays flat and the Python work per run is a few tens of microseconds; rows stream to a
CSV file as they finish, and an interrupted
campaign resumes without rerunning finished samples. :func:`summarize` gives means,
quantiles, bootstrap CIs and the divergence rate with a Wilson CI per variant.

Example::

    import quadrobust as qr
    from quadrobust.monte_carlo import Normal, Scale, Uniform, monte_carlo, summarize

    base = qr.Scenario.hover()
    base.duration = 10.0
    table = monte_carlo(base, uncertainty={
        "parameter_error.mass_scale": Uniform(0.7, 1.3),
        "parameter_error.inertia_scale": Uniform(0.7, 1.3),
        "wind.mean_velocity": Scale(Normal(1.0, 0.2)),
    }, n=500, seed=7, variants=["classical", "thesis", "oracle"], out="mc.csv")
    print(summarize(table))

Determinism. The draws depend on the master seed only: ``SeedSequence(seed)`` is
split in two independent PCG64 streams, one giving each sample its run seed
(``Scenario.seed``, a uniform 64-bit integer), the other the uniform numbers that
each distribution turns into its value by its inverse CDF (in path order, one column
per path; with ``sampler='sobol'`` a scrambled Sobol sequence seeded from that
stream). Both are drawn up front, row by row, so sample ``i`` is the same whatever
``n`` is (the first ``k`` samples of a campaign of ``n`` are the campaign of ``k``),
and each run is an independent pure function of its scenario: the same seed gives
the same table on any executor, worker count or batch size. ``wall_seconds`` is the
only column that changes from one run to the next.
"""

from __future__ import annotations

import copy
import csv
import hashlib
import io
import json
import math
import os
import re
import warnings
import zlib
from concurrent.futures import FIRST_COMPLETED, Executor, ThreadPoolExecutor, wait
from pathlib import Path
from statistics import NormalDist
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from . import _core
from .experiments import METRIC_KEYS, check_seed, check_window
from .progress import progress_bar
from .sweep import SweepInterrupted, get_path

__all__ = ["Uniform", "Normal", "LogNormal", "TruncatedNormal", "Scale", "parse_spec",
           "parse_spec_text", "draw_samples", "monte_carlo", "read_table", "summarize",
           "wilson_interval", "bootstrap_mean_ci", "plot_metric_distribution",
           "plot_metric_vs_parameters", "result_summary", "SAMPLERS", "METRIC_COLUMNS"]

#: Accepted ``sampler=`` values.
SAMPLERS = ("random", "sobol")

#: The metric columns of a Monte Carlo table (as :func:`quadrobust.sweep.sweep`'s).
METRIC_COLUMNS = tuple([f"{stat}_{k}" for stat in ("rms", "max") for k in METRIC_KEYS]
                       + ["xy_hull_area", "xy_ellipse_area"])

#: Status prefix of a sample whose drawn scenario cannot fly (Scenario.validate refused it).
INVALID_PREFIX = "invalid: "

#: Status of a run that completed (SimulationLog.message of a finished run).
OK_STATUS = "ok"

_STANDARD_NORMAL = NormalDist()


# --------------------------------------------------------------------------- distributions

def _finite(value, path: str, what: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"uncertainty {path!r}: {what} ({value!r}) must be a number") from None
    if isinstance(value, bool) or not math.isfinite(x):
        raise ValueError(f"uncertainty {path!r}: {what} ({value!r}) must be a finite number")
    return x


def _open_unit(u: np.ndarray) -> np.ndarray:
    """Uniforms in [0, 1) moved to bin centres of a 2**-53 grid, so strictly inside (0, 1)
    (an inverse CDF at 0 is -inf)."""
    return (np.floor(np.asarray(u, dtype=float) * 2.0**53) + 0.5) / 2.0**53


def _normal_ppf(p: np.ndarray) -> np.ndarray:
    # the stdlib's inverse CDF (Wichura's AS241), the same bits on every machine whether or
    # not scipy is installed
    return np.array([_STANDARD_NORMAL.inv_cdf(float(x)) for x in np.ravel(p)]).reshape(np.shape(p))


class Distribution:
    """A scalar distribution that maps uniforms u in (0, 1) to values by its inverse CDF."""

    kind = ""

    def ppf(self, u: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def params(self) -> dict:  # pragma: no cover - abstract
        raise NotImplementedError

    def to_dict(self) -> dict:
        """The spec as JSON data (``{"kind": ..., params}``; :func:`parse_spec` reads it)."""
        return {"kind": self.kind, **self.params()}

    def check(self, path: str) -> "Distribution":
        """Validate the parameters; ValueError naming ``path`` and the rule."""
        return self

    def __eq__(self, other):
        return type(other) is type(self) and other.to_dict() == self.to_dict()

    def __repr__(self):
        args = ", ".join(f"{v!r}" for v in self.params().values())
        return f"{type(self).__name__}({args})"


class Uniform(Distribution):
    """Uniform on [low, high), low < high."""

    kind = "uniform"

    def __init__(self, low: float, high: float):
        self.low, self.high = low, high

    def params(self):
        return {"low": self.low, "high": self.high}

    def check(self, path):
        lo = _finite(self.low, path, "Uniform low")
        hi = _finite(self.high, path, "Uniform high")
        if not lo < hi:
            raise ValueError(f"uncertainty {path!r}: Uniform low ({self.low!r}) must be < high "
                             f"({self.high!r})")
        self.low, self.high = lo, hi
        return self

    def ppf(self, u):
        return self.low + (self.high - self.low) * u


class Normal(Distribution):
    """Normal with mean ``mean`` and standard deviation ``std`` > 0."""

    kind = "normal"

    def __init__(self, mean: float, std: float):
        self.mean, self.std = mean, std

    def params(self):
        return {"mean": self.mean, "std": self.std}

    def check(self, path):
        self.mean = _finite(self.mean, path, "Normal mean")
        self.std = _finite(self.std, path, "Normal std")
        if not self.std > 0:
            raise ValueError(f"uncertainty {path!r}: Normal std ({self.std!r}) must be > 0")
        return self

    def ppf(self, u):
        return self.mean + self.std * _normal_ppf(u)


class LogNormal(Distribution):
    """exp(N(mu, sigma)): ``mu`` and ``sigma`` > 0 are the mean and std of the logarithm
    (numpy's convention; the median is exp(mu), so ``LogNormal(0, 0.1)`` is a factor
    around 1)."""

    kind = "lognormal"

    def __init__(self, mu: float, sigma: float):
        self.mu, self.sigma = mu, sigma

    def params(self):
        return {"mu": self.mu, "sigma": self.sigma}

    def check(self, path):
        self.mu = _finite(self.mu, path, "LogNormal mu")
        self.sigma = _finite(self.sigma, path, "LogNormal sigma")
        if not self.sigma > 0:
            raise ValueError(f"uncertainty {path!r}: LogNormal sigma ({self.sigma!r}) must be > 0")
        return self

    def ppf(self, u):
        return np.exp(self.mu + self.sigma * _normal_ppf(u))


class TruncatedNormal(Distribution):
    """N(mean, std) restricted to [low, high] (low < high; the interval must hold at least
    1e-9 of the normal's probability, else the inverse CDF has no precision left)."""

    kind = "truncated_normal"

    def __init__(self, mean: float, std: float, low: float, high: float):
        self.mean, self.std, self.low, self.high = mean, std, low, high

    def params(self):
        return {"mean": self.mean, "std": self.std, "low": self.low, "high": self.high}

    def check(self, path):
        self.mean = _finite(self.mean, path, "TruncatedNormal mean")
        self.std = _finite(self.std, path, "TruncatedNormal std")
        self.low = _finite(self.low, path, "TruncatedNormal low")
        self.high = _finite(self.high, path, "TruncatedNormal high")
        if not self.std > 0:
            raise ValueError(f"uncertainty {path!r}: TruncatedNormal std ({self.std!r}) must be > 0")
        if not self.low < self.high:
            raise ValueError(f"uncertainty {path!r}: TruncatedNormal low ({self.low!r}) must be "
                             f"< high ({self.high!r})")
        mass = self._cdf(self.high) - self._cdf(self.low)
        if not mass >= 1e-9:
            raise ValueError(f"uncertainty {path!r}: TruncatedNormal [{self.low:g}, {self.high:g}] "
                             f"holds {mass:.3g} of N({self.mean:g}, {self.std:g}); it must hold "
                             "at least 1e-9")
        return self

    def _cdf(self, x):
        return _STANDARD_NORMAL.cdf((x - self.mean) / self.std)

    def ppf(self, u):
        lo, hi = self._cdf(self.low), self._cdf(self.high)
        x = self.mean + self.std * _normal_ppf(lo + (hi - lo) * u)
        # only the last bits of rounding can step outside; the bounds are part of the law
        return np.clip(x, self.low, self.high)


class Scale:
    """The base scenario's value times a factor drawn from ``factor``.

    ``Scale(Uniform(0.7, 1.3))`` on ``nominal.mass`` flies 0.7-1.3x the base mass; on a
    vector field (``wind.mean_velocity``) every component is scaled by the same factor.
    The table's column for the path holds the factor.
    """

    kind = "scale"

    def __init__(self, factor: Distribution):
        self.factor = factor

    def to_dict(self):
        return {"kind": "scale", "factor": self.factor.to_dict()}

    def check(self, path):
        if not isinstance(self.factor, Distribution):
            raise ValueError(f"uncertainty {path!r}: Scale takes a distribution (Uniform, Normal, "
                             f"LogNormal, TruncatedNormal), not {self.factor!r}")
        self.factor.check(path)
        return self

    def ppf(self, u):
        return self.factor.ppf(u)

    def __eq__(self, other):
        return type(other) is type(self) and other.to_dict() == self.to_dict()

    def __repr__(self):
        return f"Scale({self.factor!r})"


_KINDS = {"uniform": (Uniform, ("low", "high")),
          "normal": (Normal, ("mean", "std")),
          "lognormal": (LogNormal, ("mu", "sigma")),
          "truncated_normal": (TruncatedNormal, ("mean", "std", "low", "high"))}


def parse_spec(path: str, spec) -> Distribution | Scale:
    """A validated distribution for ``path`` from an object, a dict or a text.

    Parameters
    ----------
    path : str
        The dotted scenario path (named in every error).
    spec : Distribution, Scale, dict or str
        An instance (``Uniform(0.7, 1.3)``, ``Scale(Normal(1, 0.1))``); a dict
        ``{"kind": "uniform", "low": 0.7, "high": 1.3}`` with kind ``uniform``,
        ``normal`` (mean, std), ``lognormal`` (mu, sigma), ``truncated_normal``
        (mean, std, low, high), the same kinds with ``_scale`` appended (a
        :class:`Scale` of it), or ``{"kind": "scale", "factor": {...}}``; or a text
        (:func:`parse_spec_text`).

    Raises
    ------
    ValueError
        Naming the path and the rule: unknown kind, missing or extra parameters,
        non-finite values, std/sigma <= 0, low >= high.
    """
    if isinstance(spec, str):
        return parse_spec_text(path, spec)
    if isinstance(spec, (Distribution, Scale)):
        return copy.deepcopy(spec).check(path)
    if not isinstance(spec, Mapping):
        raise ValueError(f"uncertainty {path!r}: {spec!r} is not a distribution (give Uniform(lo, "
                         "hi), Normal(mean, std), LogNormal(mu, sigma), TruncatedNormal(mean, std, "
                         "lo, hi), Scale(...), a dict with 'kind' or a text like 'uniform(0.7,1.3)')")
    spec = dict(spec)
    kind = spec.pop("kind", None)
    if kind == "scale":
        if set(spec) != {"factor"}:
            raise ValueError(f"uncertainty {path!r}: kind 'scale' takes exactly 'factor' "
                             f"(a distribution), got {sorted(spec)}")
        return Scale(parse_spec(path, spec["factor"])).check(path)
    scaled = isinstance(kind, str) and kind.endswith("_scale")
    name = kind[: -len("_scale")] if scaled else kind
    if name not in _KINDS:
        kinds = [*_KINDS, *(k + "_scale" for k in _KINDS), "scale"]
        raise ValueError(f"uncertainty {path!r}: kind ({kind!r}) must be one of {', '.join(kinds)}")
    cls, names = _KINDS[name]
    if set(spec) != set(names):
        raise ValueError(f"uncertainty {path!r}: kind {kind!r} takes {', '.join(names)}; got "
                         f"{', '.join(sorted(spec)) or 'nothing'}")
    dist = cls(*(spec[n] for n in names)).check(path)
    return Scale(dist) if scaled else dist


_TEXT = re.compile(r"^\s*([a-z_]+)\s*\((.*)\)\s*$", re.S)
_TEXT_KINDS = {"uniform": "uniform", "normal": "normal", "lognormal": "lognormal",
               "truncnormal": "truncated_normal", "truncated_normal": "truncated_normal"}


def parse_spec_text(path: str, text: str) -> Distribution | Scale:
    """A distribution from text: ``uniform(LO,HI)``, ``normal(MEAN,STD)``,
    ``lognormal(MU,SIGMA)``, ``truncnormal(MEAN,STD,LO,HI)``, or ``scale(...)`` /
    ``x(...)`` around one of them (``scale(uniform(0.7,1.3))``: 0.7-1.3x the base value).

    Raises
    ------
    ValueError
        Naming the path, the text and the accepted forms.
    """
    forms = ("uniform(LO,HI), normal(MEAN,STD), lognormal(MU,SIGMA), truncnormal(MEAN,STD,LO,HI) "
             "or scale(...) around one")
    m = _TEXT.match(text.lower())
    if not m:
        raise ValueError(f"uncertainty {path!r}: {text!r} must look like {forms}")
    name, inner = m.group(1), m.group(2)
    if name in ("scale", "x"):
        return Scale(parse_spec_text(path, inner)).check(path)
    if name not in _TEXT_KINDS:
        raise ValueError(f"uncertainty {path!r}: {text!r}: unknown distribution {name!r}; "
                         f"use {forms}")
    kind = _TEXT_KINDS[name]
    names = _KINDS[kind][1]
    parts = [p.strip() for p in inner.split(",")]
    if len(parts) != len(names):
        raise ValueError(f"uncertainty {path!r}: {text!r}: {name} takes {len(names)} numbers "
                         f"({', '.join(names)}), got {len(parts) if inner.strip() else 0}")
    values = []
    for n, p in zip(names, parts):
        try:
            values.append(float(p))
        except ValueError:
            raise ValueError(f"uncertainty {path!r}: {text!r}: {n} ({p!r}) is not a number") from None
    return parse_spec(path, {"kind": kind, **dict(zip(names, values))})


# --------------------------------------------------------------------------- sampling

def _check_n(n) -> int:
    import numbers
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 1:
        raise ValueError(f"monte_carlo n ({n!r}) must be an integer >= 1")
    return int(n)


def _sobol(d: int, n: int, rng: np.random.Generator) -> np.ndarray:
    try:
        from scipy.stats import qmc
    except ImportError:
        raise ImportError("sampler='sobol' needs scipy (pip install scipy, or the package's "
                          "'test' extra); sampler='random' needs nothing extra") from None
    try:
        engine = qmc.Sobol(d, scramble=True, rng=rng)
    except TypeError:  # scipy < 1.15 names the argument seed
        engine = qmc.Sobol(d, scramble=True, seed=rng)
    with warnings.catch_warnings():
        # "balance properties ... n a power of 2": a prefix of the sequence is still a valid
        # low-discrepancy design, only not a perfectly balanced one (said in the docstring)
        warnings.simplefilter("ignore", UserWarning)
        return engine.random(n)


def draw_samples(specs: Mapping[str, Any], n: int, seed: int, sampler: str = "random"):
    """The run seeds and the drawn values of a campaign (see the module's Determinism note).

    Parameters
    ----------
    specs : mapping of path -> distribution (parsed with :func:`parse_spec`)
    n : int
    seed : int
        Master seed, 0 .. 2**64 - 1.
    sampler : {'random', 'sobol'}

    Returns
    -------
    run_seeds : numpy.ndarray of uint64, shape (n,)
    values : dict of path -> numpy.ndarray of float, shape (n,)
        The distribution's value (for :class:`Scale`, the factor).
    """
    n = _check_n(n)
    seed = check_seed(seed, "monte_carlo seed")
    if sampler not in SAMPLERS:
        raise ValueError(f"monte_carlo sampler ({sampler!r}) must be one of {', '.join(SAMPLERS)}")
    specs = {path: parse_spec(path, spec) for path, spec in specs.items()}
    seed_stream, value_stream = np.random.SeedSequence(seed).spawn(2)
    run_seeds = np.random.Generator(np.random.PCG64(seed_stream)).integers(
        0, 2**64, size=n, dtype=np.uint64)
    rng = np.random.Generator(np.random.PCG64(value_stream))
    d = len(specs)
    if d == 0:
        u = np.empty((n, 0))
    elif sampler == "random":
        u = rng.random((n, d))  # row-major from the stream: sample i is the same for any n
    else:
        u = _sobol(d, n, rng)
    u = _open_unit(u)
    values = {path: np.asarray(spec.ppf(u[:, j]), dtype=float)
              for j, (path, spec) in enumerate(specs.items())}
    return run_seeds, values


def _check_target(scenario, path: str, spec) -> Any:
    """The base value at ``path``; ValueError if the spec cannot be applied to that field."""
    if path == "seed":
        raise ValueError("uncertainty 'seed': every sample gets its own run seed from the master "
                         "seed (seed=); it is not an uncertain parameter")
    value = get_path(scenario, path)  # ValueError naming valid fields for an unknown path
    if isinstance(value, bool) or not isinstance(value, (int, float, np.ndarray)):
        raise ValueError(f"uncertainty {path!r}: the field holds {type(value).__name__} "
                         f"({value!r}); only numeric fields can be uncertain")
    if isinstance(value, np.ndarray):
        if not isinstance(spec, Scale):
            raise ValueError(f"uncertainty {path!r}: the field is a vector of {value.size}; give "
                             "a Scale(...) (every component times one factor) or name a scalar")
        return np.array(value, dtype=float)
    if isinstance(value, int):
        raise ValueError(f"uncertainty {path!r}: the field is an integer ({value}); only "
                         "real-valued fields can be uncertain")
    return float(value)


# --------------------------------------------------------------------------- campaign

def _variant_functions(variants) -> dict[str, Callable]:
    from .experiments import DOB_VARIANTS, configure

    if variants is None:
        return {"base": lambda s: s}
    if isinstance(variants, Mapping):
        out = dict(variants)
        for label, fn in out.items():
            if not isinstance(label, str) or not label or "," in label:
                raise ValueError(f"monte_carlo variants: label {label!r} must be a non-empty "
                                 "string without commas")
            if not callable(fn):
                raise ValueError(f"monte_carlo variants[{label!r}] ({fn!r}) must be a function "
                                 "scenario -> scenario")
    else:
        names = list(variants) if not isinstance(variants, str) else [variants]
        for name in names:
            if name not in DOB_VARIANTS:
                raise ValueError(f"monte_carlo variants: {name!r} must be one of "
                                 f"{', '.join(DOB_VARIANTS)} (experiments.configure's names), or "
                                 "give a dict label -> function")
        out = {name: (lambda s, name=name: configure(s, name)) for name in names}
    if not out:
        raise ValueError("monte_carlo variants: give at least one")
    if len(set(out)) != len(out):
        raise ValueError("monte_carlo variants: labels must be unique")
    return out


def _columns(paths: Iterable[str]) -> list[str]:
    return ["sample", "variant", "seed", *paths, "status", *METRIC_COLUMNS, "wall_seconds"]


def _digest(data) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


def _definition(variant_bases: Mapping[str, Any], specs, seed, sampler, window_start) -> dict:
    """What identifies a campaign (its samples and how they fly); n is not part of it,
    because sample i does not depend on n (so a campaign can be extended)."""
    from .scenario_io import scenario_to_dict

    return {"format": "quadrobust-monte-carlo", "version": 1,
            "seed": int(seed), "sampler": sampler, "window_start": float(window_start),
            "uncertainty": {p: s.to_dict() for p, s in specs.items()},
            "variants": {label: _digest(_flown_fields(scenario_to_dict(s)))
                         for label, s in variant_bases.items()}}


def _flown_fields(data: dict) -> dict:
    """A scenario's fields without those every run overwrites (seed, metrics-only switches)."""
    return {k: v for k, v in data.items()
            if k not in ("seed", "log_series", "metrics_window_start")}


def _differences(old: Mapping, new: Mapping) -> list[str]:
    out = []
    for key in sorted(set(old) | set(new)):
        if key in ("n", "columns"):
            continue
        a, b = old.get(key), new.get(key)
        if a == b:
            continue
        if key == "variants" and isinstance(a, dict) and isinstance(b, dict):
            if list(a) != list(b):
                out.append(f"variants {list(a)} vs now {list(b)}")
            for label in b:
                if label in a and a[label] != b[label]:
                    out.append(f"variant {label!r} flies a different scenario (base or variant "
                               "function changed)")
        elif key == "uncertainty" and isinstance(a, dict) and isinstance(b, dict):
            for p in sorted(set(a) | set(b)):
                if a.get(p) != b.get(p):
                    out.append(f"uncertainty {p!r}: {a.get(p)} vs now {b.get(p)}")
            if list(a) != list(b) and not out:
                out.append(f"uncertainty paths in order {list(a)} vs now {list(b)}")
        else:
            out.append(f"{key} {a!r} vs now {b!r}")
    return out


def _sidecar(out: Path) -> Path:
    return out.with_name(out.name + ".campaign.json")


def _journal(out: Path) -> Path:
    """Where rows stream: the CSV itself, or beside a .parquet until the campaign completes."""
    return out if out.suffix.lower() == ".csv" else out.with_name(out.name + ".partial.csv")


def _format(value) -> str:
    if isinstance(value, (float, np.floating)):
        return repr(float(value))  # shortest repr: reads back to the same double
    return str(value)


def _lines(rows: Iterable[Mapping], columns: Sequence[str]) -> list[str]:
    """Each row as one CSV line (quoted where needed), newline included."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    out = []
    for row in rows:
        writer.writerow([_format(row[c]) for c in columns])
        out.append(buffer.getvalue())
        buffer.seek(0)
        buffer.truncate()
    return out


def _write_rows(handle, rows: Iterable[Mapping], columns: Sequence[str]) -> None:
    handle.write("".join(_lines(rows, columns)))


def read_table(path):
    """A Monte Carlo table written by :func:`monte_carlo` (CSV or parquet), exactly.

    A CSV's last line is dropped if it is incomplete (the process was killed while
    writing it); floats read back bit for bit.
    """
    import pandas as pd

    path = Path(path)
    if path.suffix.lower() == ".parquet":
        return pd.read_parquet(path)
    text = path.read_text()
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    if not text:
        return pd.DataFrame()
    header = next(csv.reader([text[: text.find("\n")]]))
    numeric = [c for c in header if c not in ("variant", "status")]
    # pandas >= 3 parses floats round-trip by default (and deprecates the option)
    exact = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}
    return pd.read_csv(io.StringIO(text), keep_default_na=False,
                       na_values={c: ["nan"] for c in numeric},
                       dtype={"variant": str, "status": str, "seed": np.uint64, "sample": np.int64},
                       **exact)


_INDEX_PREFIX = re.compile(r"^scenarios\[\d+\]: ")


def result_summary(result: _core.BatchRunResult, window_start: float) -> dict:
    """:func:`quadrobust.experiments.summarize` of one :func:`quadrobust.simulate_batch` run.

    The same dict, number for number, that ``summarize(simulate(scenario), window_start)``
    gives for a scenario whose ``metrics_window_start`` is ``window_start`` (the loop
    computed those metrics; NaN metrics for a run that diverged). A scenario that did not
    validate gets only ``status``: ``'invalid: '`` and the validation message, without the
    batch index (a table must not depend on how its runs were batched).
    """
    if result.status == "invalid":
        return {"status": INVALID_PREFIX + " ".join(_INDEX_PREFIX.sub("", result.message).split())}
    out = {"status": result.message, "steps": int(result.steps),
           "wall_seconds": float(result.wall_seconds)}
    if result.status in ("diverged", "not_run") or result.steps == 0:
        nan = {k: math.nan for k in METRIC_KEYS}
        out.update(rms=dict(nan), max=dict(nan), xy_hull_area=math.nan, xy_ellipse_area=math.nan)
        return out
    m = result.metrics
    if m.samples == 0 or m.window_start != window_start:
        # what summarize raises (an empty window is a wrong argument, not a result)
        return {"status": INVALID_PREFIX + f"window_start ({window_start:g} s) is not the run's "
                f"metrics window ({m.window_start:g} s, {m.samples} steps in it)"}
    out.update(rms=m.rms, max=m.max, xy_hull_area=m.xy_hull_area,
               xy_ellipse_area=m.xy_ellipse_area)
    return out


def run_batch(jobs: list, window_start: float) -> list[tuple]:
    """Fly a batch of (key, scenario) in one :func:`quadrobust.simulate_batch` call; one
    (key, :func:`result_summary`) per job. Module level so it pickles.

    Each scenario's ``metrics_window_start`` must be ``window_start``; the batch forces
    ``log_series`` off, so this is :func:`~quadrobust.experiments.run_summary` without its
    defensive copy, its second validation and its per-run Python call: the same numbers.
    """
    results = _core.simulate_batch([scenario for _, scenario in jobs])
    return [(key, result_summary(r, window_start)) for (key, _), r in zip(jobs, results)]


#: Worker-side cache of the campaign's variant bases, unpickled once per worker process
#: (a campaign ships them pickled once, not with every run). Key: the pickle's digest.
_BASES_CACHE: dict[str, dict] = {}


def _unpickled_bases(blob: tuple[str, bytes]) -> dict:
    import pickle

    token, data = blob
    bases = _BASES_CACHE.get(token)
    if bases is None:
        if len(_BASES_CACHE) >= 4:  # a worker serving several campaigns keeps the latest few
            _BASES_CACHE.pop(next(iter(_BASES_CACHE)))
        bases = _BASES_CACHE[token] = pickle.loads(data)
    return bases


def _fly_draws(bases, specs: dict, window_start: float, draws: list) -> list[tuple]:
    """Build and fly a batch of samples on the worker. Module level so it pickles.

    ``bases`` maps label -> (variant base scenario, base values of the uncertain paths),
    or is that mapping pickled (token, bytes) for executors that pickle their tasks;
    ``draws`` is a list of ((sample, label), run seed, drawn values in ``specs`` order).
    Building the scenarios here (a copy and a few field writes each) instead of shipping
    them keeps the per-run work of the submitting process to a few numbers: one pickled
    Scenario is ~6 kB and ~1.7 ms of CPU to pickle.
    """
    if isinstance(bases, tuple):
        bases = _unpickled_bases(bases)
    plans = {}
    jobs = []
    for key, run_seed, drawn in draws:
        base, base_values = bases[key[1]]
        plan = plans.get(key[1])
        if plan is None:
            plan = plans[key[1]] = _write_plan(base, specs, base_values)
        s = copy.deepcopy(base)
        _write_draws(s, plan, drawn)
        s.seed = run_seed
        s.metrics_window_start = window_start
        jobs.append((key, s))
    return run_batch(jobs, window_start)


def _write_plan(scenario, specs: Mapping[str, Any], base_values: Mapping[str, Any]) -> list:
    """How to write one run's draws: the uncertain paths grouped by the struct that holds
    them (``parameter_error.mass_scale`` and ``parameter_error.inertia_scale`` share one),
    so each struct is read and written back once per run instead of once per path (what
    :func:`quadrobust.sweep.set_path` does, ~20 us a path). Entries: (attribute chain to
    the struct, [(field, column of the draw, spec, base value)])."""
    from .sweep import _split

    groups: dict[tuple, list] = {}
    for column, (path, spec) in enumerate(specs.items()):
        _, names = _split(scenario, path)
        groups.setdefault(tuple(names[:-1]), []).append((names[-1], column, spec, base_values[path]))
    return list(groups.items())


def _write_draws(scenario, plan: list, drawn: Sequence[float]) -> None:
    """Set one run's drawn values: a :class:`Scale` multiplies the base value (every
    component of a vector), any other spec sets the value; the same fields and values as
    :func:`quadrobust.sweep.set_path` path by path."""
    for chain_names, fields in plan:
        chain = [scenario]
        for name in chain_names:
            chain.append(getattr(chain[-1], name))
        holder = chain[-1]
        for field, column, spec, base_value in fields:
            value = drawn[column]
            if isinstance(spec, Scale):
                value = base_value * value if isinstance(base_value, np.ndarray) else \
                    float(base_value) * value
            setattr(holder, field, value if isinstance(value, np.ndarray) else float(value))
        # nested structs come out of pybind11 as copies: write them back up the chain
        for parent, name, child in zip(reversed(chain[:-1]), reversed(chain_names),
                                       reversed(chain[1:])):
            setattr(parent, name, child)


def auto_batch_size(steps_per_run: int, runs: int, workers: int) -> int:
    """Runs per task when none is given: about 100 000 control steps (0.1-0.3 s of CPU, so a
    distributed executor's few ms per task stay under ~2 %), at most 256 runs, and small
    enough that every worker gets at least 4 tasks."""
    by_cost = max(1, min(256, 100_000 // max(1, steps_per_run)))
    by_spread = max(1, -(-runs // (4 * max(1, workers))))
    return min(by_cost, by_spread)


def _executor_and_workers(executor):
    """(executor to submit to, whether it is ours to shut down, worker threads it has)."""
    if executor is None:
        workers = os.cpu_count() or 1
        return ThreadPoolExecutor(max_workers=workers), True, workers
    client = None
    if hasattr(executor, "get_executor") and hasattr(executor, "nthreads"):
        client = executor  # a dask.distributed Client: its concurrent.futures face
        executor = client.get_executor()
    else:
        client = getattr(executor, "_client", None)  # dask's ClientExecutor keeps its Client
    workers = None
    if client is not None:
        try:
            workers = sum(client.nthreads().values())
        except Exception:  # a client that cannot answer (not connected): count cores
            workers = None
    if workers is None:
        workers = getattr(executor, "_max_workers", None) or os.cpu_count() or 1
    return executor, False, max(1, int(workers))


def _metrics_row(r: Mapping) -> dict:
    row = {"status": r["status"]}
    for stat in ("rms", "max"):
        for k in METRIC_KEYS:
            row[f"{stat}_{k}"] = r.get(stat, {}).get(k, math.nan)
    row["xy_hull_area"] = r.get("xy_hull_area", math.nan)
    row["xy_ellipse_area"] = r.get("xy_ellipse_area", math.nan)
    row["wall_seconds"] = r.get("wall_seconds", math.nan)
    return row


def monte_carlo(base: _core.Scenario, uncertainty: Mapping[str, Any], n: int, seed: int = 1, *,
                executor: Executor | None = None, variants=None, out=None, resume: bool = True,
                progress: bool | None = None, sampler: str = "random",
                window_start: float | None = None, batch_size: int | None = None,
                max_in_flight: int | None = None):
    """Fly ``n`` samples of uncertain scenarios, each by every variant; one row per run.

    Parameters
    ----------
    base : Scenario
        Copied; not modified.
    uncertainty : mapping of dotted path -> distribution
        :class:`Uniform`, :class:`Normal`, :class:`LogNormal`, :class:`TruncatedNormal`,
        :class:`Scale` (a factor on the base value), or their dict/text forms
        (:func:`parse_spec`). Paths as :func:`quadrobust.sweep.set_path`
        (``'parameter_error.mass_scale'``, ``'wind.turbulence.sigma_u'``...). May be empty
        (then only the run seed varies). ``'seed'`` is refused: each sample's run seed
        is drawn from ``seed``.
    n : int
        Samples (>= 1); every variant flies each.
    seed : int
        Master seed, 0 .. 2**64 - 1.
    executor : concurrent.futures.Executor or dask.distributed.Client, optional
        Default: a thread pool with one worker per core (shut down on return). A process
        pool, a Dask ``client.get_executor()`` or the ``Client`` itself (then its
        executor is used) give the same table (left running). On a multi-machine Dask
        cluster the call is the same: ``Client("tcp://scheduler:8786")`` handed in; the
        workers need quadrobust installed (the same version), nothing else.
    variants : dict label -> function(scenario) -> scenario, or list of names, optional
        Names are :func:`quadrobust.experiments.configure` DOB variants. Each variant is
        applied to ``base`` first, then every sample's draw to a copy of that (so a
        :class:`Scale` scales the variant's value), with the same run seed. Default: one
        variant ``'base'``, the base scenario.
    out : str or path-like, optional
        ``.csv``: rows are appended as runs finish, then the file is rewritten sorted
        (by sample, then variant order). ``.parquet`` (pyarrow): rows stream to
        ``<out>.partial.csv`` and the parquet is written at the end. Beside it,
        ``<out>.campaign.json`` records the campaign's definition.
    resume : bool
        With an existing ``out``: skip the (sample, variant) runs already in it, after
        checking that its sidecar describes this campaign (ValueError naming what
        differs otherwise; a larger ``n`` extends the campaign). ``False``: start over.
    progress : bool, optional
        Progress bar (default: when stderr is a terminal or in a notebook).
    sampler : {'random', 'sobol'}
        ``sobol``: a scrambled Sobol sequence over the uncertain paths (scipy); its
        balance is best when ``n`` is a power of 2.
    window_start : float, optional
        Start of the metrics window [s]; default min(5, duration / 4) of the base.
    batch_size : int, optional
        Runs per executor task, flown in one :func:`quadrobust.simulate_batch` call
        (larger batches amortise a distributed executor's per-task cost; the numbers do
        not depend on it). Default: about 100 000 control steps per task (10 runs of
        10 s), at most 256 runs, and at least 4 tasks per worker. Rows reach ``out`` a
        task at a time.
    max_in_flight : int, optional
        Tasks submitted ahead of the finished ones (default 4 x cores), so the scenario
        copies waiting in the queue stay few whatever ``n`` is.

    Returns
    -------
    pandas.DataFrame
        Sorted by ``sample`` then variant. Columns: ``sample``, ``variant``, ``seed``
        (the run seed), one per uncertain path (its drawn value; for :class:`Scale` the
        factor), ``status`` (``'ok'``; a diverged run's reason, with NaN metrics; or
        ``'invalid: ...'`` when the drawn scenario cannot fly), the metric columns
        :data:`METRIC_COLUMNS` and ``wall_seconds``. ``attrs['interrupted']`` is True if
        Ctrl-C stopped the campaign (the finished rows are returned and are in ``out``;
        a :class:`~quadrobust.sweep.SweepInterrupted` warning is raised).

    Raises
    ------
    ValueError
        Before any run: bad spec, path, n, seed, sampler, variant, window, ``out``, or
        a resume of a different campaign.
    """
    import pandas as pd
    from .sweep import table_format

    n = _check_n(n)
    seed = check_seed(seed, "monte_carlo seed")
    if sampler not in SAMPLERS:
        raise ValueError(f"monte_carlo sampler ({sampler!r}) must be one of {', '.join(SAMPLERS)}")
    import numbers
    if batch_size is not None and (isinstance(batch_size, bool) or not isinstance(
            batch_size, numbers.Integral) or batch_size < 1):
        raise ValueError(f"monte_carlo batch_size ({batch_size!r}) must be an integer >= 1")
    if max_in_flight is not None and (isinstance(max_in_flight, bool) or not isinstance(
            max_in_flight, numbers.Integral) or max_in_flight < 1):
        raise ValueError(f"monte_carlo max_in_flight ({max_in_flight!r}) must be an integer >= 1")
    if not isinstance(uncertainty, Mapping):
        raise ValueError("monte_carlo uncertainty must be a mapping of dotted path -> distribution")
    specs = {path: parse_spec(path, spec) for path, spec in uncertainty.items()}
    base = copy.deepcopy(base)
    base.validate()
    if window_start is None:
        window_start = min(5.0, 0.25 * base.duration)
    functions = _variant_functions(variants)
    variant_bases, base_values = {}, {}
    for label, fn in functions.items():
        s = fn(copy.deepcopy(base))
        if not isinstance(s, _core.Scenario):
            raise ValueError(f"monte_carlo variants[{label!r}] returned {type(s).__name__}, "
                             "not a Scenario")
        s.validate()
        check_window(window_start, s)
        variant_bases[label] = s
        base_values[label] = {p: _check_target(s, p, spec) for p, spec in specs.items()}
    labels = list(variant_bases)
    columns = _columns(specs)
    definition = _definition(variant_bases, specs, seed, sampler, window_start)

    done = pd.DataFrame(columns=columns)
    target = journal = None
    if out is not None:
        target = Path(out)
        suffix = table_format(target)
        if suffix not in (".csv", ".parquet"):
            raise ValueError(f"monte_carlo out ({str(target)!r}) must end in .csv or .parquet")
        journal = _journal(target)
        done = _resume_rows(target, journal, definition, columns, n, labels) if resume else done
    run_seeds, values = draw_samples(specs, n, seed, sampler)

    finished = {(int(s), v) for s, v in zip(done["sample"], done["variant"])}
    todo = [(i, v) for i in range(n) for v in labels if (i, v) not in finished]
    pool, own, workers = _executor_and_workers(executor)
    if batch_size is None:
        steps_per_run = max(s.steps() for s in variant_bases.values())
        batch_size = auto_batch_size(steps_per_run, len(todo), workers)
    batches = [todo[k:k + batch_size] for k in range(0, len(todo), batch_size)]
    # What every task needs, once: the variant bases with their base values (log_series
    # off: the batch forces it anyway), the draws as plain numbers per run. A thread pool
    # shares the objects; any other executor pickles its tasks, so they go pickled once.
    shipped = {}
    for label, s in variant_bases.items():
        s = copy.deepcopy(s)
        s.log_series = False
        shipped[label] = (s, base_values[label])
    if not isinstance(pool, ThreadPoolExecutor):
        import pickle

        data = pickle.dumps(shipped, protocol=pickle.HIGHEST_PROTOCOL)
        shipped = (hashlib.sha256(data).hexdigest(), data)
    value_columns = [values[p] for p in specs]

    def draws(batch):
        return [((i, v), int(run_seeds[i]), tuple(float(c[i]) for c in value_columns))
                for i, v in batch]

    def label_row(i: int, label: str) -> dict:
        return {"sample": i, "variant": label, "seed": int(run_seeds[i]),
                **{p: float(values[p][i]) for p in specs}}

    order = {v: k for k, v in enumerate(labels)}

    def rank(r):
        return int(r["sample"]), order[r["variant"]]

    # With a file, only each run's CSV line is kept (formatted once, ~0.5 kB) and the table
    # is read back from the file at the end; without one, the row dicts.
    rows: list[dict] = []
    ranked: list[tuple] = []
    for r in done.to_dict("records"):
        ranked.append((rank(r), _lines([r], columns)[0]))
    handle = None
    if journal is not None:
        _sidecar(target).write_text(json.dumps({**definition, "n": n, "columns": columns},
                                               indent=1) + "\n")
        fresh = not journal.exists() or not done.shape[0] or not resume
        if fresh:
            handle = open(journal, "w", newline="")
            _write_rows(handle, [dict(zip(columns, columns))], columns)
        else:
            _truncate_partial_line(journal)
            handle = open(journal, "a", newline="")
        handle.flush()

    window = max_in_flight or 4 * workers
    interrupted = False
    pending: set = set()
    try:
        with progress_bar(len(todo), "monte carlo", progress) as bar:
            queue = iter(batches)
            while True:
                for batch in queue:
                    pending.add(pool.submit(_fly_draws, shipped, specs, window_start,
                                            draws(batch)))
                    if len(pending) >= window:
                        break
                if not pending:
                    break
                ready, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in ready:
                    new = [{**label_row(i, v), **_metrics_row(r)} for (i, v), r in f.result()]
                    if handle is not None:
                        text = _lines(new, columns)
                        ranked.extend(zip(map(rank, new), text))
                        handle.write("".join(text))
                        handle.flush()
                    else:
                        rows.extend(new)
                    bar.update(len(new))
    except KeyboardInterrupt:
        interrupted = True
    finally:
        for f in pending:
            f.cancel()
        if handle is not None:
            handle.close()
        if own:
            pool.shutdown(wait=not interrupted, cancel_futures=True)

    if journal is None:
        rows.sort(key=rank)
        table = pd.DataFrame(rows, columns=columns) if rows else pd.DataFrame(columns=columns)
        table["seed"] = table["seed"].astype(np.uint64)
        table["sample"] = table["sample"].astype(np.int64)
    else:
        ranked.sort()
        if not interrupted:
            # the finished campaign, sorted, in place of the completion-order journal: a
            # resumed campaign leaves the same file as an uninterrupted one
            tmp = journal.with_name(journal.name + ".tmp")
            with open(tmp, "w", newline="") as h:
                h.write(_lines([dict(zip(columns, columns))], columns)[0])
                h.writelines(line for _, line in ranked)
            os.replace(tmp, journal)
        del ranked
        table = read_table(journal)
        if interrupted:  # the journal is in completion order
            table = table.sort_values(["sample", "variant"], key=lambda c: c.map(order)
                                      if c.name == "variant" else c, kind="stable")
            table = table.reset_index(drop=True)
        elif journal != target:
            from .sweep import save_table
            save_table(table, target)
            journal.unlink()
    table.attrs["interrupted"] = interrupted
    table.attrs["runs_total"] = n * len(labels)
    table.attrs["variants"] = labels
    table.attrs["uncertainty"] = {p: s.to_dict() for p, s in specs.items()}
    if interrupted:
        where = f"; they are in {journal}, resume=True continues" if journal is not None else ""
        warnings.warn(f"monte_carlo interrupted: returning the {len(table)} of "
                      f"{n * len(labels)} runs that finished{where}", SweepInterrupted,
                      stacklevel=2)
    return table


def _truncate_partial_line(path: Path) -> None:
    """Cut a last line left incomplete by a killed writer, so appends start on a new line."""
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        with open(path, "r+b") as h:
            h.truncate(data.rfind(b"\n") + 1)


def _resume_rows(target: Path, journal: Path, definition: dict, columns, n: int, labels):
    """The rows already flown by this campaign in ``out`` (empty if there is no file)."""
    import pandas as pd

    source = journal if journal.exists() else (target if target.exists() else None)
    if source is None:
        return pd.DataFrame(columns=columns)
    sidecar = _sidecar(target)
    if not sidecar.exists():
        raise ValueError(f"monte_carlo out ({str(target)!r}) exists but has no campaign record "
                         f"{sidecar.name!r}: it was not written by monte_carlo; delete it, choose "
                         "another file or pass resume=False (--no-resume) to overwrite it")
    try:
        old = json.loads(sidecar.read_text())
    except ValueError as err:
        raise ValueError(f"monte_carlo out: campaign record {str(sidecar)!r} is not JSON ({err})") from None
    differs = _differences(old, definition)
    if old.get("columns") not in (None, list(columns)) and not differs:
        differs.append("table columns differ")
    if differs:
        raise ValueError(f"monte_carlo out ({str(target)!r}) holds a different campaign, not "
                         f"resumed: {'; '.join(differs)} (choose another file or pass "
                         "resume=False (--no-resume) to overwrite it)")
    table = read_table(source)
    if table.shape[0] == 0:
        return pd.DataFrame(columns=columns)
    if list(table.columns) != list(columns):
        raise ValueError(f"monte_carlo out ({str(source)!r}): columns {list(table.columns)} are "
                         f"not this campaign's {list(columns)}")
    table = table.drop_duplicates(subset=["sample", "variant"], keep="first")
    top = int(table["sample"].max())
    if top >= n:
        raise ValueError(f"monte_carlo out ({str(target)!r}) holds samples up to {top}; n ({n}) "
                         f"is smaller: pass n >= {top + 1} to resume it")
    return table[table["variant"].isin(labels)]


# --------------------------------------------------------------------------- statistics

def _z(ci: float) -> float:
    if not (isinstance(ci, float) or isinstance(ci, int)) or not 0 < ci < 1:
        raise ValueError(f"ci ({ci!r}) must be a probability in (0, 1), e.g. 0.95")
    return _STANDARD_NORMAL.inv_cdf(0.5 + ci / 2)


def wilson_interval(k: int, n: int, ci: float = 0.95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion k / n (NaN, NaN for n = 0).

    Chosen over the normal approximation for its coverage near 0 and 1 (a campaign
    with no divergence still gets an upper bound, about 3.8 / n at 95 %).
    """
    if n < 0 or not 0 <= k <= n:
        raise ValueError(f"wilson_interval: need 0 <= k ({k}) <= n ({n})")
    if n == 0:
        return math.nan, math.nan
    z = _z(ci)
    p = k / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def _stream(seed: int, *keys: str) -> np.random.Generator:
    key = tuple(zlib.crc32(k.encode()) for k in keys)
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=key)))


def bootstrap_mean_ci(x, ci: float = 0.95, n_boot: int = 2000,
                      rng: np.random.Generator | int = 0) -> tuple[float, float]:
    """Percentile bootstrap CI of the mean of ``x`` (NaN, NaN for fewer than 2 values).

    Resamples are drawn in chunks so memory stays under ~8 MB whatever ``len(x)``.
    """
    _z(ci)
    if isinstance(n_boot, bool) or not isinstance(n_boot, int) or n_boot < 10:
        raise ValueError(f"n_boot ({n_boot!r}) must be an integer >= 10")
    x = np.asarray(x, dtype=float)
    if x.size < 2:
        return math.nan, math.nan
    if not isinstance(rng, np.random.Generator):
        rng = np.random.Generator(np.random.PCG64(check_seed(rng, "bootstrap seed")))
    chunk = max(1, 1_000_000 // x.size)
    means = np.empty(n_boot)
    for start in range(0, n_boot, chunk):
        m = min(chunk, n_boot - start)
        means[start:start + m] = x[rng.integers(0, x.size, size=(m, x.size))].mean(axis=1)
    alpha = 1 - ci
    lo, hi = np.quantile(means, [alpha / 2, 1 - alpha / 2])
    return float(lo), float(hi)


def summarize(table, metrics: Sequence[str] | None = None, ci: float = 0.95,
              n_boot: int = 2000, seed: int = 0,
              quantiles: Sequence[float] = (0.05, 0.25, 0.75, 0.95)):
    """Per variant and metric: mean with a bootstrap CI, median, quantiles, divergence rate.

    Metrics are over the runs that completed (status ``'ok'``): conditional on not
    diverging. The divergence rate is (runs not ok) / (runs flown), excluding samples
    whose drawn scenario was invalid (counted in ``n_invalid``), with a Wilson score
    interval (:func:`wilson_interval`).

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`monte_carlo` (or :func:`read_table`).
    metrics : sequence of str, optional
        Default: every :data:`METRIC_COLUMNS` column in the table.
    ci : float
        Confidence level of both intervals.
    n_boot : int
        Bootstrap resamples (>= 10).
    seed : int
        Seed of the bootstrap; each (variant, metric) gets its own stream, so a result
        does not depend on which others are asked for.
    quantiles : sequence of float
        Levels in [0, 1], columns ``q05``, ``q25``... (``q`` + percent).

    Returns
    -------
    pandas.DataFrame
        One row per (variant, metric): ``variant``, ``metric``, ``n_runs``, ``n_ok``,
        ``mean``, ``mean_ci_low``, ``mean_ci_high``, ``std``, ``median``, the quantile
        columns, ``n_invalid``, ``n_diverged``, ``divergence_rate``,
        ``divergence_ci_low``, ``divergence_ci_high`` (the last five per variant).
    """
    import pandas as pd

    _z(ci)
    seed = check_seed(seed, "summarize seed")
    if metrics is None:
        metrics = [m for m in METRIC_COLUMNS if m in table.columns]
    metrics = list(metrics)
    for m in metrics:
        if m not in table.columns:
            raise ValueError(f"summarize metric ({m!r}) is not a column; columns: "
                             f"{', '.join(map(str, table.columns))}")
    qs = [float(q) for q in quantiles]
    if any(not 0 <= q <= 1 for q in qs):
        raise ValueError(f"summarize quantiles ({list(quantiles)!r}) must lie in [0, 1]")
    variants = list(dict.fromkeys(table["variant"])) if "variant" in table else ["base"]
    out = []
    for variant in variants:
        rows = table[table["variant"] == variant] if "variant" in table else table
        status = rows["status"].astype(str)
        invalid = status.str.startswith(INVALID_PREFIX)
        ok = status == OK_STATUS
        flown = int((~invalid).sum())
        diverged = int((~ok & ~invalid).sum())
        low, high = wilson_interval(diverged, flown, ci)
        for metric in metrics:
            x = rows.loc[ok, metric].to_numpy(dtype=float)
            x = x[np.isfinite(x)]
            lo, hi = bootstrap_mean_ci(x, ci, n_boot, _stream(seed, str(variant), metric))
            row = {"variant": variant, "metric": metric, "n_runs": len(rows), "n_ok": int(x.size),
                   "mean": float(x.mean()) if x.size else math.nan,
                   "mean_ci_low": lo, "mean_ci_high": hi,
                   "std": float(x.std(ddof=1)) if x.size > 1 else math.nan,
                   "median": float(np.median(x)) if x.size else math.nan}
            for q in qs:
                row[f"q{100 * q:g}".replace(".", "_")] = (float(np.quantile(x, q)) if x.size
                                                          else math.nan)
            row.update(n_invalid=int(invalid.sum()), n_diverged=diverged,
                       divergence_rate=diverged / flown if flown else math.nan,
                       divergence_ci_low=low, divergence_ci_high=high)
            out.append(row)
    return pd.DataFrame(out)


# --------------------------------------------------------------------------- figures

def _new_figure(fig, figsize):
    if fig is not None:
        return fig
    import matplotlib.pyplot as plt

    return plt.figure(figsize=figsize, layout="constrained")


def _variants(table) -> list:
    return list(dict.fromkeys(table["variant"]))


def plot_metric_distribution(table, metric: str = "rms_x", *, fig=None, ax=None,
                             kind: str = "ecdf", figsize=(6.4, 4.0)):
    """The distribution of ``metric`` per variant: an ECDF (default) or histograms.

    Runs that did not finish are left out; the legend gives each variant's count of
    completed runs and diverged share. Returns the figure (made by pyplot when neither
    ``fig`` nor ``ax`` is given).
    """
    if metric not in table.columns:
        raise ValueError(f"metric ({metric!r}) is not a column of the table")
    if kind not in ("ecdf", "hist"):
        raise ValueError(f"kind ({kind!r}) must be 'ecdf' or 'hist'")
    if ax is None:
        fig = _new_figure(fig, figsize)
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    ok_all = table["status"] == OK_STATUS
    finite = table.loc[ok_all, metric].to_numpy(dtype=float)
    finite = finite[np.isfinite(finite)]
    bins = np.histogram_bin_edges(finite, bins="auto") if finite.size else 10
    for variant in _variants(table):
        rows = table[table["variant"] == variant]
        ok = rows["status"] == OK_STATUS
        x = np.sort(rows.loc[ok, metric].to_numpy(dtype=float))
        x = x[np.isfinite(x)]
        label = f"{variant} (n={x.size}, {100 * (1 - ok.mean()):.0f} % diverged)"
        if kind == "ecdf":
            ax.step(x, np.arange(1, x.size + 1) / max(x.size, 1), where="post", label=label)
            ax.set_ylabel("fraction of completed runs <= value")
        else:
            ax.hist(x, bins=bins, histtype="step", label=label)
            ax.set_ylabel("runs")
    ax.set_xlabel(metric)
    ax.set_title(f"{metric} over {table['sample'].nunique()} samples")
    ax.legend(fontsize="small")
    ax.grid(True, alpha=0.3)
    return fig


def plot_metric_vs_parameters(table, metric: str = "rms_x", parameters: Sequence[str] | None = None,
                              *, fig=None, figsize=None):
    """``metric`` against each uncertain parameter, one panel per parameter, per variant.

    Diverged runs are marked with an ``x`` on the panel's top edge at their parameter
    value. ``parameters`` default: the table's uncertain columns (``attrs['uncertainty']``,
    else every column between ``seed`` and ``status``). Returns the figure.
    """
    import matplotlib.transforms as mtransforms

    if metric not in table.columns:
        raise ValueError(f"metric ({metric!r}) is not a column of the table")
    if parameters is None:
        parameters = list(table.attrs.get("uncertainty", {})) or list(
            table.columns[list(table.columns).index("seed") + 1: list(table.columns).index("status")])
    parameters = list(parameters)
    if not parameters:
        raise ValueError("the table has no uncertain parameter columns to plot against")
    for p in parameters:
        if p not in table.columns:
            raise ValueError(f"parameter ({p!r}) is not a column of the table")
    ncols = min(3, len(parameters))
    nrows = -(-len(parameters) // ncols)
    fig = _new_figure(fig, figsize or (4.0 * ncols, 3.2 * nrows))
    axes = fig.subplots(nrows, ncols, squeeze=False, sharey=True)
    colours = {}
    for k, p in enumerate(parameters):
        ax = axes[k // ncols][k % ncols]
        top = mtransforms.blended_transform_factory(ax.transData, ax.transAxes)
        for j, variant in enumerate(_variants(table)):
            rows = table[table["variant"] == variant]
            ok = rows["status"] == OK_STATUS
            pts = ax.scatter(rows.loc[ok, p], rows.loc[ok, metric], s=8, alpha=0.6,
                             label=variant if k == 0 else None, color=colours.get(variant))
            colours[variant] = pts.get_facecolor()[0]
            bad = rows.loc[~ok, p].to_numpy(dtype=float)
            if bad.size:
                ax.scatter(bad, np.full(bad.size, 0.98), marker="x", transform=top,
                           color=colours[variant], s=20,
                           label=f"{variant} diverged" if k == 0 else None)
        scaled = isinstance(table.attrs.get("uncertainty", {}).get(p), dict) and \
            table.attrs["uncertainty"][p].get("kind") == "scale"
        ax.set_xlabel(f"{p} (x base)" if scaled else p)
        if k % ncols == 0:
            ax.set_ylabel(metric)
        ax.grid(True, alpha=0.3)
    for k in range(len(parameters), nrows * ncols):
        axes[k // ncols][k % ncols].set_visible(False)
    engine = fig.get_layout_engine()
    constrained = engine is not None and type(engine).__name__ == "ConstrainedLayoutEngine"
    fig.legend(loc="outside lower center" if constrained else "lower center",
               ncols=min(4, 2 * len(colours)), fontsize="small")
    return fig
