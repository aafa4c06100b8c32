"""The chapter 8 figure set (thesis Figs 8.3-8.53) for finished runs, in matplotlib.

Every ``plot_*`` function takes one :class:`~quadrobust.RunResult`, a list of them or a
dict ``label -> RunResult`` (overlaid, one colour per run) and returns a
:class:`matplotlib.figure.Figure`. They follow matplotlib's convention:

- without ``fig=`` / ``axes=`` (``ax=`` for the single-axes plots) the figure is made by
  pyplot (``plt.figure``), so ``plt.show()`` shows it in a script and ``plt.close(fig)``
  frees it;
- with ``fig=`` (an empty figure) or ``axes=`` the function draws there and pyplot is not
  touched (embedding in a GUI, a report, or a figure of your own layout).

In Jupyter with the inline backend, pyplot shows every figure it made at the end of the
cell; a figure that is also the cell's last expression would be shown a second time,
so end such a line with ``;`` or assign it (``fig = figures.plot_position(runs)``).
:func:`save_all` draws into figures pyplot does not know (nothing to close, nothing
shown).

What is drawn:

- Traces longer than the panel has pixels are decimated to the minimum and maximum of
  each of :data:`ENVELOPE_BINS` bins, at the times they occur (:func:`minmax_decimate`):
  the drawn envelope is that of every sample, at a fraction of the drawing cost.
- ``plot_disturbance`` and ``plot_controls`` draw the whole run as translucent min/max
  bands (:func:`minmax_envelope`), the widest at the back, so none hides another, beside
  a zoomed column of raw samples (a ~1 s window inside the metrics window). A channel a
  run has no observer on (DOB mode 'none', as the chapter 6 stack's attitude channels)
  gets no estimate and a note saying so, not a flat zero line.
- The time before the metrics window (``Scenario.metrics_window_start``, 5 s in the
  presets) is shaded: the tables' RMS and maxima leave it out.
- :func:`plot_injected_disturbance` draws what the environment injects (thesis Figs
  8.1, 8.2, 8.22, 8.23, 8.38, 8.39): the periodic terms of eq 8.1/8.2 and the wind's
  drag on the vehicle at rest, regenerated exactly from the scenario
  (:func:`injected_disturbance`), apart from the lumped disturbance of
  ``plot_disturbance``. A whole-run band of a channel with a periodic term faster than
  its blocks resolve (eq 8.2's 15 Hz) uses blocks of two periods or more, an envelope
  rather than a moire pattern; the zoom shows the waveform.
- The X-Y track with its hull and 95 % covariance-ellipse areas (:func:`plot_hover_scatter`,
  :func:`covariance_ellipse`) exists for hover runs only
  (reference kind ``hover``); tracking runs get the error over time
  (:func:`plot_position_error`) and its distribution (:func:`plot_error_distribution`).
  :func:`save_all` chooses by the runs' reference kind (:func:`figure_names`).

Labels default to the run's DOB variant (:func:`variant_label`, from the scenario's
position DOB, e.g. ``"thesis N=5 2sigma=30"``); give ``labels=`` to override.
Reference signals are black. The Euler reference and the true lumped disturbance
depend on the run (the reference is the filtered output of that run's position loop;
the lumped disturbance contains drag on that run's relative air speed), so with one
run they are drawn in black, with several each run's own is drawn dashed in its colour
(the true disturbance: a grey band spanning every run's over the whole run; in the zoom
one black line when the runs' agree to 2 % of their range). Units: SI, angles in
degrees.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np

__all__ = ["plot_position", "plot_position_error", "plot_error_distribution",
           "plot_trajectory_3d", "plot_attitude", "plot_disturbance", "plot_controls",
           "plot_hover_scatter", "save_all", "figure_names", "reference_kind",
           "variant_label", "minmax_decimate", "minmax_envelope", "ENVELOPE_BINS",
           "ZOOM_SECONDS", "FIGURE_NAMES", "injected_disturbance", "plot_injected_disturbance",
           "save_injected", "INJECTED_FIGURE_NAMES", "covariance_ellipse", "CHI2_2DOF_95",
           "periodic_periods", "save_figure", "plot_rotor_thrust", "event_label",
           "plot_fundamental"]

_AXES = ("X", "Y", "Z")
_ANGLES = ("roll phi", "pitch theta", "yaw psi")
_DISTURBANCE_UNITS = ("m/s^2",) * 3 + ("rad/s^2",) * 3
_DISTURBANCE_NAMES = ("D_X", "D_Y", "D_Z", "D_phi", "D_theta", "D_psi")
_CONTROLS = (("U1 thrust", "N"), ("U2 roll torque", "N m"), ("U3 pitch torque", "N m"),
             ("U4 yaw torque", "N m"))
_REFERENCE = dict(color="k", lw=1.0, ls="--")
_OUTSIDE_METRICS = dict(color="0.9", lw=0, zorder=0)

#: Bins of a decimated trace: each keeps its minimum and maximum sample, so a trace is
#: drawn with at most 2 * ENVELOPE_BINS points (more than a panel's width in pixels at
#: the dpi of :func:`save_all`).
ENVELOPE_BINS = 1000

#: Blocks of the translucent envelope bands of plot_disturbance / plot_controls: about two
#: pixels each across a whole-run panel, so the bands' edges are not pixel noise.
_BAND_BINS = 400

#: Default metrics window start [s] for runs whose scenario does not say
#: (``Scenario.metrics_window_start``).
_DEFAULT_WINDOW_START = 5.0

#: Zoom length [s] of plot_disturbance / plot_controls / plot_injected_disturbance (a
#: channel with a fast periodic term, as the attitude channels under eq 8.2, whose
#: harmonics reach 75 Hz, gets a fifth of it).
ZOOM_SECONDS = 1.0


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


def reference_kind(run) -> str:
    """``'hover'`` or the tracking reference's kind (``'helix'``) of a run.

    From the run's scenario (``scenario.reference.kind``); for a bare log, from its
    ``hover_reference`` flag, else from whether the reference position ever moves.
    """
    scenario = getattr(run, "scenario", None)
    if scenario is not None:
        return scenario.reference.kind.name
    log = getattr(run, "log", run)
    flag = getattr(log, "hover_reference", None)
    if flag is not None:
        return "hover" if flag else "tracking"
    ref = np.asarray(log.reference_position)
    return "hover" if ref.size == 0 or np.all(ref == ref[0]) else "tracking"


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
    for r, lab in zip(runs, labels):
        log = getattr(r, "log", r)
        if np.size(r.time) == 0 and getattr(log, "steps", 0) > 0:
            raise ValueError(f"run {lab!r} kept no series (Scenario.log_series = False): "
                             "there is nothing to plot; rerun it with log_series = True")
    return runs, labels


def _window(run, window):
    t = np.asarray(run.time)
    if window is None:
        return t, slice(None)
    t0, t1 = window
    mask = (t >= t0) & (t <= t1)
    return t[mask], mask


def _window_start(run, window_start=None) -> float:
    """Start of the metrics window [s]: the one given, else the run's own
    (``Scenario.metrics_window_start``; 5 s for scenarios without the field)."""
    if window_start is not None:
        return float(window_start)
    scenario = getattr(run, "scenario", None)
    if scenario is not None:
        return float(getattr(scenario, "metrics_window_start", _DEFAULT_WINDOW_START))
    return _DEFAULT_WINDOW_START


def _metrics(run, window_start=None):
    """The run's metrics dict (experiments.summarize) or None if it diverged / is too short."""
    from .experiments import summarize

    log = getattr(run, "log", run)
    m = summarize(log, _window_start(run, window_start))
    return None if np.isnan(m["rms"]["x"]) else m


# ---- drawing helpers ----------------------------------------------------------------------

