"""``quadrobust reproduce``: every thesis experiment the library has, in one report.

Runs Tables 8.2-8.7 (the chapter 6 stack on the section 8.1 helix, the DOB variants
on the section 8.2 hover and helix) over several seeds, draws every figure group of the
thesis's chapter 8 under its figure numbers with the thesis's variants (THESIS_FIGURES
maps each number to the group and figure of ours that draw it; our own variants are in
separate groups, FIGURE_GROUPS), the hover areas beside the thesis's and the Q-filter
design plots, and writes ``report.md`` beside them: the tables (our columns marked
"ours", the thesis's "thesis"), a section that says where ours differ from the thesis
and why, written from this run's numbers, a caption per figure, the scenario of every
run, the software versions, the machine and the wall time. Nothing is tuned here:
the scenarios are the presets (``quadrobust.experiments.preset``), the same for every
variant.
"""

from __future__ import annotations

import json
import math
import os
import platform
import sys
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

from . import _core, experiments, report_prose, results
from .progress import progress_bar

#: Tables in report order, with the experiment each belongs to.
TABLES = {
    "8.2": "section 8.1 helix, chapter 6 stack: optimised (SLSQP) vs analytical reference angles",
    "8.3": "section 8.1 helix, chapter 6 stack: with vs without acceleration feedback",
    "8.4": "section 8.2.1 hover: number of band-pass filters (2 sigma = 30 rad/s)",
    "8.5": "section 8.2.1 hover: band-pass bandwidth (N = 5)",
    "8.6": "section 8.2.2 helix: number of band-pass filters (2 sigma = 30 rad/s)",
    "8.7": "section 8.2.2 helix: band-pass bandwidth (N = 5)",
}

class FigureGroup(NamedTuple):
    """One group of figures: the runs (seed 1 of each) of one preset drawn together.

    ``variants``: (label, source) pairs, source ``("table", table, columns)`` (the run
    of that thesis table's column, the first of ``columns`` the table has: the figure
    flies what the table flies) or ``("dob", configure keywords)`` (a variant no table
    has); an injection group (``figures`` = figures.INJECTED_FIGURE_NAMES) has none:
    it draws the preset's injected disturbance. ``ours``: our own variants, not the
    thesis's.
    """

    title: str
    preset: str
    variants: tuple
    figures: tuple
    ours: bool = False


class ThesisFigure(NamedTuple):
    """A figure of the thesis's chapter 8: the group and figure of ours that draw it,
    what it shows, and the thesis's variants (our labels, the thesis's order)."""

    group: str
    figure: str
    quantity: str
    variants: tuple


_INJECTED = ("injected_position", "injected_attitude")
_DOB_FIGURES = ("position", "position_error", "attitude")
_HOVER_DOB_FIGURES = _DOB_FIGURES + ("hover_scatter",)
_ALL_HOVER = ("position", "position_error", "trajectory_3d", "attitude", "disturbance",
              "controls", "hover_scatter")
_ALL_TRACKING = ("position", "position_error", "error_distribution", "trajectory_3d",
                 "attitude", "disturbance", "controls")

# The thesis's variants under our labels. Tables 8.4/8.6 fix 2 sigma = 30 rad/s and
# 8.5/8.7 fix N = 5 (experiments._OUR_COLUMNS), as the labels say.
_N5, _N3 = "5 BPFs (N=5, 2sigma=30)", "3 BPFs (N=3, 2sigma=30)"
_S30, _S20 = "2sigma=30 rad/s (N=5)", "2sigma=20 rad/s (N=5)"
_CLASSICAL = "classical DOB"
_YAW_FREE = "SLSQP yaw free (thesis's proposed)"
_YAW_PINNED = "SLSQP yaw pinned (ours, yaw weight 50)"
_ANALYTICAL = "analytical psi*=3.5deg"


def _bank_groups(preset: str, section: str, bank_figures: tuple, ours_figures: tuple,
                 number_table: str, bandwidth_table: str) -> dict:
    return {
        f"{preset}_disturbance": FigureGroup(
            f"section {section}: the injected disturbance (eq 8.1/8.2 periodic terms plus "
            "the wind), apart from the lumped one the observers see", preset, (), _INJECTED),
        f"{preset}_bandpass_number": FigureGroup(
            f"section {section}.1: number of band-pass filters, the proposed DOB with 5 "
            f"and 3 BPFs (2 sigma = 30 rad/s) against the classical DOB "
            f"(Table {number_table})", preset,
            ((_N5, ("table", number_table, ("N=5",))), (_N3, ("table", number_table, ("N=3",))),
             (_CLASSICAL, ("table", number_table, ("classical DOB",)))), bank_figures),
        f"{preset}_bandwidth": FigureGroup(
            f"section {section}.2: band-pass bandwidth, the proposed DOB with 2 sigma = 30 "
            f"and 20 rad/s (N = 5) against the classical DOB (Table {bandwidth_table})",
            preset,
            ((_S30, ("table", bandwidth_table, ("2sigma=30",))),
             (_S20, ("table", bandwidth_table, ("2sigma=20",))),
             (_CLASSICAL, ("table", bandwidth_table, ("classical DOB",)))), bank_figures),
        f"{preset}_ours": FigureGroup(
            f"section {section}, our variants (not in the thesis): the notch bank (exact "
            "zeros of 1 - Q at the harmonics, N = 5, 2 sigma = 20 rad/s), the binomial Q "
            "and the oracle (the true lumped disturbance fed forward), beside the "
            "classical DOB and the thesis's bank (N = 5, 2 sigma = 30 rad/s)", preset,
            ((_CLASSICAL, ("table", number_table, ("classical DOB",))),
             ("thesis N=5 2sigma=30", ("table", number_table, ("N=5",))),
             ("notch N=5 2sigma=20", ("dob", {"dob": "notch", "n_bandpass": 5,
                                             "bandwidth": 20.0})),
             ("binomial k=2", ("table", number_table, ("binomial k=2",))),
             ("oracle", ("table", number_table, ("oracle",)))), ours_figures, True),
    }


