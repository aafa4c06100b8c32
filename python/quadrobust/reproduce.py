"""``quadrobust reproduce``: every thesis experiment the library has, in one report.

Runs Tables 8.2-8.7 (the chapter 6 stack on the section 8.1 helix, the DOB variants
on the section 8.2 hover and helix) over several seeds, draws the figures and the
Q-filter design plots, and writes ``report.md`` beside them with the scenario
parameters, the software versions and the wall time. Nothing is tuned here: the
scenarios are the presets (``quadrobust.experiments.preset``), the same for every
variant.
"""

from __future__ import annotations

import copy
import json
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np

from . import _core, experiments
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


def _settings(quick: bool, seeds, duration):
    if seeds is None:
        seeds = range(1, 3) if quick else range(1, 11)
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


def _versions() -> dict:
    import pandas

    out = {"quadrobust": _version(), "python": sys.version.split()[0],
           "platform": platform.platform(), "machine": platform.machine(),
           "numpy": np.__version__, "pandas": pandas.__version__}
    try:
        import matplotlib
        out["matplotlib"] = matplotlib.__version__
    except ImportError:  # pragma: no cover - matplotlib is a dependency
        pass
    return out


def _version() -> str:
    from . import __version__
    return __version__


def _markdown_table(frame) -> str:
    columns = [str(c) for c in frame.columns]
    lines = ["| criterion | " + " | ".join(columns) + " |",
             "|---|" + "---:|" * len(columns)]
    for index, row in frame.iterrows():
        cells = []
        for value in row:
            cells.append("diverged" if isinstance(value, float) and math.isnan(value)
                         else f"{value:.4g}")
        lines.append(f"| {index} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _compact(frame):
    """'mean ± std' per variant beside the thesis columns, for the markdown report."""
    import pandas as pd

    out = {}
    for column in frame.columns:
        if column.endswith(" mean"):
            label = column[: -len(" mean")]
            out[label] = [f"{m:.4g} ± {s:.2g}" if not math.isnan(m) else "diverged"
                          for m, s in zip(frame[column], frame[f"{label} std"])]
        elif column.startswith("thesis "):
            out[column] = [f"{v:g}" for v in frame[column]]
    return pd.DataFrame(out, index=frame.index)


def _markdown_strings(frame) -> str:
    columns = [str(c) for c in frame.columns]
    lines = ["| criterion | " + " | ".join(columns) + " |", "|---|" + "---:|" * len(columns)]
    for index, row in frame.iterrows():
        lines.append(f"| {index} | " + " | ".join(str(v) for v in row) + " |")
    return "\n".join(lines)


def _figure_runs(duration):
    """Representative runs (seed 1) of each experiment, labelled by variant."""
    from .results import run

    groups = {}
    hover = experiments.preset("hover")
    helix = experiments.preset("helix")
    helix_af = experiments.preset("helix_af")
    for s in (hover, helix, helix_af):
        if duration is not None:
            s.duration = duration
    for name, base in (("hover", hover), ("helix", helix)):
        groups[name] = {
            "classical DOB": run(experiments.configure(base, "classical")),
            "thesis N=5": run(experiments.configure(base, "thesis", n_bandpass=5)),
            "notch N=5": run(experiments.configure(base, "notch", n_bandpass=5)),
        }
    groups["helix_af_allocation"] = {
        "SLSQP": run(experiments.configure_stack(helix_af, allocation="slsqp")),
        "analytical": run(experiments.configure_stack(helix_af, allocation="analytical")),
    }
    groups["helix_af_acceleration_feedback"] = {
        "with AF": run(experiments.configure_stack(helix_af, attitude="nested-af")),
        "without AF": run(experiments.configure_stack(helix_af, attitude="nested")),
    }
    return groups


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


def reproduce(out: str | Path, quick: bool = False, seeds=None, duration: float | None = None,
              workers: int | None = None, progress: bool | None = None) -> Path:
    """Run every thesis experiment and write ``out/report.md`` with tables and figures.

    Parameters
    ----------
    out : path
        Output directory (created). Gets ``report.md``, ``tables/*.csv``,
        ``figures/<experiment>/*.png``, ``q_design/*.png`` and ``scenarios/*.json``.
    quick : bool
        Two seeds and 10 s runs instead of ten seeds and the presets' 20 s.
    seeds : iterable of int, optional
        Override the seeds.
    duration : float, optional
        Override the run length [s].
    workers : int, optional
        Threads for the runs (default: one per core).
    progress : bool, optional
        Show a progress bar (default: when stderr is a terminal or in a notebook).

    Returns
    -------
    pathlib.Path
        The report's path.
    """
    import matplotlib
    matplotlib.use("Agg", force=False)
    from . import design, figures

    start = time.perf_counter()
    out = Path(out)
    for sub in ("tables", "figures", "q_design", "scenarios"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    seeds, duration = _settings(quick, seeds, duration)
    tables = {}
    stages = len(TABLES) + 3
    with progress_bar(stages, "reproduce", progress) as bar:
        for name in TABLES:
            bar.set_description(f"Table {name}")
            frame = experiments.thesis_table(name, seeds=seeds, duration=duration, workers=workers)
            frame.to_csv(out / "tables" / f"table_{name.replace('.', '_')}.csv")
            tables[name] = frame
            bar.update(1)

        bar.set_description("figures")
        figure_paths = {}
        for group, runs in _figure_runs(duration).items():
            figure_paths[group] = figures.save_all(runs, out / "figures" / group)
        bar.update(1)

        bar.set_description("Q design plots")
        design_paths = {}
        hover = experiments.preset("hover")
        harmonics = [hover.position_dob.q.fundamental * k for k in range(1, 6)]
        for label, q in _q_designs().items():
            fig = design.q_design_figure(_core.QFilter(q, hover.dt), harmonics=harmonics)
            path = out / "q_design" / f"{label}.png"
            fig.savefig(path, dpi=100)
            design_paths[label] = path
            import matplotlib.pyplot as plt
            plt.close(fig)
        bar.update(1)

        bar.set_description("parameters")
        scenarios = {}
        for name in experiments.PRESETS:
            s = experiments.preset(name)
            scenarios[name] = _jsonable(s.to_dict())
            (out / "scenarios" / f"{name}.json").write_text(json.dumps(scenarios[name], indent=1))
        bar.update(1)

    wall = time.perf_counter() - start
    report = _report(tables, figure_paths, design_paths, seeds, duration, quick, wall, out)
    path = out / "report.md"
    path.write_text(report)
    return path


def _report(tables, figure_paths, design_paths, seeds, duration, quick, wall, out) -> str:
    lines = ["# quadrobust: reproduction of the thesis's chapter 8", ""]
    lines += [f"Mode: {'quick' if quick else 'full'}; seeds {seeds[0]}..{seeds[-1]} "
              f"({len(seeds)} per variant); run length "
              f"{duration if duration is not None else 20.0:g} s at 1 kHz; metrics over t >= 5 s. "
              f"Wall time {wall:.1f} s.", ""]
    lines += ["Each cell is our mean ± standard deviation over the seeds; the thesis's "
              "published value is beside it. Nothing was tuned toward the thesis's numbers: "
              "all variants share the preset's gains, disturbances, sensors and seeds "
              "(see `scenarios/*.json` and the README's 'Scenario presets').", ""]
    for name, what in TABLES.items():
        lines += [f"## Table {name}: {what}", "", _markdown_strings(_compact(tables[name])), "",
                  f"Full numbers: `tables/table_{name.replace('.', '_')}.csv`.", ""]
    lines += ["## Figures", ""]
    for group, paths in figure_paths.items():
        lines += [f"### {group}", ""]
        for p in paths:
            rel = Path(p).relative_to(out)
            lines.append(f"![{Path(p).stem}]({rel.as_posix()})")
        lines.append("")
    lines += ["## Q-filter design (position DOB, hover preset)", "",
              "|Q|, |1 - Q| (disturbance sensitivity), the noise transfer and the phase, with the "
              "harmonics of eq 8.1 (15 rad/s and multiples) marked.", ""]
    for label, p in design_paths.items():
        lines.append(f"![{label}]({Path(p).relative_to(out).as_posix()})")
    lines += ["", "## Scenario parameters", "",
              "The exact presets, as `Scenario.to_dict()`: " +
              ", ".join(f"`scenarios/{n}.json`" for n in experiments.PRESETS) + ".", "",
              "## Software", ""]
    for k, v in _versions().items():
        lines.append(f"- {k}: {v}")
    lines.append("")
    return "\n".join(lines)