def minmax_decimate(t, y, bins: int = ENVELOPE_BINS) -> tuple[np.ndarray, np.ndarray]:
    """Keep, of each of ``bins`` consecutive blocks of samples, the smallest and the largest,
    in the order they occur, with their own times.

    A line through what is kept covers, at a resolution of one block, exactly the range
    of values the full trace covers (its envelope), so a dense trace is drawn as it would
    be with every sample, at a fraction of the cost. Traces of at most ``2 * bins`` samples
    are returned unchanged.

    Parameters
    ----------
    t, y : array_like, shape (n,)
        Sample times and values.
    bins : int
        Number of blocks (>= 1).

    Returns
    -------
    (t_kept, y_kept) : tuple of numpy.ndarray
        At most ``2 * bins`` samples of the input, in time order.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.ndim != 1 or y.shape != t.shape:
        raise ValueError(f"t {t.shape} and y {y.shape} must be 1-D arrays of the same length")
    if int(bins) != bins or bins < 1:
        raise ValueError(f"bins ({bins!r}) must be an integer >= 1")
    n = t.size
    if n <= 2 * bins:
        return t, y
    block = -(-n // int(bins))
    blocks = -(-n // block)
    # edge padding repeats the last sample: it changes no block's minimum or maximum
    grid = np.pad(y, (0, blocks * block - n), mode="edge").reshape(blocks, block)
    first = np.arange(blocks) * block
    lo = np.minimum(first + np.argmin(grid, axis=1), n - 1)
    hi = np.minimum(first + np.argmax(grid, axis=1), n - 1)
    keep = np.column_stack([np.minimum(lo, hi), np.maximum(lo, hi)]).ravel()
    return t[keep], y[keep]


def _trace(ax, t, y, **kw):
    """Plot a trace, decimated to its min/max envelope when it has more samples than pixels."""
    td, yd = minmax_decimate(t, y)
    return ax.plot(td, yd, **kw)[0]


def _new_figure(fig, figsize):
    """The figure given, else a new one made by pyplot (matplotlib's convention)."""
    if fig is not None:
        return fig
    import matplotlib.pyplot as plt

    return plt.figure(figsize=figsize, layout="constrained")


def _axes(fig, axes, n, nrows, ncols, figsize, sharex=True, **kw):
    if axes is not None:
        axes = list(np.ravel(axes))
        if len(axes) != n:
            raise ValueError(f"axes must hold {n} axes (got {len(axes)})")
        return axes[0].figure, axes
    fig = _new_figure(fig, figsize)
    grid = fig.subplots(nrows, ncols, sharex=sharex, squeeze=False, **kw)
    return fig, list(grid.T.ravel()) if ncols > 1 else list(grid.ravel())


def _constrained(fig) -> bool:
    from matplotlib.layout_engine import ConstrainedLayoutEngine

    return isinstance(fig.get_layout_engine(), ConstrainedLayoutEngine)


def _figure_legend(fig, axes, extra=(), ncols=None):
    """One legend for the whole figure, below the panels (outside them, so it covers no
    data): every distinct label of ``axes`` plus the ``extra`` handles."""
    handles, labels, seen = [], [], set()
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in seen:
                seen.add(lab)
                handles.append(h)
                labels.append(lab)
    for h in extra:
        handles.append(h)
        labels.append(h.get_label())
    if ncols is None:
        ncols = min(len(handles), 3)
    return _bottom_legend(fig, handles, labels, ncols)


def _bottom_legend(fig, handles, labels, ncols):
    """A figure legend below the panels: "outside" with the constrained layout; without
    it, at the figure's bottom edge (:func:`_fixed_layout` then makes room for it)."""
    if _constrained(fig):
        return fig.legend(handles, labels, loc="outside lower center", ncols=max(ncols, 1),
                          fontsize="small", frameon=False)
    return fig.legend(handles, labels, loc="lower center", bbox_to_anchor=(0.5, 0.0),
                      ncols=max(ncols, 1), fontsize="small", frameon=False)


def _fixed_layout(fig, left=0.95, right=0.25, top=0.5, xlabel=0.55, hgap=0.3, wgap=0.95):
    """Margins in inches for a figure without a layout engine (what :func:`save_all`
    draws: the constrained layout costs a second drawing pass per figure, about a third
    of the time). ``xlabel``: room under the lowest axes for tick labels and x label, the
    figure legend below that; ``hgap`` / ``wgap``: room between rows / columns."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    if not fig.axes:
        return
    if not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)
    width, height = fig.get_size_inches()
    legend = 0.0
    if fig.legends:
        renderer = fig.canvas.get_renderer()
        legend = fig.legends[0].get_window_extent(renderer).height / fig.dpi
    grid = fig.axes[0].get_subplotspec().get_gridspec()
    nrows, ncols = grid.get_geometry()
    inner_w = width - left - right
    inner_h = height - top - xlabel - legend
    fig.subplots_adjust(
        left=left / width, right=1.0 - right / width, top=1.0 - top / height,
        bottom=(xlabel + legend) / height,
        wspace=wgap * ncols / max(inner_w - (ncols - 1) * wgap, 1e-3),
        hspace=hgap * nrows / max(inner_h - (nrows - 1) * hgap, 1e-3))


def _metrics_window_patch(start):
    from matplotlib.patches import Patch

    return Patch(facecolor=_OUTSIDE_METRICS["color"], edgecolor="0.7",
                 label=f"t < {start:g} s: before the metrics window")


def _shade_before_metrics(axes, runs, window, window_start):
    """Shade t < metrics start on time axes; returns the legend proxy (or None)."""
    start = _window_start(runs[0], window_start)
    t = np.asarray(runs[0].time)
    if t.size == 0:
        return None
    lo = t[0] if window is None else max(t[0], window[0])
    hi = t[-1] if window is None else min(t[-1], window[1])
    if start <= lo:
        return None
    for ax in axes:
        ax.axvspan(lo, min(start, hi), **_OUTSIDE_METRICS)
    return _metrics_window_patch(start)


_EVENT_STYLE = dict(color="0.25", lw=0.9, ls=(0, (4, 2)), zorder=1.5)


def event_label(event) -> str:
    """A short description of a ScenarioEvent for a figure ("rotor 0 at 70 %")."""
    kind = event.kind.name
    if kind == "rotor_efficiency":
        return f"rotor {event.rotor} at {100 * event.efficiency:.0f} %"
    if kind == "mass_change":
        return f"{'+' if event.mass_change > 0 else ''}{event.mass_change:g} kg"
    if kind == "wind_step":
        return "wind [" + ", ".join(f"{v:g}" for v in np.asarray(event.wind_velocity)) + "] m/s"
    if kind == "discrete_gust":
        return f"gust {np.linalg.norm(np.asarray(event.gust_amplitude)):.3g} m/s over {event.gust_length:g} m"
    return f"{event.sensor.name} dropout {event.duration:g} s"


def _mark_events(axes, runs, window):
    """Dashed vertical lines at the scheduled events of the runs' scenarios (a dropout also
    shades its interval), labelled on the top axis; returns the legend proxy (or None)."""
    from matplotlib.lines import Line2D

    seen = {}
    for r in runs:
        scenario = getattr(r, "scenario", None)
        for e in getattr(scenario, "events", ()):
            seen.setdefault((e.time, event_label(e)), e)
    if not seen:
        return None
    lo, hi = (-np.inf, np.inf) if window is None else window
    shown = [(t, text, e) for (t, text), e in sorted(seen.items(), key=lambda kv: kv[0][0])
             if lo <= t <= hi]
    for ax in axes:
        for t, _, e in shown:
            ax.axvline(t, **_EVENT_STYLE)
            if e.kind.name == "sensor_dropout":
                ax.axvspan(t, min(t + e.duration, hi), color="0.5", alpha=0.12, lw=0, zorder=1)
    for i, (t, text, _) in enumerate(shown):
        axes[0].annotate(text, xy=(t, 1.0), xycoords=("data", "axes fraction"), xytext=(2, -2 - 9 * (i % 3)),
                         textcoords="offset points", va="top", ha="left", fontsize=7, color="0.2")
    return Line2D([], [], label="scheduled event (Scenario.events)", **_EVENT_STYLE)


def _time_marks(axes, runs, window, window_start) -> list:
    """What every time-series figure marks: the time before the metrics window (shaded)
    and the scheduled events; returns their legend proxies."""
    marks = [_shade_before_metrics(axes, runs, window, window_start), _mark_events(axes, runs, window)]
    return [m for m in marks if m is not None]


def _max_ticks(n):
    from matplotlib.ticker import MaxNLocator

    return MaxNLocator(nbins=n)


def _amplitude_order(values):
    """zorders: the widest trace at the back, the narrowest in front (none hides another)."""
    spread = [float(np.nanstd(v)) if np.size(v) else 0.0 for v in values]
    order = np.argsort(spread)[::-1]
    z = np.empty(len(values))
    z[order] = 2.0 + np.arange(len(values)) * 0.01
    return z


# ---- time series --------------------------------------------------------------------------

def plot_position(runs, labels: Sequence[str] | None = None, *, window=None, fig=None,
                  axes=None, reference: bool = True, window_start=None):
    """X, Y, Z [m] against time [s], the reference in black (thesis Figs 8.3-8.5).

    The reference drawn is the first run's (the presets share it); ``window=(t0, t1)``
    restricts the time axis [s]; the time before the metrics window (``window_start``,
    default the run's ``metrics_window_start``) is shaded.
    """
    runs, labels = _runs(runs, labels)
    fig, axes = _axes(fig, axes, 3, 3, 1, _FIGSIZE["position"])
    for k, ax in enumerate(axes):
        for i, (r, lab) in enumerate(zip(runs, labels)):
            t, m = _window(r, window)
            _trace(ax, t, np.asarray(r.position)[m, k], color=f"C{i}", lw=1.0, label=lab)
        if reference:
            t, m = _window(runs[0], window)
            _trace(ax, t, np.asarray(runs[0].reference_position)[m, k], label="reference",
                   **_REFERENCE)
        ax.set_ylabel(f"{_AXES[k]} [m]")
    marks = _time_marks(axes, runs, window, window_start)
    axes[-1].set_xlabel("time [s]")
    _figure_legend(fig, axes, marks)
    axes[0].set_title("position")
    return fig


def plot_position_error(runs, labels: Sequence[str] | None = None, *, window=None, fig=None,
                        axes=None, window_start=None):
    """Tracking errors e = reference - truth for X, Y, Z [m] against time [s]
    (thesis Fig 8.6), with each run's RMS per axis over the metrics window
    t >= window_start in the legend (default: the run's ``metrics_window_start``,
    the tables' window); the time before it is shaded."""
    runs, labels = _runs(runs, labels)
    fig, axes = _axes(fig, axes, 3, 3, 1, _FIGSIZE["position_error"])
    texts = []
    for r, lab in zip(runs, labels):
        m = _metrics(r, window_start)
        if m is None:
            texts.append(lab)
        else:
            rms = "/".join(f"{m['rms'][key]:.3g}" for key in "xyz")
            texts.append(f"{lab} (RMS X/Y/Z {rms} m)")
    for k, ax in enumerate(axes):
        for i, (r, text) in enumerate(zip(runs, texts)):
            t, m = _window(r, window)
            e = np.asarray(r.reference_position)[m, k] - np.asarray(r.position)[m, k]
            _trace(ax, t, e, color=f"C{i}", lw=1.0, label=text)
        ax.axhline(0.0, **_REFERENCE)
        ax.set_ylabel(f"e_{_AXES[k]} [m]")
    marks = _time_marks(axes, runs, window, window_start)
    axes[-1].set_xlabel("time [s]")
    _figure_legend(fig, axes, marks, ncols=1 if len(runs) > 1 else 2)
    axes[0].set_title("position error (reference - truth)")
    return fig


def plot_error_distribution(runs, labels: Sequence[str] | None = None, *, window_start=None,
                            fig=None, axes=None, bins: int = 60):
    """How the tracking error is distributed over the metrics window (t >= window_start,
    default the run's ``metrics_window_start``): histograms of e_X, e_Y, e_Z [m] (as
    densities, common bins) and the fraction of samples with |e| <= x (3-D error norm),
    each run's RMS and 95th percentile of |e| in the legend. For any reference; the
    tracking runs' counterpart of :func:`plot_hover_scatter`."""
    runs, labels = _runs(runs, labels)
    if axes is None:
        fig = _new_figure(fig, _FIGSIZE["error_distribution"])
        axes = list(fig.subplots(2, 2, squeeze=False).ravel())  # X, Y / Z, |e|
    else:
        axes = list(np.ravel(axes))
        if len(axes) != 4:
            raise ValueError(f"axes must hold 4 axes (got {len(axes)})")
        fig = axes[0].figure
    hist_axes, cdf_ax = axes[:3], axes[3]
    errors = []
    for r in runs:
        t = np.asarray(r.time)
        inside = t >= _window_start(r, window_start)
        errors.append(np.asarray(r.reference_position)[inside] - np.asarray(r.position)[inside])
    for k, ax in enumerate(hist_axes):
        values = [e[:, k] for e in errors if e.shape[0]]
        edges = (np.histogram_bin_edges(np.concatenate(values), bins=bins) if values else bins)
        for i, (e, lab) in enumerate(zip(errors, labels)):
            if e.shape[0]:
                # the first run widest: identical histograms still show both colours
                ax.hist(e[:, k], bins=edges, density=True, histtype="step",
                        lw=2.2 - 1.2 * i / max(len(runs) - 1, 1), color=f"C{i}", label=lab)
        ax.axvline(0.0, color="k", lw=0.8, ls="--")
        ax.xaxis.set_major_locator(_max_ticks(5))
        ax.set_xlabel(f"e_{_AXES[k]} [m]")
        ax.set_ylabel("density [1/m]")
    for i, (e, lab) in enumerate(zip(errors, labels)):
        if not e.shape[0]:
            start = _window_start(runs[i], window_start)
            cdf_ax.plot([], [], color=f"C{i}", label=f"{lab}: no samples at t >= {start:g} s")
            continue
        norm = np.sort(np.linalg.norm(e, axis=1))
        frac = np.arange(1, norm.size + 1) / norm.size
        p95 = float(np.quantile(norm, 0.95))
        rms = float(np.sqrt(np.mean(norm ** 2)))
        td, yd = minmax_decimate(frac, norm)  # monotone: decimation keeps the curve
        cdf_ax.plot(yd, td, color=f"C{i}", lw=2.2 - 1.2 * i / max(len(runs) - 1, 1),
                    label=f"{lab}: RMS |e| {rms:.3g} m, 95 % <= {p95:.3g} m")
        cdf_ax.plot([p95], [0.95], "o", color=f"C{i}", ms=4)
    cdf_ax.axhline(0.95, color="0.6", lw=0.8, ls=":")
    cdf_ax.set_xlabel("|e| (3-D) [m]")
    cdf_ax.set_ylabel("fraction of samples [-]")
    cdf_ax.set_ylim(0.0, 1.02)
    start = _window_start(runs[0], window_start)
    fig.suptitle(f"position error over the metrics window (t >= {start:g} s)")
    # the legend names the runs once (the histograms share the colours)
    _figure_legend(fig, [cdf_ax], ncols=1)
    return fig


def plot_trajectory_3d(runs, labels: Sequence[str] | None = None, *, fig=None, ax=None,
                       reference: bool = True):
    """The 3-D path [m], the reference in black (thesis Fig 8.7)."""
    runs, labels = _runs(runs, labels)
    if ax is None:
        fig = _new_figure(fig, _FIGSIZE["trajectory_3d"])
        ax = fig.add_subplot(projection="3d")
    fig = ax.figure

    def thin(p):  # a smooth path: every k-th point is enough for the pixels
        step = max(1, p.shape[0] // (2 * ENVELOPE_BINS))
        return p if step == 1 else np.vstack([p[::step], p[-1:]])

    for i, (r, lab) in enumerate(zip(runs, labels)):
        p = thin(np.asarray(r.position))
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color=f"C{i}", lw=1.0, label=lab)
    if reference:
        p = thin(np.asarray(runs[0].reference_position))
        ax.plot(p[:, 0], p[:, 1], p[:, 2], label="reference", **_REFERENCE)
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    ax.set_zlabel("Z [m]")
    ax.set_title("3-D trajectory")
    _figure_legend(fig, [ax])
    return fig


def _with_truth(ax, runs, labels, window, column, series, truth, scale=1.0,
                truth_label="reference"):
    """Each run's series; its own truth/reference in black (one run) or dashed in its colour."""
    for i, (r, lab) in enumerate(zip(runs, labels)):
        t, m = _window(r, window)
        _trace(ax, t, scale * np.asarray(getattr(r, series))[m, column], color=f"C{i}",
               lw=1.0, label=lab)
        ref = scale * np.asarray(getattr(r, truth))[m, column]
        if len(runs) == 1:
            _trace(ax, t, ref, label=truth_label, **_REFERENCE)
        else:
            _trace(ax, t, ref, color=f"C{i}", lw=0.8, ls="--", alpha=0.8,
                   label=f"{lab} {truth_label}")


def plot_attitude(runs, labels: Sequence[str] | None = None, *, window=None, fig=None,
                  axes=None, window_start=None):
    """Roll, pitch, yaw [deg] against time [s] with the (filtered) attitude reference
    (thesis Figs 8.8-8.10); the time before the metrics window is shaded."""
    runs, labels = _runs(runs, labels)
    fig, axes = _axes(fig, axes, 3, 3, 1, _FIGSIZE["attitude"])
    for k, ax in enumerate(axes):
        _with_truth(ax, runs, labels, window, k, "euler", "euler_reference",
                    scale=180.0 / np.pi)
        ax.set_ylabel(f"{_ANGLES[k]} [deg]")
    marks = _time_marks(axes, runs, window, window_start)
    axes[-1].set_xlabel("time [s]")
    _figure_legend(fig, axes, marks, ncols=2 if len(runs) > 1 else 3)
    axes[0].set_title("attitude")
    return fig


# ---- dense channels: the whole run beside a zoomed window ---------------------------------

def _zoom_window(runs, window, window_start, zoom):
    """The zoomed time window (t0, t1) or None: ``zoom`` as given; True / None: a
    ZOOM_SECONDS window centred in the metrics window when the plotted span is longer
    than 3 zooms; False: none."""
    if zoom is False:
        return None
    if zoom is not None and zoom is not True:
        t0, t1 = (float(v) for v in zoom)
        if not t1 > t0:
            raise ValueError(f"zoom ({zoom!r}) must be (t0, t1) with t1 > t0 [s]")
        return t0, t1
    t = np.asarray(runs[0].time)
    if t.size == 0:
        return None
    lo = t[0] if window is None else max(t[0], window[0])
    hi = t[-1] if window is None else min(t[-1], window[1])
    if hi - lo <= 3.0 * ZOOM_SECONDS and zoom is None:
        return None
    centre = 0.5 * (max(lo, _window_start(runs[0], window_start)) + hi)
    centre = min(max(centre, lo + 0.5 * ZOOM_SECONDS), hi - 0.5 * ZOOM_SECONDS)
    return centre - 0.5 * ZOOM_SECONDS, centre + 0.5 * ZOOM_SECONDS


#: A channel's zoom is cut to a fifth (0.2 s) when a periodic term of at most this
#: period [s] acts on it (eq 8.2: 1/15 s), so that it holds a few periods, drawn
#: wide enough to show their shape; slower channels keep the ZOOM_SECONDS window.
_FAST_PERIOD = 0.1


def _channel_zoom(zoom, period):
    """The zoom window of one channel: ``zoom``, or its middle fifth on a channel with a
    fast periodic term (period <= _FAST_PERIOD)."""
    if zoom is None or not 0.0 < period <= _FAST_PERIOD:
        return zoom
    return _shorter(zoom, 0.2)


def _shorter(zoom, fraction):
    centre, half = 0.5 * (zoom[0] + zoom[1]), 0.5 * fraction * (zoom[1] - zoom[0])
    return centre - half, centre + half


def _dense_axes(fig, axes, groups, rows, zoom, figsize):
    """Axes for channel groups (columns) of ``rows`` channels each, every channel with a
    zoom panel to the right of its whole-run panel when ``zoom``. Returns
    (fig, overview axes, zoom axes or [None, ...]) in channel order."""
    n = groups * rows
    if axes is not None:
        axes = list(np.ravel(axes))
        want = 2 * n if zoom is not None else n
        if len(axes) != want:
            raise ValueError(f"axes must hold {want} axes ({n} channels"
                             f"{', then their zoom panels' if zoom is not None else ''}; "
                             f"got {len(axes)})")
        return axes[0].figure, axes[:n], (axes[n:] if zoom is not None else [None] * n)
    fig = _new_figure(fig, figsize)
    cols = groups * (2 if zoom is not None else 1)
    ratios = [3.0, 1.3] * groups if zoom is not None else [1.0] * groups
    grid = fig.subplots(rows, cols, squeeze=False, gridspec_kw={"width_ratios": ratios})
    step = 2 if zoom is not None else 1
    overview = [grid[r, g * step] for g in range(groups) for r in range(rows)]
    zooms = ([grid[r, g * step + 1] for g in range(groups) for r in range(rows)]
             if zoom is not None else [None] * n)
    for ax in overview[1:]:
        ax.sharex(overview[0])
    for g in range(groups):
        for r in range(rows - 1):
            overview[g * rows + r].tick_params(labelbottom=False)
            if zoom is not None:
                zooms[g * rows + r].tick_params(labelbottom=False)
    return fig, overview, zooms


def minmax_envelope(t, y, bins: int = ENVELOPE_BINS):
    """Per block of samples (``bins`` blocks): the block's mid time, minimum and maximum.

    Returns
    -------
    (t_mid, lower, upper) : tuple of numpy.ndarray
        One value per block; a trace of at most ``2 * bins`` samples gives one block per
        sample (lower = upper = the sample).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.ndim != 1 or y.shape != t.shape:
        raise ValueError(f"t {t.shape} and y {y.shape} must be 1-D arrays of the same length")
    n = t.size
    if n <= 2 * bins:
        return t, y, y
    block = -(-n // int(bins))
    blocks = -(-n // block)
    pad = blocks * block - n
    grid = np.pad(y, (0, pad), mode="edge").reshape(blocks, block)
    times = np.pad(t, (0, pad), mode="edge").reshape(blocks, block)
    return 0.5 * (times[:, 0] + times[:, -1]), grid.min(axis=1), grid.max(axis=1)


def periodic_periods(scenario) -> np.ndarray:
    """Per channel (6,): the longest period [s] of the scenario's (or a run's scenario's)
    periodic disturbance terms acting on it (2 pi / the series' fundamental), 0 where
    none acts."""
    periodic = getattr(_scenario_of(scenario), "periodic", None)
    out = np.zeros(6)
    if periodic is None:
        return out
    gains = np.asarray(periodic.gains, dtype=float).reshape(6, -1)
    for j, series in enumerate(periodic.series):
        period = 2.0 * np.pi / series.fundamental
        acting = gains[:, j] != 0.0
        out[acting] = np.maximum(out[acting], period)
    return out


def _envelope_bins(span: float, period: float) -> int:
    """Blocks of a whole-run envelope band: _BAND_BINS while they resolve the channel's
    periodic disturbance (8 or more blocks per period: the waveform is drawn), else
    fewer, so that each block holds at least two periods. A block of the order of the
    period samples the waveform's peaks at a beat frequency and draws a moire pattern,
    not an envelope (the zoom panel shows the waveform)."""
    if not period > 0.0 or not span > 0.0:
        return _BAND_BINS
    if period >= 8.0 * span / _BAND_BINS:
        return _BAND_BINS
    return int(max(1, min(_BAND_BINS, span // (2.0 * period))))


def _span(runs, window) -> float:
    t = np.asarray(runs[0].time)
    if t.size < 2:
        return 0.0
    lo = t[0] if window is None else max(t[0], window[0])
    hi = t[-1] if window is None else min(t[-1], window[1])
    return float(hi - lo)


def _band(ax, t, y, color, label, zorder, alpha=0.3, bins=_BAND_BINS):
    """The trace as its min/max envelope: a translucent band with an opaque edge, so
    overlapping runs all stay visible (a smooth stretch is a thin line)."""
    from matplotlib.colors import to_rgba

    tm, lo, hi = minmax_envelope(t, y, bins)
    return ax.fill_between(tm, lo, hi, facecolor=to_rgba(color, alpha),
                           edgecolor=to_rgba(color, 0.85), lw=0.5, zorder=zorder, label=label)


def _same_truth(values, tolerance=0.02) -> bool:
    """True if the runs' true signals differ by less than ``tolerance`` of their range."""
    if len(values) < 2 or len({v.size for v in values}) > 1:
        return len(values) < 2
    stack = np.vstack(values)
    span = float(np.ptp(stack)) or 1.0
    return float(np.max(np.ptp(stack, axis=0))) <= tolerance * span


def _draw_dense(ax, zax, zoom, runs, labels, window, series, column, truth=None,
                truth_label="true", skip=(), bins=_BAND_BINS):
    """One dense channel. Whole run: each run's min/max envelope as a translucent band
    with an opaque edge, the true signal's as a grey band behind them. Zoom: raw samples,
    the widest run at the back and drawn widest; the true signal black dashed (one line
    when the runs' truths agree to 2 % of their range, else each run's in its colour)."""
    drawn = [i for i in range(len(runs)) if i not in skip]
    values = [np.asarray(getattr(runs[i], series))[_window(runs[i], window)[1], column]
              for i in drawn]
    z = _amplitude_order(values)
    widths = np.linspace(1.8, 0.9, len(drawn)) if len(drawn) > 1 else [1.0]
    order = np.argsort(z)
    width_of = {drawn[j]: widths[rank] for rank, j in enumerate(order)}
    if truth is not None:
        t, m = _window(runs[0], window)
        truths = [np.asarray(getattr(r, truth))[_window(r, window)[1], column] for r in runs]
        lo = np.min(np.vstack(truths), axis=0) if _same_length(truths) else truths[0]
        hi = np.max(np.vstack(truths), axis=0) if _same_length(truths) else truths[0]
        tm, lo_env, _ = minmax_envelope(t, lo, bins)
        _, _, hi_env = minmax_envelope(t, hi, bins)
        ax.fill_between(tm, lo_env, hi_env, facecolor="0.72", edgecolor="0.45", lw=0.6,
                        zorder=1.5, label=f"{truth_label} (every run)" if len(runs) > 1
                        else truth_label)
    for j, i in enumerate(drawn):
        t, m = _window(runs[i], window)
        _band(ax, t, values[j], f"C{i}", labels[i], z[j], bins=bins)
    if zax is None:
        return
    for j, i in enumerate(drawn):
        t, m = _window(runs[i], zoom)
        zax.plot(t, np.asarray(getattr(runs[i], series))[m, column], color=f"C{i}",
                 lw=width_of[i], alpha=0.85, zorder=z[j], label=labels[i])
    if truth is None:
        return
    zoomed = [(r, *_window(r, zoom)) for r in runs]
    ztruths = [np.asarray(getattr(r, truth))[m, column] for r, _, m in zoomed]
    if _same_truth(ztruths):
        zax.plot(zoomed[0][1], ztruths[0], color="k", lw=0.9, ls="--", zorder=3,
                 label=truth_label)
    else:
        for i, ((r, t, m), y) in enumerate(zip(zoomed, ztruths)):
            zax.plot(t, y, color=f"C{i}", lw=0.8, ls="--", zorder=3,
                     label=f"{labels[i]} {truth_label}")


def _same_length(values) -> bool:
    return len({np.size(v) for v in values}) == 1


def _no_observer_note(ax, names, which):
    """Say in the panel that some runs have no observer on this channel (so nothing of
    theirs is drawn), rather than a flat zero line."""
    text = (f"no {which} DOB: nothing fed forward" if names is None
            else f"no {which} DOB in {', '.join(names)}")
    ax.text(0.01, 0.97, text, transform=ax.transAxes, ha="left", va="top",
            fontsize="x-small", color="0.2", zorder=10,
            bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="0.7", alpha=0.8))


def _without_observer(run, slot) -> bool:
    """True if the run's scenario has no observer on this DOB slot (mode 'none')."""
    scenario = getattr(run, "scenario", None)
    if scenario is None:
        return False
    return getattr(scenario, slot).mode.name == "none"


def plot_disturbance(runs, labels: Sequence[str] | None = None, *, window=None, zoom=None,
                     window_start=None, fig=None, axes=None):
    """True lumped disturbance and what the control laws fed forward (the DOB estimate),
    per channel: D_X, D_Y, D_Z [m/s^2] (left), D_phi, D_theta, D_psi [rad/s^2] (right)
    (thesis Figs 8.11-8.13).

    Beside each whole-run panel (min/max envelopes) a zoom panel shows raw samples of
    ``zoom=(t0, t1)`` [s] (default: 1 s in the middle of the metrics window when more than
    3 s are plotted; a channel with a fast periodic term, as the attitude channels under
    eq 8.2 (15 Hz and multiples up to 75 Hz), gets its middle fifth; ``zoom=False``:
    none). A run without an observer on a channel
    (DOB mode 'none', e.g. the chapter 6 stack's attitude channels) has nothing fed
    forward there: no estimate is drawn and the panel says so.

    ``axes``: 6 axes (channel order), or 12 with a zoom (the 6 whole-run panels, then
    their 6 zoom panels).
    """
    runs, labels = _runs(runs, labels)
    zoom = _zoom_window(runs, window, window_start, zoom if axes is None or zoom is not None
                        else False)
    fig, overview, zooms = _dense_axes(fig, axes, 2, 3, zoom, _FIGSIZE["disturbance"] if zoom
                                       else (11.0, 7.5))
    periods = np.max([periodic_periods(r) for r in runs], axis=0)
    span = _span(runs, window)
    for k in range(6):
        slot, which = ("position_dob", "position") if k < 3 else ("attitude_dob", "attitude")
        missing = [i for i, r in enumerate(runs) if _without_observer(r, slot)]
        zwin = _channel_zoom(zoom, periods[k])
        _draw_dense(overview[k], zooms[k], zwin, runs, labels, window, "disturbance_estimate",
                    k, truth="disturbance", truth_label="true", skip=missing,
                    bins=_envelope_bins(span, periods[k]))
        if missing:
            names = None if len(missing) == len(runs) else [labels[i] for i in missing]
            _no_observer_note(overview[k], names, which)
        unit = f"{_DISTURBANCE_NAMES[k]} [{_DISTURBANCE_UNITS[k]}]"
        overview[k].set_ylabel(unit)
        if zooms[k] is not None:
            zooms[k].set_xlim(*zwin)
            zooms[k].set_ylabel(unit)
    marks = _time_marks(overview, runs, window, window_start)
    for k in (2, 5):
        overview[k].set_xlabel("time [s]")
        if zooms[k] is not None:
            zooms[k].set_xlabel("time [s] (zoom)")
    panels = overview + [z for z in zooms if z is not None]
    # one run: label the estimate as such
    if len(runs) == 1:
        for ax in panels:
            for artist in list(ax.lines) + list(ax.collections):
                if artist.get_label() == labels[0]:
                    artist.set_label(f"{labels[0]} estimate")
    _figure_legend(fig, panels, marks, ncols=3)
    overview[0].set_title("position channels: true vs fed forward (DOB estimate)")
    none_attitude = all(_without_observer(r, "attitude_dob") for r in runs)
    overview[3].set_title("attitude channels" + (": no attitude DOB, true only"
                                                 if none_attitude else ""))
    if zoom is not None:
        zooms[0].set_title(f"zoom {zoom[0]:.2f}-{zoom[1]:.2f} s")
        z3 = _channel_zoom(zoom, periods[3])
        zooms[3].set_title(f"zoom {z3[0]:.2f}-{z3[1]:.2f} s")
    return fig


def plot_controls(runs, labels: Sequence[str] | None = None, *, window=None, zoom=None,
                  window_start=None, fig=None, axes=None):
    """Realised control efforts U1 [N], U2..U4 [N m] against time [s] (thesis Fig 8.14),
    the whole run (min/max envelopes) beside a zoom of raw samples (``zoom=(t0, t1)``;
    default 1 s in the middle of the metrics window when more than 3 s are plotted;
    ``zoom=False``: none). ``axes``: 4 axes, or 8 with a zoom (whole-run, then zoom)."""
    runs, labels = _runs(runs, labels)
    zoom = _zoom_window(runs, window, window_start, zoom if axes is None or zoom is not None
                        else False)
    fig, overview, zooms = _dense_axes(fig, axes, 1, 4, zoom, _FIGSIZE["controls"] if zoom
                                       else (8.0, 8.0))
    # U1 answers the Z channel's disturbance, U2..U4 the attitude channels'
    periods = np.max([periodic_periods(r) for r in runs], axis=0)
    span = _span(runs, window)
    for k in range(4):
        _draw_dense(overview[k], zooms[k], zoom, runs, labels, window, "controls", k,
                    bins=_envelope_bins(span, periods[2 + k]))
        name, unit = _CONTROLS[k]
        overview[k].set_ylabel(f"{name} [{unit}]")
        if zooms[k] is not None:
            zooms[k].set_xlim(*zoom)
            zooms[k].set_ylabel(f"{name} [{unit}]")
    marks = _time_marks(overview, runs, window, window_start)
    overview[-1].set_xlabel("time [s]")
    if zooms[-1] is not None:
        zooms[-1].set_xlabel("time [s] (zoom)")
        zooms[0].set_title(f"zoom {zoom[0]:.2f}-{zoom[1]:.2f} s")
    _figure_legend(fig, overview + [z for z in zooms if z is not None],
                   marks)
    overview[0].set_title("control efforts (realised)")
    return fig


def plot_rotor_thrust(runs, labels: Sequence[str] | None = None, *, window=None, fig=None,
                      axes=None, window_start=None, average: float | None = None):
    """The true thrust of each rotor [N] against time [s] (``log.rotor_thrust``:
    efficiency b omega^2, so a motor fault shows where it happens, unlike the commanded
    speeds), with the scheduled events (Scenario.events) marked. ``average`` [s]: draw the
    trailing mean over that long instead of every sample (the chapter 7 presets' rotors
    chatter between their limits, which hides a thrust level). ``axes``: 4 axes."""
    runs, labels = _runs(runs, labels)
    if average is not None and not average > 0:
        raise ValueError(f"plot_rotor_thrust average ({average!r}) must be > 0 [s]")
    fig, axes = _axes(fig, axes, 4, 4, 1, _FIGSIZE["rotor_thrust"])
    for k, ax in enumerate(axes):
        for i, (r, lab) in enumerate(zip(runs, labels)):
            t, m = _window(r, window)
            y = np.asarray(r.rotor_thrust)[:, k]
            if average is not None:
                dt = float(np.asarray(r.time)[1] - np.asarray(r.time)[0]) if len(r.time) > 1 else 1.0
                n = max(1, int(round(average / dt)))
                c = np.concatenate([[0.0], np.cumsum(y)])
                idx = np.arange(y.size)
                lo = np.maximum(0, idx + 1 - n)
                y = (c[idx + 1] - c[lo]) / (idx + 1 - lo)
            _trace(ax, t, y[m], color=f"C{i}", lw=1.0, label=lab)
        ax.set_ylabel(f"T{k} [N]" if average is None else f"T{k} [N], {average:g} s mean")
    marks = _time_marks(axes, runs, window, window_start)
    axes[-1].set_xlabel("time [s]")
    _figure_legend(fig, axes, marks)
    axes[0].set_title("rotor thrust (true: efficiency x b omega^2)")
    return fig


def plot_fundamental(runs, labels: Sequence[str] | None = None, *, window=None, fig=None,
                     ax=None, window_start=None):
    """The periodic disturbance's true fundamental w0 [rad/s] (``log.fundamental_true``,
    black) and each tracking run's estimate (``log.fundamental_estimate``; dotted where it
    was not trusted and the classical DOB's estimate flew, status bit 8 clear) against
    time [s]. Runs without tracking show the truth only."""
    runs, labels = _runs(runs, labels)
    if ax is None:
        fig = _new_figure(fig, _FIGSIZE["fundamental"])
        ax = fig.add_subplot(1, 1, 1)
    fig = ax.figure
    t, m = _window(runs[0], window)
    _trace(ax, t, np.asarray(runs[0].fundamental_true)[m], label="true w0", **_REFERENCE)
    for i, (r, lab) in enumerate(zip(runs, labels)):
        t, m = _window(r, window)
        est = np.asarray(r.fundamental_estimate)[m]
        if not np.isfinite(est).any():
            continue
        locked = (np.asarray(r.status)[m] & 8) != 0
        trusted = np.where(locked, est, np.nan)
        _trace(ax, t, trusted, color=f"C{i}", lw=1.2, label=f"{lab}: estimate (fed forward)")
        ax.plot(t, np.where(locked, np.nan, est), color=f"C{i}", lw=0.8, ls=":",
                label=f"{lab}: estimate (not trusted)")
    marks = _time_marks([ax], runs, window, window_start)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("fundamental w0 [rad/s]")
    ax.set_title("periodic disturbance: true fundamental and its estimate")
    handles, names = ax.get_legend_handles_labels()
    ax.legend(handles + marks, names + [h.get_label() for h in marks], fontsize=8, loc="best")
    return fig


# ---- the injected disturbance (thesis Figs 8.1, 8.2, 8.22, 8.23, 8.38, 8.39) ---------------

def _scenario_of(source):
    """The scenario of a run, or the scenario itself."""
    return getattr(source, "scenario", source)


def injected_disturbance(source, every: int = 1) -> dict:
    """What the scenario's environment injects into the dynamics, apart from the lumped
    disturbance the observers see (which adds the drag of the vehicle's own motion, the
    mass and inertia error and the coupling terms).

    Two parts, as accelerations on the six channels of eq 3.26 (D_X, D_Y, D_Z [m/s^2]
    world; D_phi, D_theta, D_psi [rad/s^2] body):

    - ``periodic``: the scenario's periodic disturbance D(t) (eq 8.1 on the position
      channels, eq 8.2 on the attitude channels in the section 8.2 presets; none in
      ``helix_af``), evaluated exactly (``PeriodicDisturbance.evaluate_series``);
    - ``wind``: the air's part of the aerodynamic force and torque: the wind field the run
      flies in (mean wind plus Dryden gusts, regenerated from the scenario's wind and
      seed exactly as the closed loop draws it) acting on the true plant held level at
      the reference yaw. The drag is linear in the air's velocity, so this is the drag
      force and centre-of-pressure torque of the air alone; the vehicle's own motion
      (the -linear_drag v part) is left out, as it is not injected.

    The air's part is computed by the C++ plant (``Quadrotor.external_accelerations``)
    as a 6 x 3 matrix applied to the wind velocity (the model is linear in it, which
    :func:`injected_disturbance` relies on; tests check it against direct calls). When
    the wind field carries rotational gusts (an ``angular_velocity`` and ``rotational``
    on ``WindField``, a ``wind_angular_velocity`` / ``hub_drag`` on ``PlantInput``),
    their torque on the vehicle at rest is added the same way.

    Parameters
    ----------
    source : Scenario or RunResult
        The scenario (a run's: ``run.scenario``).
    every : int
        Keep every ``every``-th control step (1: all).

    Returns
    -------
    dict
        ``time`` (n,) [s]; ``periodic``, ``wind``, ``total`` (n, 6); ``wind_velocity``
        (n, 3) [m/s] world; ``rotational`` (bool: rotational gusts included);
        ``periods`` (6,): :func:`periodic_periods`.
    """
    from . import _core

    scenario = _scenario_of(source)
    if int(every) != every or every < 1:
        raise ValueError(f"every ({every!r}) must be an integer >= 1")
    every = int(every)
    dt, steps = float(scenario.dt), int(scenario.steps())
    kept = np.arange(0, steps, every)
    t = kept * dt
    if scenario.periodic.needs_rotor_speed():
        raise ValueError("injected_disturbance: the scenario's periodic disturbance is locked to the "
                         "rotor speeds (FundamentalSchedule.rotor_locked), which only a flight "
                         "knows; plot the run's log.disturbance instead")
    periodic = np.asarray(scenario.periodic.evaluate_series(t), dtype=float).reshape(-1, 6)

    field = _core.WindField(scenario.wind, dt, scenario.seed)
    plant = _core.Quadrotor(scenario.parameter_error.apply(scenario.nominal))
    state = plant.hover_state(np.zeros(3), scenario.position_control.yaw_reference)
    probe = _core.PlantInput()
    rotational = bool(getattr(field, "rotational", False)) and hasattr(
        probe, "wind_angular_velocity")

    def response(velocity=np.zeros(3), angular=np.zeros(3)):
        inp = _core.PlantInput()
        inp.wind_velocity = velocity
        if rotational:
            inp.wind_angular_velocity = angular
            inp.hub_drag = True
        return np.asarray(plant.external_accelerations(state, inp), dtype=float)

    basis = np.eye(3)
    linear = np.column_stack([response(velocity=e) for e in basis])  # (6, 3)
    if rotational:
        velocity = np.empty((steps, 3))
        angular = np.empty((steps, 3))
        for k in range(steps):  # the angular velocity is read after each step
            velocity[k] = field.step()
            angular[k] = field.angular_velocity
        rotation = np.column_stack([response(angular=e) for e in basis])
        wind = velocity[kept] @ linear.T + angular[kept] @ rotation.T
        velocity = velocity[kept]
    else:
        velocity = np.asarray(field.generate(steps), dtype=float)[kept]
        wind = velocity @ linear.T
    return {"time": t, "periodic": periodic, "wind": wind, "total": periodic + wind,
            "wind_velocity": velocity, "rotational": rotational,
            "periods": periodic_periods(scenario)}


def plot_injected_disturbance(source, channels: str = "position", *, zoom=None, fig=None,
                              axes=None):
    """The disturbance injected on the position (``channels='position'``: D_X, D_Y, D_Z
    [m/s^2], thesis Figs 8.1, 8.22, 8.38) or attitude channels (``'attitude'``: D_phi,
    D_theta, D_psi [rad/s^2], Figs 8.2, 8.23, 8.39) against time [s]: the periodic term
    and the wind's part (see :func:`injected_disturbance`) and their sum.

    ``source``: a scenario, a run (its scenario) or the dict of
    :func:`injected_disturbance`. Beside each whole-run panel (the sum as a translucent
    min/max band, the wind's part as a line) a zoom panel shows raw samples of
    ``zoom=(t0, t1)`` [s]: by default ZOOM_SECONDS in the middle of the run (eq 8.1's
    fundamental, 15 rad/s, has a 0.42 s period), a fifth of it where a fast periodic
    term acts, as eq 8.2 on the attitude channels (15 Hz and its multiples up to 75 Hz:
    a 0.2 s window holds three periods of the fundamental); ``zoom=False``: none.
    ``axes``: 3 axes (no zoom unless ``zoom`` is given), or 6 with a zoom (the whole-run
    panels, then the zooms).
    """
    if channels not in ("position", "attitude"):
        raise ValueError(f"channels ({channels!r}) must be 'position' or 'attitude'")
    data = source if isinstance(source, Mapping) else injected_disturbance(source)
    t = np.asarray(data["time"])
    if t.size < 2:
        raise ValueError("the injected disturbance holds fewer than 2 samples: nothing to plot")
    first = 0 if channels == "position" else 3
    periods = np.asarray(data.get("periods", np.zeros(6)), dtype=float)
    if zoom is None and axes is not None:
        zoom = False  # axes given: a zoom only when asked for (then 6 axes)
    if zoom is None or zoom is True:
        fast = any(0.0 < p <= _FAST_PERIOD for p in periods[first:first + 3])
        span = 0.2 * ZOOM_SECONDS if fast else ZOOM_SECONDS
        if t[-1] - t[0] <= 3.0 * span:
            zoom = None if zoom is None else (t[0], t[-1])
        else:
            centre = 0.5 * (t[0] + t[-1])
            zoom = (centre - 0.5 * span, centre + 0.5 * span)
    elif zoom is not False:
        zoom = tuple(float(v) for v in zoom)
        if not zoom[1] > zoom[0]:
            raise ValueError(f"zoom ({zoom!r}) must be (t0, t1) with t1 > t0 [s]")
    else:
        zoom = None
    fig, overview, zooms = _dense_axes(fig, axes, 1, 3, zoom, _FIGSIZE["injected_" + channels]
                                       if zoom else (8.0, 7.5))
    periodic, wind, total = (np.asarray(data[k])[:, first:first + 3]
                             for k in ("periodic", "wind", "total"))
    names = "eq 8.1" if channels == "position" else "eq 8.2"
    for k in range(3):
        ax = overview[k]
        _band(ax, t, total[:, k], "C0", "total injected: whole-run min/max", 2.0,
              bins=_envelope_bins(float(t[-1] - t[0]), float(periods[first + k])))
        _trace(ax, t, wind[:, k], color="C1", lw=1.0, zorder=3, label="wind's part")
        unit = f"{_DISTURBANCE_NAMES[first + k]} [{_DISTURBANCE_UNITS[first + k]}]"
        ax.set_ylabel(unit)
        quiet = []
        if not np.any(periodic[:, k]):
            quiet.append("no periodic term")
        if not np.any(wind[:, k]):
            quiet.append("no wind on this channel")
        if quiet:
            ax.text(0.01, 0.97, "; ".join(quiet), transform=ax.transAxes, ha="left",
                    va="top", fontsize="x-small", color="0.2", zorder=10,
                    bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="0.7", alpha=0.8))
        zax = zooms[k]
        if zax is None:
            continue
        inside = (t >= zoom[0]) & (t <= zoom[1])
        if np.any(periodic[:, k]):
            zax.plot(t[inside], periodic[inside, k], color="C0", lw=0.9, alpha=0.8,
                     label=f"periodic ({names})")
        zax.plot(t[inside], wind[inside, k], color="C1", lw=1.2, label="wind's part")
        zax.plot(t[inside], total[inside, k], color="k", lw=1.0, ls="--",
                 label="total injected (periodic + wind)")
        zax.set_xlim(*zoom)
        zax.set_ylabel(unit)
    overview[-1].set_xlabel("time [s]")
    if zooms[-1] is not None:
        zooms[-1].set_xlabel("time [s] (zoom)")
        zooms[0].set_title(f"zoom {zoom[0]:.2f}-{zoom[1]:.2f} s (raw samples)")
    rotational = " + rotational gusts" if data.get("rotational") else ""
    wind_text = f"wind (mean + Dryden{rotational}, vehicle at rest)"
    overview[0].set_title(f"injected, {channels} channels: " + (
        f"periodic ({names}) + {wind_text}" if np.any(periodic)
        else f"{wind_text} only, no periodic term"), fontsize="medium")
    _figure_legend(fig, overview + [z for z in zooms if z is not None])
    return fig


# ---- hover only ---------------------------------------------------------------------------

def _inside_support_octagon(pts: np.ndarray) -> np.ndarray:
    """Points strictly inside the polygon of the extreme points in 8 directions (they lie
    on the hull, in counter-clockwise order): such points cannot be hull vertices, so the
    hull loop need not look at them (Akl-Toussaint)."""
    angles = np.arange(8) * (np.pi / 4)
    support = np.argmax(pts @ np.vstack([np.cos(angles), np.sin(angles)]), axis=0)
    ring = [k for i, k in enumerate(support) if i == 0 or k != support[i - 1]]
    if len(ring) > 1 and ring[-1] == ring[0]:
        ring.pop()
    if len(ring) < 3:
        return np.zeros(len(pts), dtype=bool)
    inside = np.ones(len(pts), dtype=bool)
    for a, b in zip(ring, ring[1:] + ring[:1]):
        ex, ey = pts[b] - pts[a]
        inside &= ex * (pts[:, 1] - pts[a, 1]) - ey * (pts[:, 0] - pts[a, 0]) > 0
    return inside


def _hull(points: np.ndarray) -> np.ndarray:
    """Vertices of the convex hull of 2-D points, closed (first vertex repeated), by
    Andrew's monotone chain; what the metrics' xy_hull_area measures."""
    pts = np.asarray(points, dtype=float)
    if len(pts) > 64:
        pts = pts[~_inside_support_octagon(pts)]
    pts = np.unique(pts, axis=0)
    if len(pts) < 3:
        return np.vstack([pts, pts[:1]])

    def half(seq):
        chain = []
        for p in seq:
            while len(chain) >= 2:
                (ax_, ay), (bx, by) = chain[-2], chain[-1]
                if (bx - ax_) * (p[1] - ay) - (by - ay) * (p[0] - ax_) <= 0:
                    chain.pop()
                else:
                    break
            chain.append(tuple(p))
        return chain

    lower, upper = half(pts), half(pts[::-1])
    ring = lower[:-1] + upper[:-1]
    return np.array(ring + ring[:1])


#: chi^2 quantile of 2 degrees of freedom at 95 % (-2 ln 0.05): the covariance ellipse
#: (p - mean)' Cov^-1 (p - mean) <= CHI2_2DOF_95 holds 95 % of a Gaussian track; its area
#: is pi * CHI2_2DOF_95 * sqrt(det Cov) (the metrics' ``xy_ellipse_area``).
CHI2_2DOF_95 = 5.991464547107979


def covariance_ellipse(points, points_on_outline: int = 181) -> tuple[np.ndarray, float]:
    """The 95 % covariance ellipse of 2-D points: its closed outline (k, 2) and its area
    pi * CHI2_2DOF_95 * sqrt(det Cov) [the points' unit squared], the definition of the
    metrics' ``xy_ellipse_area`` (Cov: the sample covariance, divided by n - 1)."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2:
        raise ValueError(f"points (shape {pts.shape}) must be an (n >= 2, 2) array")
    centre = pts.mean(axis=0)
    cov = np.cov(pts, rowvar=False)
    values, vectors = np.linalg.eigh(cov)
    radii = np.sqrt(CHI2_2DOF_95 * np.clip(values, 0.0, None))
    angle = np.linspace(0.0, 2.0 * np.pi, points_on_outline)
    outline = centre + (np.column_stack([np.cos(angle), np.sin(angle)]) * radii) @ vectors.T
    area = float(np.pi * CHI2_2DOF_95 * np.sqrt(max(np.linalg.det(cov), 0.0)))
    return outline, area


def plot_hover_scatter(runs, labels: Sequence[str] | None = None, *, window_start=None,
                       thesis_areas: Mapping[str, float] | None = None, fig=None, ax=None):
    """X-Y positions [m] over the metrics window (t >= window_start; default the run's
    ``metrics_window_start``) with each run's convex hull (solid) and 95 % covariance
    ellipse (dashed, :func:`covariance_ellipse`) drawn and both areas (the metrics'
    ``xy_hull_area`` and ``xy_ellipse_area``) in the legend, the reference point in
    black. ``thesis_areas``: label -> the area the thesis quotes for that variant [m^2]
    (sections 8.2.1.1-8.2.1.2 give it without a definition), added to its legend entry.

    Hover runs only (reference kind ``'hover'``): the area a tracking run sweeps says
    nothing about how well it tracks, so a tracking run is refused with ValueError (use
    :func:`plot_position_error` / :func:`plot_error_distribution`)."""
    from matplotlib.lines import Line2D

    runs, labels = _runs(runs, labels)
    for r, lab in zip(runs, labels):
        kind = reference_kind(r)
        if kind != "hover":
            raise ValueError(
                f"plot_hover_scatter draws hover runs only (reference kind 'hover'); run "
                f"{lab!r} has reference kind {kind!r}: use plot_position_error or "
                "plot_error_distribution for tracking runs")
    if ax is None:
        fig = _new_figure(fig, _FIGSIZE["hover_scatter"])
        ax = fig.add_subplot()
    fig = ax.figure
    handles = []
    for i, (r, lab) in enumerate(zip(runs, labels)):
        start = _window_start(r, window_start)
        t = np.asarray(r.time)
        p = np.asarray(r.position)[t >= start, :2]
        m = _metrics(r, start)
        log = getattr(r, "log", r)
        if m is not None:
            text = (f"{lab}: hull area {m['xy_hull_area']:.3g} m^2, 95 % ellipse "
                    f"{m['xy_ellipse_area']:.3g} m^2")
            if thesis_areas and lab in thesis_areas:
                text += f" (thesis: about {thesis_areas[lab]:g} m^2)"
        elif log.diverged:
            text = f"{lab}: diverged at t = {log.divergence_time:.2f} s"
        else:
            text = f"{lab}: no samples at t >= {start:g} s"
        if p.shape[0]:
            # the track is smooth: a few thousand of its points draw it as well as all of
            # them; the hull outline is that of every sample
            step = max(1, p.shape[0] // 4000)
            track = np.vstack([p[::step], p[-1:]])
            ax.plot(track[:, 0], track[:, 1], "-", lw=0.7, color=f"C{i}", alpha=0.55,
                    zorder=2)
            hull = _hull(p)
            ax.plot(hull[:, 0], hull[:, 1], color=f"C{i}", lw=1.2, zorder=3, gid="hull")
            if p.shape[0] >= 2:
                outline, _ = covariance_ellipse(p)
                ax.plot(outline[:, 0], outline[:, 1], color=f"C{i}", lw=1.2, ls="--",
                        zorder=3, gid="ellipse")
        handles.append(Line2D([], [], ls="-", marker="o", ms=5, lw=1.2, color=f"C{i}",
                              label=text))
    ref = np.asarray(runs[0].reference_position)
    t0 = np.asarray(runs[0].time) >= _window_start(runs[0], window_start)
    if np.any(t0):
        ax.plot(ref[t0, 0][:1], ref[t0, 1][:1], "+", color="k", ms=12, mew=2, zorder=4)
    handles.append(Line2D([], [], ls="", marker="+", ms=10, mew=2, color="k",
                          label="reference"))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    start = _window_start(runs[0], window_start)
    ax.set_title(f"hover X-Y track, t >= {start:g} s: convex hull (solid), 95 % "
                 "covariance ellipse (dashed)", fontsize="medium")
    # legend proxies (the dots are too small to show in a legend), below the axes
    _bottom_legend(fig, handles, [h.get_label() for h in handles], 1)
    return fig


# ---- all at once --------------------------------------------------------------------------

_PLOTS = {"position": plot_position, "position_error": plot_position_error,
          "error_distribution": plot_error_distribution,
          "trajectory_3d": plot_trajectory_3d, "attitude": plot_attitude,
          "disturbance": plot_disturbance, "controls": plot_controls,
          "hover_scatter": plot_hover_scatter}

#: Every figure save_all can draw, in the order it draws them.
FIGURE_NAMES = tuple(_PLOTS)

_FIGSIZE = {"position": (8.0, 7.5), "position_error": (8.0, 7.5),
            "error_distribution": (9.0, 7.5), "trajectory_3d": (7.0, 6.5),
            "attitude": (8.0, 7.5), "disturbance": (15.0, 8.5), "controls": (11.0, 9.0),
            "hover_scatter": (7.0, 7.5), "injected_position": (11.0, 7.5),
            "injected_attitude": (11.0, 7.5), "rotor_thrust": (8.0, 8.5),
            "fundamental": (8.0, 4.5)}

# save_all's margins [in] where the defaults of _fixed_layout do not fit
_MARGINS = {"error_distribution": {"hgap": 0.75, "wgap": 0.95, "top": 0.55},
            "trajectory_3d": {"left": 0.3, "right": 0.3, "xlabel": 0.2},
            "hover_scatter": {"left": 0.9, "xlabel": 0.6},
            "disturbance": {"wgap": 0.95, "hgap": 0.25},
            "injected_position": {"wgap": 0.95, "hgap": 0.25},
            "injected_attitude": {"wgap": 0.95, "hgap": 0.25},
            "controls": {"wgap": 0.95, "hgap": 0.25}}

#: What each figure applies to: hover runs only, tracking runs only, or any.
_APPLIES = {"hover_scatter": "hover", "error_distribution": "tracking"}


def figure_names(runs) -> list[str]:
    """The figures :func:`save_all` draws for these runs, by their reference kind:
    hover runs get the X-Y track and its hull area (``hover_scatter``); tracking runs
    (or a mix) get the error distribution (``error_distribution``) instead."""
    runs, _ = _runs(runs, None)
    hover = all(reference_kind(r) == "hover" for r in runs)
    return [n for n in FIGURE_NAMES
            if _APPLIES.get(n) is None or _APPLIES[n] == ("hover" if hover else "tracking")]


def save_all(runs, directory, labels: Sequence[str] | None = None, *, prefix: str = "",
             dpi: int = 120, which: Iterable[str] | None = None,
             options: Mapping[str, dict] | None = None) -> list[Path]:
    """Draw the figures of this module that apply to ``runs`` and write
    ``<prefix><name>.png`` into ``directory`` (created if missing); returns the paths
    written, in the order of :data:`FIGURE_NAMES`.

    Which figures: :func:`figure_names` (chosen by the runs' reference kind: hover runs
    get ``hover_scatter``, tracking runs ``error_distribution``); ``which`` selects a
    subset by name, and naming a figure that does not apply (``hover_scatter`` for a
    tracking run) raises ValueError. ``options``: figure name -> keyword arguments of
    its ``plot_*`` function (e.g. ``{"hover_scatter": {"thesis_areas": {...}}}``). The
    figures are not registered with pyplot (nothing is shown, nothing stays open).
    """
    from matplotlib.figure import Figure

    runs, labels = _runs(runs, labels)
    applicable = figure_names(runs)
    chosen = applicable if which is None else list(which)
    unknown = [n for n in chosen if n not in FIGURE_NAMES]
    if unknown:
        raise ValueError(f"which ({unknown!r}) must name figures among "
                         f"{', '.join(FIGURE_NAMES)}")
    options = dict(options or {})
    stray = [n for n in options if n not in FIGURE_NAMES]
    if stray:
        raise ValueError(f"options ({stray!r}) must name figures among {', '.join(FIGURE_NAMES)}")
    refused = [n for n in chosen if n not in applicable]
    if refused:
        kinds = sorted({reference_kind(r) for r in runs})
        raise ValueError(f"which ({refused!r}) names figures that do not apply to runs of "
                         f"reference kind {', '.join(kinds)}; these do: "
                         f"{', '.join(applicable)}")
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for name in FIGURE_NAMES:
        if name not in chosen:
            continue
        # no layout engine: fixed margins (one drawing pass instead of two)
        fig = Figure(figsize=_FIGSIZE[name])
        _PLOTS[name](runs, labels, fig=fig, **options.get(name, {}))
        paths.append(save_figure(fig, directory / f"{prefix}{name}.png", name, dpi))
    return paths


def save_figure(fig, path, name: str | None = None, dpi: int = 120) -> Path:
    """Write a figure drawn without a layout engine (into ``Figure(figsize=...)``) as a
    PNG with the fixed margins :func:`save_all` gives the figure ``name`` (one of
    :data:`FIGURE_NAMES` or :data:`INJECTED_FIGURE_NAMES`; None: the defaults)."""
    _fixed_layout(fig, **_MARGINS.get(name, {}))
    fig.savefig(path, dpi=dpi)
    return Path(path)


#: The figures :func:`save_injected` draws, in order: the injected disturbance on the
#: position channels, then on the attitude channels.
INJECTED_FIGURE_NAMES = ("injected_position", "injected_attitude")


def save_injected(source, directory, *, prefix: str = "", dpi: int = 120) -> list[Path]:
    """Draw the injected disturbance of a scenario (or a run's) on the position and the
    attitude channels (:func:`plot_injected_disturbance`) and write
    ``<prefix>injected_position.png`` and ``<prefix>injected_attitude.png`` into
    ``directory`` (created); returns the paths. Not registered with pyplot."""
    from matplotlib.figure import Figure

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    data = injected_disturbance(source)
    paths = []
    for name in INJECTED_FIGURE_NAMES:
        fig = Figure(figsize=_FIGSIZE[name])
        plot_injected_disturbance(data, name.split("_", 1)[1], fig=fig)
        paths.append(save_figure(fig, directory / f"{prefix}{name}.png", name, dpi))
    return paths