#: The figure groups in report order: group -> FigureGroup (seed 1 of each run).
FIGURE_GROUPS = {
    "helix_af_disturbance": FigureGroup(
        "section 8.1 helix, chapter 6 stack: the injected disturbance (the Dryden wind; "
        "no periodic terms), apart from the lumped one", "helix_af", (), _INJECTED),
    "helix_af_allocation": FigureGroup(
        "section 8.1 helix, chapter 6 stack: optimised reference angles (the thesis's "
        "'proposed': SLSQP on eq 5.1-5.7 with yaw free, as written) against the "
        "analytical ones with psi* = 3.5 deg, and our SLSQP with yaw pinned (Table 8.2)",
        "helix_af",
        ((_YAW_FREE, ("table", "8.2", ("SLSQP yaw free",))),
         (_ANALYTICAL, ("table", "8.2", ("analytical psi*=3.5deg",))),
         # before the yaw-free column existed Table 8.2's "SLSQP" was the pinned one
         (_YAW_PINNED, ("table", "8.2", ("SLSQP yaw pinned", "SLSQP")))),
        ("position", "position_error", "trajectory_3d", "attitude", "disturbance",
         "controls")),
    "helix_af_acceleration_feedback": FigureGroup(
        "section 8.1 helix, chapter 6 stack: with against without acceleration feedback "
        "(Table 8.3)", "helix_af",
        (("with AF", ("table", "8.3", ("with AF",))),
         ("without AF", ("table", "8.3", ("without AF",)))), _DOB_FIGURES),
    **_bank_groups("hover", "8.2.1", _HOVER_DOB_FIGURES, _ALL_HOVER, "8.4", "8.5"),
    **_bank_groups("helix", "8.2.2", _DOB_FIGURES, _ALL_TRACKING, "8.6", "8.7"),
}


def _numbered(first: int, group: str, shown) -> dict:
    """Thesis figures 8.<first>, 8.<first + 1>, ... of one group: (figure, quantity) each."""
    variants = tuple(label for label, _ in FIGURE_GROUPS[group].variants)
    return {f"8.{first + i}": ThesisFigure(group, figure, quantity, variants)
            for i, (figure, quantity) in enumerate(shown)}


_POSITIONS = [("position", "X position"), ("position", "Y position"),
              ("position", "Z position"), ("position_error", "position errors")]
_ANGLES = [("attitude", "roll angle"), ("attitude", "pitch angle"), ("attitude", "yaw angle")]
_INJECTION = [("injected_position", "disturbances acting on the positional dynamics"),
              ("injected_attitude", "disturbances acting on the attitude dynamics")]

#: Every figure of the thesis's chapter 8 (its list of figures): number -> ThesisFigure.
THESIS_FIGURES = {
    **_numbered(1, "helix_af_disturbance", _INJECTION),
    **_numbered(3, "helix_af_allocation",
                _POSITIONS + [("trajectory_3d", "3-D trajectory")] + _ANGLES
                + [("disturbance", "X axis disturbance estimation"),
                   ("disturbance", "Y axis disturbance estimation"),
                   ("disturbance", "Z axis disturbance estimation"),
                   ("controls", "control efforts")]),
    **_numbered(15, "helix_af_acceleration_feedback", _POSITIONS + _ANGLES),
    **_numbered(22, "hover_disturbance", _INJECTION),
    **_numbered(24, "hover_bandpass_number", _POSITIONS + _ANGLES),
    **_numbered(31, "hover_bandwidth", _POSITIONS + _ANGLES),
    **_numbered(38, "helix_disturbance", _INJECTION),
    **_numbered(40, "helix_bandpass_number", _POSITIONS + _ANGLES),
    **_numbered(47, "helix_bandwidth", _POSITIONS + _ANGLES),
}

#: The X-Y hover areas the thesis quotes (sections 8.2.1.1-8.2.1.2, in the text beside
#: Figs 8.24-8.26 and 8.31-8.33, without a definition): group -> label -> m^2. 8.2.1.1
#: credits "the proposed method" (its 5 BPFs) with about 0.055 m^2, 8.2.1.2 the larger
#: bandwidth (2 sigma = 30 rad/s) with about 0.045 m^2 - though both are N = 5,
#: 2 sigma = 30, the same design, in our reading of Tables 8.4/8.5 - and both the
#: classical DOB with about 0.12 m^2.
THESIS_HOVER_AREAS = {
    "hover_bandpass_number": {_N5: 0.055, _CLASSICAL: 0.12},
    "hover_bandwidth": {_S30: 0.045, _CLASSICAL: 0.12},
}
#: The thesis's section quoting each group's areas, and the figures they are read from.
_AREA_SOURCE = {"hover_bandpass_number": ("8.2.1.1", "Figs 8.24-8.26"),
                "hover_bandwidth": ("8.2.1.2", "Figs 8.31-8.33")}

