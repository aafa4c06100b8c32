"""The chapter 8 figure set (thesis Figs 8.3-8.53) for finished runs, in matplotlib.

Every ``plot_*`` function takes one :class:`~quadrobust.RunResult`, a list of them or a
dict ``label -> RunResult`` (overlaid, one colour per run) and returns a
:class:`matplotlib.figure.Figure`. Figures are built with the object-oriented API and
are not registered with pyplot (no global state, nothing to close, no ``plt.show()``):
save them with ``fig.savefig`` or display them in Jupyter (``display(fig)`` or as a
cell's last expression). Pass ``fig=`` to draw into an existing empty figure, or
``axes=`` (``ax=`` for the single-axes plots) to draw into existing axes.

Labels default to the run's DOB variant (:func:`variant_label`, from the scenario's
position DOB, e.g. ``"thesis N=5 2sigma=30"``); give ``labels=`` to override.
Reference signals are black. The Euler reference and the true lumped disturbance
depend on the run (the reference is the filtered output of that run's position loop;
the lumped disturbance contains drag on that run's relative air speed), so with one
run they are drawn in black, with several each run's own is drawn dashed in its colour.
Units: SI, angles in degrees.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np

__all__ = ["plot_position", "plot_position_error", "plot_trajectory_3d", "plot_attitude",
           "plot_disturbance", "plot_controls", "plot_hover_scatter", "save_all",
           "variant_label"]

_AXES = ("X", "Y", "Z")
_ANGLES = ("roll phi", "pitch theta", "yaw psi")
_DISTURBANCE_UNITS = ("m/s^2",) * 3 + ("rad/s^2",) * 3
_DISTURBANCE_NAMES = ("D_X", "D_Y", "D_Z", "D_phi", "D_theta", "D_psi")
_CONTROLS = (("U1 thrust", "N"), ("U2 roll torque", "N m"), ("U3 pitch torque", "N m"),
             ("U4 yaw torque", "N m"))
_REFERENCE = dict(color="k", lw=1.0, ls="--")


# ---- inputs -------------------------------------------------------------------------------

def variant_label(run) -> str:
    """A short name of the run's DOB variant, from its scenario's position DOB:
    ``no DOB``, ``oracle``, ``classical``, ``binomial k=2``, ``thesis N=5 2sigma=30``,
    ``notch N=5 2sigma=20`` (a cut-off other than 10 rad/s is appended as ``g=..``)."""
    scenario = getattr(run, "scenario", run)
    slot = scenario.position_dob
    mode = slot.mode.name
    if mode == "none":
        return "no DOB"
    if mode == "oracle":
        return "oracle"
    q = slot.q
    if q.kind == "binomial":
        label = f"binomial k={q.order}"
    elif q.n_bandpass == 0:
        label = "classical"
    else:
        label = f"{q.kind} N={q.n_bandpass} 2sigma={q.bandwidth:g}"
    if q.cutoff != 10.0:
        label += f" g={q.cutoff:g}"
    return label


def _runs(runs, labels) -> tuple[list, list[str]]:
    """Normalise one run / a sequence / a dict label -> run into (runs, labels)."""
    if isinstance(runs, Mapping):
        if labels is not None:
            raise ValueError("labels must not be given with a dict of runs (its keys are the "
                             "labels)")
        items = list(runs.items())
        return [r for _, r in items], [str(k) for k, _ in items]
    if not isinstance(runs, (list, tuple)) and (hasattr(runs, "log") or hasattr(runs, "time")):
        runs = [runs]
    runs = list(runs)
    if not runs:
        raise ValueError("runs must hold at least one run")
    if labels is None:
        labels = [getattr(r, "label", None)
                  or (variant_label(r) if hasattr(r, "scenario") else f"run {i + 1}")
                  for i, r in enumerate(runs)]
        # several runs of the same variant (e.g. seeds): tell them apart
        if len(set(labels)) < len(labels):
            seeds = [getattr(getattr(r, "scenario", None), "seed", None) for r in runs]
            labels = [f"{lab} seed {s}" if s is not None else f"{lab} #{i + 1}"
                      for i, (lab, s) in enumerate(zip(labels, seeds))]
            if len(set(labels)) < len(labels):
                labels = [f"{lab} #{i + 1}" for i, lab in enumerate(labels)]
    elif isinstance(labels, str):
        labels = [labels]
    labels = [str(lab) for lab in labels]
    if len(labels) != len(runs):
        raise ValueError(f"labels ({len(labels)} given) must name every run ({len(runs)})")
    return runs, labels


def _window(run, window):
    t = np.asarray(run.time)
    if window is None:
        return t, slice(None)
    t0, t1 = window
    mask = (t >= t0) & (t <= t1)
    return t[mask], mask


def _axes(fig, axes, n, nrows, ncols, figsize, sharex=True, **kw):
    from matplotlib.figure import Figure

    if axes is not None:
        axes = list(np.ravel(axes))
        if len(axes) != n:
            raise ValueError(f"axes must hold {n} axes (got {len(axes)})")
        return axes[0].figure, axes
    if fig is None:
        fig = Figure(figsize=figsize, layout="constrained")
    grid = fig.subplots(nrows, ncols, sharex=sharex, squeeze=False, **kw)
    return fig, list(grid.T.ravel()) if ncols > 1 else list(grid.ravel())


def _legend(ax, runs):
    ax.legend(fontsize="small", loc="best", ncol=1 if len(runs) < 4 else 2)


# ---- time series --------------------------------------------------------------------------

def plot_position(runs, labels: Sequence[str] | None = None, *, window=None, fig=None,
                  axes=None, reference: bool = True):
    """X, Y, Z [m] against time [s], the reference in black (thesis Figs 8.3-8.5).

    The reference drawn is the first run's (the presets share it); ``window=(t0, t1)``
    restricts the time axis [s].
    """
    runs, labels = _runs(runs, labels)
    fig, axes = _axes(fig, axes, 3, 3, 1, (8.0, 7.0))
    for k, ax in enumerate(axes):
        for i, (r, lab) in enumerate(zip(runs, labels)):
            t, m = _window(r, window)
            ax.plot(t, np.asarray(r.position)[m, k], color=f"C{i}", lw=1.0, label=lab)
        if reference:
            t, m = _window(runs[0], window)
            ax.plot(t, np.asarray(runs[0].reference_position)[m, k], label="reference",
                    **_REFERENCE)
        ax.set_ylabel(f"{_AXES[k]} [m]")
    axes[-1].set_xlabel("time [s]")
    _legend(axes[0], runs)
    axes[0].set_title("position")
    return fig


def plot_position_error(runs, labels: Sequence[str] | None = None, *, window=None, fig=None,
                        axes=None, window_start=None):
    """Tracking errors e = reference - truth for X, Y, Z [m] against time [s]
    (thesis Fig 8.6), with each run's RMS over the metrics window t >= window_start in the
    legend (default 5 s, or a quarter of a run shorter than 10 s)."""
    runs, labels = _runs(runs, labels)
    fig, axes = _axes(fig, axes, 3, 3, 1, (8.0, 7.0))
    for k, ax in enumerate(axes):
        for i, (r, lab) in enumerate(zip(runs, labels)):
            t, m = _window(r, window)
            e = np.asarray(r.reference_position)[m, k] - np.asarray(r.position)[m, k]
            rms = _rms(r, "xyz"[k], window_start)
            text = lab if rms is None else f"{lab} (RMS {rms:.3g} m)"
            ax.plot(t, e, color=f"C{i}", lw=1.0, label=text)
        ax.axhline(0.0, **_REFERENCE)
        ax.set_ylabel(f"e_{_AXES[k]} [m]")
        _legend(ax, runs)
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title("position error (reference - truth)")
    return fig


def _metrics_window(run, window_start):
    t = np.asarray(run.time)
    if window_start is not None:
        return window_start
    return 5.0 if t.size and t[-1] >= 10.0 else (0.25 * t[-1] if t.size else 0.0)


def _metrics(run, window_start=None):
    """The run's metrics dict (experiments.summarize) or None if it diverged / is too short."""
    from .experiments import summarize

    log = getattr(run, "log", run)
    m = summarize(log, _metrics_window(run, window_start))
    return None if np.isnan(m["xy_hull_area"]) else m