#: One-line captions of the figures (what is drawn; the group line says which runs).
CAPTIONS = {
    "position": "X, Y, Z of each variant against the reference (black, dashed); shaded: "
                "before the metrics window.",
    "position_error": "Tracking error reference - truth per axis; the legend gives each run's "
                      "RMS per axis over the metrics window.",
    "error_distribution": "Distribution of the tracking error over the metrics window: "
                          "histograms per axis and the fraction of samples with |e| below a "
                          "value (95th percentile marked).",
    "trajectory_3d": "3-D path of each variant and the reference.",
    "attitude": "Roll, pitch, yaw against each run's own filtered attitude reference "
                "(dashed); shaded: before the metrics window.",
    "disturbance": "The DOB estimate fed forward per channel against the true lumped "
                   "disturbance (grey band: its min/max envelope; dashed in the zooms): the "
                   "whole run as translucent min/max envelopes beside a zoom of raw samples.",
    "controls": "Realised control efforts U1..U4: the whole run as translucent min/max "
                "envelopes beside a 1 s zoom of raw samples.",
    "hover_scatter": "X-Y track over the metrics window with each variant's convex hull "
                     "(solid) and 95 % covariance ellipse (dashed, area pi 5.991 "
                     "sqrt(det Cov(X, Y))); the legend gives both areas and the thesis's "
                     "where it quotes one.",
    "injected_position": "The disturbance injected on the position channels, the same for "
                         "every variant: the periodic term (eq 8.1 where the preset has it) "
                         "and the wind's drag (mean wind plus the Dryden gusts of seed 1, on "
                         "the vehicle at rest); whole run beside a 1 s zoom of raw samples. "
                         "The lumped disturbance the observers see (which adds the drag of "
                         "the vehicle's own motion and the mass error) is in the "
                         "'disturbance' figures.",
    "injected_attitude": "The disturbance injected on the attitude channels: the periodic "
                         "term (eq 8.2, 15 Hz and its multiples up to 75 Hz, where the "
                         "preset has it) and the wind's torque about the centre of pressure "
                         "(vehicle at rest, level); whole run beside a zoom of raw samples, "
                         "0.2 s (three periods of 15 Hz) where eq 8.2 acts, else 1 s.",
}


def _settings(quick: bool, seeds, duration):
    if seeds is None:
        seeds = experiments.QUICK_SEEDS if quick else experiments.DEFAULT_SEEDS
    if duration is None:
        duration = 10.0 if quick else None  # None: the presets' 20 s
    return list(seeds), duration


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if hasattr(value, "to_dict"):
        return _jsonable(value.to_dict())
    if hasattr(value, "name") and type(value).__module__.startswith("quadrobust"):
        return value.name  # pybind11 enums
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return repr(value)  # e.g. PeriodicDisturbance: its repr names the series


def scenario_record(scenario) -> dict:
    """A scenario as a JSON-ready dict: ``Scenario.to_dict()``, which loads back to an
    equal scenario with ``Scenario.from_dict`` where the package has it
    (:mod:`quadrobust.scenario_io`); otherwise the dict made JSON-ready (the periodic
    disturbance then as its repr)."""
    if hasattr(type(scenario), "from_dict"):
        return scenario.to_dict()
    return _jsonable(scenario.to_dict())


def _loads_with() -> str:
    return ("Scenario.from_dict(record)" if hasattr(_core.Scenario, "from_dict")
            else "not loadable: this build has no Scenario.from_dict")


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _versions() -> dict:
    """Software versions: ``quadrobust.provenance.software_versions()`` when it exists
    (git commit, compiler, Eigen/NLopt/pybind11), plus Python's packages and the machine."""
    import pandas

    out = {}
    try:
        from . import provenance
        out.update(provenance.software_versions())
    except (ImportError, AttributeError):
        pass
    # without the provenance module (an older build): the Python side only
    out.setdefault("quadrobust", _version())
    out.setdefault("python", sys.version.split()[0])
    out.setdefault("numpy", np.__version__)
    out.setdefault("pandas", pandas.__version__)
    try:
        import matplotlib
        out.setdefault("matplotlib", matplotlib.__version__)
    except ImportError:  # pragma: no cover - matplotlib is a dependency
        pass
    return out


def _machine() -> dict:
    return {"platform": platform.platform(), "machine": platform.machine(),
            "cpu": _cpu_model(), "cores": os.cpu_count()}


def _version() -> str:
    from . import __version__
    return __version__


def _compact(frame):
    """'mean ± std' per variant ("ours <variant>") beside the thesis columns
    ("thesis <column>"), for the markdown report."""
    import pandas as pd

    out = {}
    for column in frame.columns:
        if column.endswith(" mean"):
            label = column[: -len(" mean")]
            out[f"ours {label}"] = [f"{m:.4g} ± {s:.2g}" if not math.isnan(m) else "diverged"
                                    for m, s in zip(frame[column], frame[f"{label} std"])]
        elif column.startswith("thesis "):
            out[column] = [f"{v:g}" for v in frame[column]]
    return pd.DataFrame(out, index=frame.index)


def _markdown_strings(frame, index_name: str = "criterion") -> str:
    columns = [str(c) for c in frame.columns]
    lines = [f"| {index_name} | " + " | ".join(columns) + " |", "|---|" + "---:|" * len(columns)]
    for index, row in frame.iterrows():
        lines.append(f"| {index} | " + " | ".join(str(v) for v in row) + " |")
    return "\n".join(lines)


#: The seed of every figure run.
FIGURE_SEED = 1


def _figure_plan(duration):
    """The scenarios of the figure runs (seed FIGURE_SEED), per group and label, and the
    variants left out because the table they come from has no such column in this build:
    ({group: {label: scenario}}, {group: [label, ...]}). An injection group's one
    scenario is the preset itself (the injected disturbance does not depend on the
    variant)."""
    columns = {}  # table -> {column: scenario}, built once per table

    def table_column(table, names):
        if table not in columns:
            columns[table] = {label: s for label, _, s in experiments.table_scenarios(
                table, seeds=[FIGURE_SEED], duration=duration)}
        return next((columns[table][n] for n in names if n in columns[table]), None)

    groups, missing = {}, {}
    for group, spec in FIGURE_GROUPS.items():
        base = experiments.with_seed(experiments.preset(spec.preset), FIGURE_SEED)
        if duration is not None:
            base.duration = duration
        if not spec.variants:
            groups[group] = {f"{spec.preset} preset": base}
            continue
        chosen = {}
        for label, source in spec.variants:
            if source[0] == "table":
                scenario = table_column(source[1], source[2])
            else:
                scenario = experiments.configure(base, **source[1])
            if scenario is None:
                missing.setdefault(group, []).append(label)
            else:
                chosen[label] = scenario
        groups[group] = chosen
    return groups, missing


def _figure_scenarios(duration):
    """The scenarios of the figure runs (seed FIGURE_SEED), per group and label."""
    return _figure_plan(duration)[0]


def thesis_figure_numbers(group: str, figure: str | None = None) -> list[str]:
    """The thesis's chapter 8 figure numbers ("8.24", ...) a group of ours (or one of its
    figures) draws, in order (THESIS_FIGURES)."""
    return [n for n, f in THESIS_FIGURES.items()
            if f.group == group and (figure is None or f.figure == figure)]


def _figure_range(numbers) -> str:
    """'Fig 8.27', 'Figs 8.24-8.26' (consecutive) or 'Figs 8.11, 8.14'."""
    if not numbers:
        return ""
    if len(numbers) == 1:
        return f"Fig {numbers[0]}"
    minor = [int(n.split(".")[1]) for n in numbers]
    if minor == list(range(minor[0], minor[0] + len(minor))):
        return f"Figs {numbers[0]}-{numbers[-1]}"
    return "Figs " + ", ".join(numbers)


def _q_designs() -> dict:
    """The position-DOB Q filters the tables compare (hover preset's settings)."""
    base = experiments.preset("hover")
    out = {}
    for label, kw in (("classical", {"dob": "classical"}),
                      ("thesis_N5_2s30", {"dob": "thesis", "n_bandpass": 5, "bandwidth": 30.0}),
                      ("thesis_N5_2s10", {"dob": "thesis", "n_bandpass": 5, "bandwidth": 10.0}),
                      ("notch_N5_2s20", {"dob": "notch", "n_bandpass": 5, "bandwidth": 20.0}),
                      ("binomial_k2", {"dob": "binomial", "order": 2})):
        out[label] = experiments.configure(base, **kw).position_dob.q
    return out


_Q_CAPTIONS = {
    "classical": "classical DOB Q = g/(s+g), g = 10 rad/s",
    "thesis_N5_2s30": "the thesis's bank of eq 4.5/4.6, N = 5, 2 sigma = 30 rad/s "
                      "(Tables 8.4, 8.6)",
    "thesis_N5_2s10": "the same bank with narrow bands, 2 sigma = 10 rad/s",
    "notch_N5_2s20": "our notch variant (exact zeros of 1 - Q at the harmonics), N = 5, "
                     "2 sigma = 20 rad/s",
    "binomial_k2": "binomial 1 - Q = (s/(s+g))^2",
}


def group_figures(name: str, duration=None) -> dict:
    """The figures of one group (FIGURE_GROUPS), drawn and not saved: figure name ->
    matplotlib Figure (not registered with pyplot). Simulates the group's runs (seed
    FIGURE_SEED; ``duration`` [s] instead of the preset's); an injection group draws its
    preset's injected disturbance and needs no run. What ``reproduce`` saves."""
    from matplotlib.figure import Figure

    from . import figures
    from .results import run

    spec = FIGURE_GROUPS[name]
    scenarios = _figure_scenarios(duration)[name]
    out = {}
    if not spec.variants:
        data = figures.injected_disturbance(next(iter(scenarios.values())))
        for figure in spec.figures:
            fig = Figure(figsize=figures._FIGSIZE[figure])
            figures.plot_injected_disturbance(data, figure.split("_", 1)[1], fig=fig)
            out[figure] = fig
        return out
    runs = {label: run(s) for label, s in scenarios.items()}
    applicable = figures.figure_names(runs)
    for figure in spec.figures:
        if figure not in applicable:
            continue
        options = ({"thesis_areas": THESIS_HOVER_AREAS[name]}
                   if figure == "hover_scatter" and name in THESIS_HOVER_AREAS else {})
        fig = Figure(figsize=figures._FIGSIZE[figure])
        figures._PLOTS[figure](runs, fig=fig, **options)
        out[figure] = fig
    return out


def _figure_job(kind: str, name: str, duration, out: str):
    """One unit of figure work, self-contained so that a worker process can do it: a
    figure group (:func:`group_figures`, saved) or one Q design plot. Returns (kind,
    name, paths written, wall seconds, CPU seconds, process id)."""
    from matplotlib.figure import Figure

    from . import design, figures

    t0, cpu0 = time.perf_counter(), time.process_time()
    out = Path(out)
    if kind == "group":
        directory = out / "figures" / name
        directory.mkdir(parents=True, exist_ok=True)
        paths = [figures.save_figure(fig, directory / f"{figure}.png", figure)
                 for figure, fig in group_figures(name, duration).items()]
    else:
        hover = experiments.preset("hover")
        harmonics = [hover.position_dob.q.fundamental * k for k in range(1, 6)]
        # a figure pyplot does not know (nothing to close, nothing shown), with fixed
        # margins and room for the legends at the right (one drawing pass)
        fig = Figure(figsize=design.FIGSIZE)
        design.q_design_figure(_core.QFilter(_q_designs()[name], hover.dt),
                               harmonics=harmonics, fig=fig)
        figures._fixed_layout(fig, left=1.0, right=3.5, top=0.6, hgap=0.3)
        paths = [out / "q_design" / f"{name}.png"]
        fig.savefig(paths[0], dpi=100)
    return (kind, name, [str(p) for p in paths], time.perf_counter() - t0,
            time.process_time() - cpu0, os.getpid())


# Rough drawing cost of one figure per run drawn, relative to a position plot (measured:
# the dense channels and their zooms draw most), and of a Q design plot.
_DRAW_COST = {"disturbance": 4.0, "controls": 2.5, "injected_position": 1.5,
              "injected_attitude": 1.5}
_Q_COST = 3.0


def _job_cost(job) -> float:
    """Expected work of a figure job, to start the longest first (so that the last to
    finish are short and no core idles at the end)."""
    kind, name = job
    if kind != "group":
        return _Q_COST
    spec = FIGURE_GROUPS[name]
    runs = max(len(spec.variants), 1)
    return sum(_DRAW_COST.get(f, 1.0) * (1.0 + 0.25 * (runs - 1)) for f in spec.figures)