def _rms(run, key, window_start=None):
    m = _metrics(run, window_start)
    return None if m is None else m["rms"][key]


def plot_trajectory_3d(runs, labels: Sequence[str] | None = None, *, fig=None, ax=None,
                       reference: bool = True):
    """The 3-D path [m], the reference in black (thesis Fig 8.7)."""
    from matplotlib.figure import Figure

    runs, labels = _runs(runs, labels)
    if ax is None:
        fig = fig if fig is not None else Figure(figsize=(7.0, 6.0), layout="constrained")
        ax = fig.add_subplot(projection="3d")
    fig = ax.figure
    for i, (r, lab) in enumerate(zip(runs, labels)):
        p = np.asarray(r.position)
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color=f"C{i}", lw=1.0, label=lab)
    if reference:
        p = np.asarray(runs[0].reference_position)
        ax.plot(p[:, 0], p[:, 1], p[:, 2], label="reference", **_REFERENCE)
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    ax.set_zlabel("Z [m]")
    ax.set_title("3-D trajectory")
    _legend(ax, runs)
    return fig


def _with_truth(ax, runs, labels, window, column, series, truth, scale=1.0,
                truth_label="reference"):
    """Each run's series; its own truth/reference in black (one run) or dashed in its colour."""
    for i, (r, lab) in enumerate(zip(runs, labels)):
        t, m = _window(r, window)
        ax.plot(t, scale * np.asarray(getattr(r, series))[m, column], color=f"C{i}", lw=1.0,
                label=lab)
        ref = scale * np.asarray(getattr(r, truth))[m, column]
        if len(runs) == 1:
            ax.plot(t, ref, label=truth_label, **_REFERENCE)
        else:
            ax.plot(t, ref, color=f"C{i}", lw=0.8, ls="--", alpha=0.8,
                    label=f"{lab} {truth_label}")


def plot_attitude(runs, labels: Sequence[str] | None = None, *, window=None, fig=None,
                  axes=None):
    """Roll, pitch, yaw [deg] against time [s] with the (filtered) attitude reference
    (thesis Figs 8.8-8.10)."""
    runs, labels = _runs(runs, labels)
    fig, axes = _axes(fig, axes, 3, 3, 1, (8.0, 7.0))
    for k, ax in enumerate(axes):
        _with_truth(ax, runs, labels, window, k, "euler", "euler_reference",
                    scale=180.0 / np.pi)
        ax.set_ylabel(f"{_ANGLES[k]} [deg]")
    axes[-1].set_xlabel("time [s]")
    _legend(axes[0], runs)
    axes[0].set_title("attitude")
    return fig


def plot_disturbance(runs, labels: Sequence[str] | None = None, *, window=None, fig=None,
                     axes=None):
    """True lumped disturbance and what the control laws fed forward (the DOB estimate),
    per channel: D_X, D_Y, D_Z [m/s^2] (left), D_phi, D_theta, D_psi [rad/s^2] (right)
    (thesis Figs 8.11-8.13). The eq 8.2 attitude harmonics reach 75 Hz: pass
    ``window=(t0, t0 + 0.5)`` to see them."""
    runs, labels = _runs(runs, labels)
    fig, axes = _axes(fig, axes, 6, 3, 2, (11.0, 7.5))
    for k, ax in enumerate(axes):
        _with_truth(ax, runs, labels, window, k, "disturbance_estimate", "disturbance",
                    truth_label="true")
        ax.set_ylabel(f"{_DISTURBANCE_NAMES[k]} [{_DISTURBANCE_UNITS[k]}]")
    for ax in (axes[2], axes[5]):
        ax.set_xlabel("time [s]")
    # one run: label the estimate as such
    if len(runs) == 1:
        for ax in axes:
            ax.lines[0].set_label(f"{labels[0]} estimate")
    _legend(axes[0], runs)
    axes[0].set_title("lumped disturbance: true vs fed forward (position)")
    axes[3].set_title("(attitude)")
    return fig