#: What a figure worker imports (preloaded by the forkserver).
_WORKER_MODULES = ("quadrobust.reproduce", "quadrobust.figures", "quadrobust.design",
                   "quadrobust.results", "matplotlib.figure", "matplotlib.backends.backend_agg")


def _draw_figures(jobs, duration, out: Path, workers):
    """Run the figure jobs, yielding each result as it finishes: in worker processes (one
    per core, at most ``workers``) when there is more than one core, since drawing is
    pure Python (the GIL allows no threads); in this process otherwise, or if worker
    processes cannot be started here."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    processes = min(len(jobs), os.cpu_count() or 1, workers or len(jobs))
    if processes > 1:
        # forkserver (or spawn): fresh workers, not forks of a process that has threads
        method = ("forkserver" if "forkserver" in multiprocessing.get_all_start_methods()
                  else "spawn")
        done = []
        try:
            context = multiprocessing.get_context(method)
            if method == "forkserver":
                # the server imports the drawing modules once and forks every worker
                # from there (about 1 s of imports saved per further worker); ignored
                # if this process's server is already running
                context.set_forkserver_preload(list(_WORKER_MODULES))
            with ProcessPoolExecutor(processes, mp_context=context) as pool:
                futures = [pool.submit(_figure_job, kind, name, duration, str(out))
                           for kind, name in jobs]
                for future in as_completed(futures):
                    result = future.result()
                    done.append(result[:2])
                    yield result
            return
        except (OSError, BrokenProcessPool):
            # e.g. a sandbox without semaphores: draw what is left here
            jobs = [job for job in jobs if job not in done]

    for kind, name in jobs:
        yield _figure_job(kind, name, duration, str(out))


def hover_areas(seeds, duration=None, workers=None):
    """The X-Y hover areas of every hover variant the figures draw, over ``seeds``:
    a pandas DataFrame, one row per distinct scenario (labels that fly the same scenario
    share a row: the thesis's 5 BPFs and 2 sigma = 30 are one design), with the mean and
    standard deviation of the convex-hull area and of the 95 % covariance-ellipse area
    pi * 5.991 * sqrt(det Cov(X, Y)) [m^2] over the metrics window, and the areas the
    thesis quotes for that row (THESIS_HOVER_AREAS; NaN where it quotes none)."""
    import pandas as pd

    seeds = list(seeds)
    groups = _figure_scenarios(duration)
    distinct = []  # [scenario, [labels], {thesis section: area}]
    for group, spec in FIGURE_GROUPS.items():
        if spec.preset != "hover" or not spec.variants:
            continue
        for label, scenario in groups[group].items():
            row = next((d for d in distinct if d[0] == scenario), None)
            if row is None:
                row = [scenario, [], {}]
                distinct.append(row)
            if label not in row[1]:
                row[1].append(label)
            if label in THESIS_HOVER_AREAS.get(group, {}):
                row[2][_AREA_SOURCE[group][0]] = THESIS_HOVER_AREAS[group][label]
    results = experiments.run_many([experiments.with_seed(s, seed) for s, _, _ in distinct
                                    for seed in seeds], workers)
    rows = []
    for i, (_, labels, thesis) in enumerate(distinct):
        block = results[i * len(seeds):(i + 1) * len(seeds)]
        hull = np.array([r["xy_hull_area"] for r in block])
        ellipse = np.array([r["xy_ellipse_area"] for r in block])
        rows.append({"variant": " = ".join(labels), "hull mean": float(np.mean(hull)),
                     "hull std": float(np.std(hull)), "ellipse mean": float(np.mean(ellipse)),
                     "ellipse std": float(np.std(ellipse)),
                     "thesis 8.2.1.1": thesis.get("8.2.1.1", math.nan),
                     "thesis 8.2.1.2": thesis.get("8.2.1.2", math.nan)})
    return pd.DataFrame(rows).set_index("variant")


#: The shortest run the motor-fault study can use: the fault is at 8 s, and its response
#: is measured against the 5-8 s level and over what follows.
FAULT_STUDY_MIN_DURATION = 12.0


def beyond_the_thesis(out: Path, seeds, duration=None, workers=None) -> dict:
    """Our studies past the thesis, for the report: the motor-fault table
    (:func:`experiments.fault_table` on ``Scenario.hover_motor_fault()``, at least
    :data:`FAULT_STUDY_MIN_DURATION` s) and the frequency-tracking table
    (:func:`experiments.tracking_table`), written to ``out/tables`` with two figures in
    ``out/figures/beyond`` (rotor thrust through the fault; the ramp's fundamental and its
    estimate). Returns {'fault': DataFrame, 'tracking': DataFrame, 'figures': {name: path}}."""
    from matplotlib.figure import Figure  # not pyplot: nothing is left open

    from . import figures

    fault_duration = max(duration if duration is not None else 20.0, FAULT_STUDY_MIN_DURATION)
    fault = experiments.fault_table(seeds=seeds, duration=fault_duration, workers=workers)
    fault.to_csv(out / "tables" / "motor_fault.csv", index=False)
    tracking = experiments.tracking_table(seeds=seeds, duration=duration, workers=workers)
    tracking.to_csv(out / "tables" / "frequency_tracking.csv", index=False)
    where = out / "figures" / "beyond"
    where.mkdir(parents=True, exist_ok=True)
    paths = {}
    seed = seeds[0]
    fault_base = experiments.preset("hover_motor_fault")
    fault_base.duration = fault_duration
    runs = {v: results.run(experiments.with_seed(experiments.configure(fault_base, v), seed))
            for v in ("none", "classical", "oracle")}
    fig = Figure(figsize=(8.0, 8.5))
    figures.plot_rotor_thrust(runs, window=(6.0, min(12.0, fault_duration)), fig=fig, average=0.1)
    paths["motor_fault_rotor_thrust"] = figures.save_figure(fig, where / "motor_fault_rotor_thrust.png")
    fig = Figure(figsize=(8.0, 7.5))
    figures.plot_position_error(runs, fig=fig)
    paths["motor_fault_position_error"] = figures.save_figure(fig, where / "motor_fault_position_error.png",
                                                              "position_error")
    base, w0 = experiments.tracking_cases()["ramp"]
    ramp = experiments.tracked(base, "notch", w0, "signal")
    if duration is not None:
        ramp.duration = duration
    fig = Figure(figsize=(8.0, 4.5))
    figures.plot_fundamental({"notch tracking": results.run(experiments.with_seed(ramp, seed))}, fig=fig)
    paths["ramp_fundamental"] = figures.save_figure(fig, where / "ramp_fundamental.png")
    return {"fault": fault, "tracking": tracking, "figures": paths, "fault_duration": fault_duration}


def _beyond_lines(beyond, out: Path, number: int) -> tuple[list[str], int]:
    """The report's section on our studies past the thesis (README "Bring your own events"
    and "Frequency tracking" explain them)."""
    fault, tracking = beyond["fault"], beyond["tracking"]
    lines = ["## Beyond the thesis (ours)", "",
             "### A motor fault", "",
             f"`Scenario.hover_motor_fault()`: rotor 0 loses 30 % of its thrust and drag torque "
             f"at t = 8 s; {beyond['fault_duration']:g} s runs. |e| is the position error's norm; "
             "recovery is the time until the RMS of |e| over the trailing 0.5 s is back within "
             "1.2x the run's own RMS over 5-8 s (over the runs that got back). Numbers: "
             "`tables/motor_fault.csv`.", "",
             _markdown_strings(fault.set_index("variant")[["runs", "diverged", "not_recovered",
                                                           "before_rms_m", "peak_m", "rms_m",
                                                           "recovery_s"]].round(4).astype(object), "variant"), ""]
    captions = {"motor_fault_rotor_thrust": "each rotor's true thrust (efficiency x b omega^2), "
                "its trailing 0.1 s mean (the rotors chatter between their limits), around "
                "the fault (dashed line) for no DOB, the classical DOB and the oracle",
                "motor_fault_position_error": "the position error through the fault, the same "
                "three runs; the legend gives each run's RMS over the metrics window",
                "ramp_fundamental": "the ramp case: the true fundamental (12 -> 20 rad/s) and the "
                "signal tracker's estimate on the notch DOB (dotted where not trusted)"}
    for name in ("motor_fault_rotor_thrust", "motor_fault_position_error"):
        number += 1
        rel = Path(beyond["figures"][name]).relative_to(out).as_posix()
        lines += [f"![{name}]({rel})", "", f"*Figure {number} (ours, {name}): {captions[name]}.*", ""]
    lines += ["### Unknown and drifting disturbance frequencies", "",
              "Eq 8.1 on the position channels only; fixed and tracking Q designs against the "
              "classical DOB and the oracle (`experiments.tracking_table`; RMS and max e_X in "
              "m). Numbers: `tables/frequency_tracking.csv`.", "",
              _markdown_strings(tracking.set_index("case").round(5).astype(object), "case"), ""]
    number += 1
    rel = Path(beyond["figures"]["ramp_fundamental"]).relative_to(out).as_posix()
    lines += [f"![ramp_fundamental]({rel})", "",
              f"*Figure {number} (ours, ramp_fundamental): {captions['ramp_fundamental']}.*", ""]
    return lines, number


def _write_json(path: Path, data) -> None:
    path.write_text(json.dumps(data, indent=1, allow_nan=True))


def reproduce(out: str | Path, quick: bool = False, seeds=None, duration: float | None = None,
              workers: int | None = None, progress: bool | None = None) -> Path:
    """Run every thesis experiment and write ``out/report.md`` with tables and figures.

    Parameters
    ----------
    out : path
        Output directory (created). Gets ``report.md``, ``tables/*.csv``,
        ``figures/<experiment>/*.png``, ``q_design/*.png``, ``scenarios/*.json`` (the
        presets, and under ``scenarios/runs/`` the scenario of every run made) and
        ``versions.json``.
    quick : bool
        ``experiments.QUICK_SEEDS`` and 10 s runs instead of ``experiments.DEFAULT_SEEDS``
        and the presets' 20 s.
    seeds : iterable of int, optional
        Override the seeds.
    duration : float, optional
        Override the run length [s].
    workers : int, optional
        Threads for the table runs and the most processes that draw the figures
        (default: the thread pool's default; one figure process per core). 1 draws the
        figures in this process.
    progress : bool, optional
        Show a progress bar (default: when stderr is a terminal or in a notebook).

    Returns
    -------
    pathlib.Path
        The report's path.
    """
    start = time.perf_counter()
    cpu_start = time.process_time()  # every thread of this process
    out = Path(out)
    for sub in ("tables", "figures", "q_design", "scenarios", "scenarios/runs"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    seeds, duration = _settings(quick, seeds, duration)
    tables, timings = {}, {}
    figure_groups, missing = _figure_plan(duration)
    stages = len(TABLES) + 1 + len(figure_groups) + len(_q_designs()) + 2
    with progress_bar(stages, "reproduce", progress, unit="stage") as bar:
        for name in TABLES:
            bar.set_description(f"Table {name}")
            t0 = time.perf_counter()
            jobs = experiments.table_scenarios(name, seeds=seeds, duration=duration)
            frame = experiments.thesis_table(name, seeds=seeds, duration=duration,
                                             workers=workers)
            frame.to_csv(out / "tables" / f"table_{name.replace('.', '_')}.csv")
            tables[name] = frame
            _write_json(out / "scenarios" / "runs" / f"table_{name.replace('.', '_')}.json",
                        {"table": name, "loads_with": _loads_with(), "runs": [
                            {"column": label, "seed": seed, "scenario": scenario_record(s)}
                            for label, seed, s in jobs]})
            timings[f"Table {name}"] = time.perf_counter() - t0
            bar.update(1)

        bar.set_description("hover areas")
        t0 = time.perf_counter()
        areas = hover_areas(seeds, duration, workers)
        areas.to_csv(out / "tables" / "hover_areas.csv")
        timings["hover areas"] = time.perf_counter() - t0
        bar.update(1)

        bar.set_description("beyond the thesis")
        t0 = time.perf_counter()
        beyond = beyond_the_thesis(out, seeds, duration, workers)
        timings["beyond the thesis"] = time.perf_counter() - t0
        bar.update(1)

        bar.set_description("figures")
        figure_paths, design_paths = {}, {}
        worker_cpu = 0.0
        jobs = sorted([("group", g) for g in figure_groups] + [("q", q) for q in _q_designs()],
                      key=_job_cost, reverse=True)
        for kind, name, paths, seconds, cpu, pid in _draw_figures(jobs, duration, out,
                                                                  workers):
            # a worker's CPU time is not in this process's
            worker_cpu += cpu if pid != os.getpid() else 0.0
            if kind == "group":
                figure_paths[name] = [Path(p) for p in paths]
                timings[f"figures {name}"] = seconds
            else:
                design_paths[name] = Path(paths[0])
                timings["Q design plots"] = timings.get("Q design plots", 0.0) + seconds
            bar.set_postfix_str(name)
            bar.update(1)
        # report order, whichever finished first
        figure_paths = {g: figure_paths[g] for g in figure_groups}
        design_paths = {q: design_paths[q] for q in _q_designs()}
        for group, scenarios in figure_groups.items():
            _write_json(out / "scenarios" / "runs" / f"figures_{group}.json",
                        {"figures": group, "loads_with": _loads_with(), "runs": [
                            {"label": label, "seed": s.seed, "scenario": scenario_record(s)}
                            for label, s in scenarios.items()]})
        q_summaries = {label: _core.design_summary(q, 5, 1.0) for label, q in _q_designs().items()}

        bar.set_description("parameters")
        for name in experiments.PRESETS:
            _write_json(out / "scenarios" / f"{name}.json",
                        scenario_record(experiments.preset(name)))
        versions = _versions()
        _write_json(out / "versions.json", {"software": versions, "machine": _machine()})
        bar.update(1)

    wall = time.perf_counter() - start
    # this process (its table threads included) and the figure workers
    timings["CPU (all processes)"] = time.process_time() - cpu_start + worker_cpu
    report = _report(tables, figure_paths, design_paths, q_summaries, seeds, duration, quick,
                     wall, timings, versions, out, figure_groups, missing, areas, beyond)
    path = out / "report.md"
    path.write_text(report)
    return path


def _caption(name: str, scenarios: dict) -> str:
    """The figure's one-line caption, with what its runs lack said (no attitude DOB)."""
    text = CAPTIONS.get(name, name)
    if name == "disturbance" and scenarios and all(
            s.attitude_dob.mode.name == "none" for s in scenarios.values()):
        text += (" This stack has no attitude DOB (acceleration feedback instead): its "
                 "attitude channels show the true disturbance only.")
    return text


def _figure_map_lines(drawn, figure_scenarios, missing) -> list[str]:
    """The thesis's figure numbers against the figures of ours that draw them, as a
    markdown table (one row per figure of ours), with the variants drawn (and those
    missing from this build)."""
    lines = ["| thesis | shows | ours (group / figure) | variants |", "|---|---|---|---|"]
    seen = []
    for number, f in THESIS_FIGURES.items():
        if (f.group, f.figure) in seen:
            continue
        seen.append((f.group, f.figure))
        numbers = thesis_figure_numbers(f.group, f.figure)
        quantities = ", ".join(THESIS_FIGURES[n].quantity for n in numbers)
        if f.variants:
            variants = ", ".join(v for v in f.variants if v in figure_scenarios.get(f.group, {}))
            if missing.get(f.group):
                variants += " (not drawn: " + ", ".join(missing[f.group]) + ")"
        else:
            variants = "(the preset's environment, any variant)"
        where = (f"`{f.group}/{f.figure}.png`" if (f.group, f.figure) in drawn
                 else f"{f.group}/{f.figure} (not drawn in this run)")
        lines.append(f"| {_figure_range(numbers)} | {quantities} | {where} | {variants} |")
    return lines


def _hover_area_lines(areas) -> list[str]:
    """The hover areas, ours (mean ± std over the seeds) beside the thesis's."""
    def cell(mean, std):
        return "diverged" if math.isnan(mean) else f"{mean:.3g} ± {std:.2g}"

    lines = ["| variant | ours convex hull [m^2] | ours 95 % ellipse [m^2] | thesis [m^2] |",
             "|---|---:|---:|---|"]
    for variant, row in areas.iterrows():
        quoted = {}  # area -> the sections quoting it
        for sec in ("8.2.1.1", "8.2.1.2"):
            if not math.isnan(row[f"thesis {sec}"]):
                quoted.setdefault(row[f"thesis {sec}"], []).append(sec)
        thesis = [f"about {area:g} (section{'s' if len(secs) > 1 else ''} {', '.join(secs)})"
                  for area, secs in quoted.items()]
        lines.append(f"| {variant} | {cell(row['hull mean'], row['hull std'])} | "
                     f"{cell(row['ellipse mean'], row['ellipse std'])} | "
                     f"{', '.join(thesis) or '-'} |")
    return lines


def _report(tables, figure_paths, design_paths, q_summaries, seeds, duration, quick, wall,
            timings, versions, out, figure_scenarios=None, missing=None, areas=None,
            beyond=None) -> str:
    figure_scenarios = figure_scenarios or {}
    missing = missing or {}
    machine = _machine()
    window = getattr(experiments.preset("hover"), "metrics_window_start", 5.0)
    lines = ["# quadrobust: reproduction of the thesis's chapter 8", ""]
    lines += [f"Mode: {'quick' if quick else 'full'}; seeds {seeds[0]}..{seeds[-1]} "
              f"({len(seeds)} per variant); run length "
              f"{duration if duration is not None else 20.0:g} s at 1 kHz; metrics over "
              f"t >= {window:g} s. Wall time {wall:.1f} s on {machine['cores']} cores "
              f"({machine['cpu']}).", ""]
    lines += ["In every table the columns **ours ...** are our simulator (mean ± standard "
              f"deviation over the {len(seeds)} seeds) and the columns **thesis ...** the "
              "thesis's published values; 'ours N=5' and 'thesis 5 BPFs' are the same "
              "design, ours flown on our presets. Nothing was tuned toward the thesis's "
              "numbers: all variants share the preset's gains, disturbances, sensors and "
              "seeds (`scenarios/runs/*.json` holds the scenario of every run).", ""]
    lines += report_prose.report_opening(tables, q_summaries)
    for name, what in TABLES.items():
        lines += [f"## Table {name}: {what}", "", _markdown_strings(_compact(tables[name])), "",
                  f"Full numbers: `tables/table_{name.replace('.', '_')}.csv`; scenarios: "
                  f"`scenarios/runs/table_{name.replace('.', '_')}.json`.", ""]
    lines += ["## Figures", "",
              f"Seed {FIGURE_SEED} of each variant; the metrics window starts at t = "
              f"{window:g} s (shaded before). Each group of the thesis's chapter 8 figures "
              "is drawn under its figure numbers with the thesis's variants (each run is "
              "the run of the table column it names); our own variants (the notch bank, "
              "the binomial Q, the oracle) are in the separate groups marked 'ours'. "
              "Where the thesis draws one quantity per figure (X, Y, Z; roll, pitch, "
              "yaw) ours draws the three as panels of one figure. Hover runs also get the "
              "X-Y track with its hull and ellipse areas; the tracking runs of our groups "
              "the error distribution.", "",
              "### Thesis figure map", ""]
    drawn = {(g, Path(p).stem) for g, paths in figure_paths.items() for p in paths}
    lines += _figure_map_lines(drawn, figure_scenarios, missing) + [""]
    if areas is not None:
        lines += ["### Hover X-Y areas", "",
                  f"Over the metrics window (t >= {window:g} s), mean ± standard deviation "
                  f"over the {len(seeds)} seeds. The thesis quotes its areas without a "
                  "definition; ours are the area of the convex hull of the X-Y track (the "
                  "region visited, sensitive to single excursions) and of the 95 % "
                  "covariance ellipse, pi * 5.991 * sqrt(det Cov(X, Y)) (5.991: the 95 % "
                  "quantile of chi^2 with 2 degrees of freedom; the region a Gaussian "
                  "track stays in 95 % of the time). Rows joined by '=' fly the same "
                  "scenario (the thesis's 5 BPFs of section 8.2.1.1 and its 2 sigma = 30 "
                  "rad/s of section 8.2.1.2 are one design, N = 5 at 2 sigma = 30 rad/s, "
                  "yet the thesis gives them different areas). Numbers: "
                  "`tables/hover_areas.csv`.", ""]
        lines += _hover_area_lines(areas) + [""]
    number = 0
    for group, paths in figure_paths.items():
        spec = FIGURE_GROUPS[group]
        numbers = _figure_range(thesis_figure_numbers(group))
        heading = (f"{group}: thesis {numbers}" if numbers
                   else f"{group} (ours: not in the thesis)")
        lines += [f"### {heading}", "", spec.title + "."]
        labels = list(figure_scenarios.get(group, {}))
        if spec.variants:
            lines[-1] += " Variants: " + ", ".join(labels) + "."
        if group in missing:
            lines[-1] += (" Not drawn: " + ", ".join(missing[group]) + " (this build's "
                          "tables have no such column).")
        lines.append("")
        for p in paths:
            number += 1
            name = Path(p).stem
            rel = Path(p).relative_to(out)
            thesis = _figure_range(thesis_figure_numbers(group, name))
            where = f"{group}, {name}" + (f"; thesis {thesis}" if thesis else "")
            if name == "hover_scatter" and group in _AREA_SOURCE:
                section, read_from = _AREA_SOURCE[group]
                where += (f"; the areas of thesis section {section}, read from its "
                          f"{read_from}")
            lines += [f"![{group} {name}]({rel.as_posix()})", "",
                      f"*Figure {number} ({where}): "
                      f"{_caption(name, figure_scenarios.get(group, {}))}*", ""]
    lines += ["## Q-filter design (position DOB, hover preset)", "",
              "|Q|, |1 - Q| (disturbance sensitivity), the noise transfer and the phase, with the "
              "harmonics of eq 8.1 (15 rad/s and multiples) marked.", ""]
    for label, p in design_paths.items():
        number += 1
        s = q_summaries[label]
        lines += [f"![{label}]({Path(p).relative_to(out).as_posix()})", "",
                  f"*Figure {number} (Q design {label}): {_Q_CAPTIONS.get(label, label)}; max "
                  f"|Q| = {s.max_gain:.3g} at {s.max_gain_frequency:.2g} rad/s, |1 - Q| at "
                  f"15 rad/s = {s.harmonic_sensitivity[0]:.2f}.*", ""]
    if beyond is not None:
        more, number = _beyond_lines(beyond, out, number)
        lines += more
    lines += ["## Scenario parameters", "",
              "The presets: " + ", ".join(f"`scenarios/{n}.json`" for n in experiments.PRESETS)
              + ". The scenario of every run (each table's column and seed, each figure "
              "run): `scenarios/runs/*.json`.", "",
              "## Software and machine", ""]
    for k, v in versions.items():
        lines.append(f"- {k}: {v}")
    for k, v in machine.items():
        if k not in versions:
            lines.append(f"- {k}: {v}")
    lines += ["", "Wall time per stage: " + ", ".join(f"{k} {v:.1f} s"
                                                       for k, v in timings.items()) + ".", ""]
    return "\n".join(lines)