def plot_controls(runs, labels: Sequence[str] | None = None, *, window=None, fig=None,
                  axes=None):
    """Realised control efforts U1 [N], U2..U4 [N m] against time [s] (thesis Fig 8.14)."""
    runs, labels = _runs(runs, labels)
    fig, axes = _axes(fig, axes, 4, 4, 1, (8.0, 8.0))
    for k, ax in enumerate(axes):
        for i, (r, lab) in enumerate(zip(runs, labels)):
            t, m = _window(r, window)
            ax.plot(t, np.asarray(r.controls)[m, k], color=f"C{i}", lw=0.8, label=lab)
        name, unit = _CONTROLS[k]
        ax.set_ylabel(f"{name} [{unit}]")
    axes[-1].set_xlabel("time [s]")
    _legend(axes[0], runs)
    axes[0].set_title("control efforts (realised)")
    return fig


def plot_hover_scatter(runs, labels: Sequence[str] | None = None, *, window_start=None,
                       fig=None, ax=None):
    """X-Y positions [m] over the metrics window (t >= window_start; default 5 s, or a
    quarter of a run shorter than 10 s), each run's convex-hull area (the metrics'
    ``xy_hull_area``) in the legend, the reference point in black."""
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    runs, labels = _runs(runs, labels)
    if ax is None:
        fig = fig if fig is not None else Figure(figsize=(6.5, 6.0), layout="constrained")
        ax = fig.add_subplot()
    fig = ax.figure
    handles = []
    for i, (r, lab) in enumerate(zip(runs, labels)):
        start = _metrics_window(r, window_start)
        t = np.asarray(r.time)
        p = np.asarray(r.position)[t >= start]
        m = _metrics(r, start)
        log = getattr(r, "log", r)
        if m is not None:
            text = f"{lab}: hull area {m['xy_hull_area']:.3g} m^2"
        elif log.diverged:
            text = f"{lab}: diverged at t = {log.divergence_time:.2f} s"
        else:
            text = f"{lab}: no samples after t = {start:g} s"
        ax.plot(p[:, 0], p[:, 1], ".", ms=1.5, color=f"C{i}", alpha=0.6)
        handles.append(Line2D([], [], ls="", marker="o", ms=6, color=f"C{i}", label=text))
    ref = np.asarray(runs[0].reference_position)
    t0 = np.asarray(runs[0].time) >= _metrics_window(runs[0], window_start)
    ax.plot(ref[t0, 0], ref[t0, 1], "+", color="k", ms=12, mew=2)
    handles.append(Line2D([], [], ls="", marker="+", ms=10, mew=2, color="k",
                          label="reference"))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    ax.set_title("hover: X-Y track")
    # legend proxies: the track's dots are too small to show in a legend
    ax.legend(handles=handles, fontsize="small")
    return fig


# ---- all at once --------------------------------------------------------------------------

_ALL = (("position", plot_position), ("position_error", plot_position_error),
        ("trajectory_3d", plot_trajectory_3d), ("attitude", plot_attitude),
        ("disturbance", plot_disturbance), ("controls", plot_controls),
        ("hover_scatter", plot_hover_scatter))


def save_all(runs, directory, labels: Sequence[str] | None = None, *, prefix: str = "",
             dpi: int = 120, which: Iterable[str] | None = None) -> list[Path]:
    """Draw every figure of this module for ``runs`` and write ``<prefix><name>.png`` into
    ``directory`` (created if missing); returns the paths written, in the order
    position, position_error, trajectory_3d, attitude, disturbance, controls,
    hover_scatter (``which`` selects a subset by name)."""
    runs, labels = _runs(runs, labels)
    names = [n for n, _ in _ALL]
    chosen = names if which is None else list(which)
    unknown = [n for n in chosen if n not in names]
    if unknown:
        raise ValueError(f"which ({unknown!r}) must name figures among {', '.join(names)}")
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, plot in _ALL:
        if name not in chosen:
            continue
        fig = plot(runs, labels)
        path = directory / f"{prefix}{name}.png"
        fig.savefig(path, dpi=dpi)
        paths.append(path)
    return paths
