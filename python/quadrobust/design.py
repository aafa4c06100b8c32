"""Frequency-domain design of a DOB Q filter (thesis chapter 4): what it rejects,
what noise it passes, how much model error it tolerates, and python-control interop.

The transfers of a DOB loop with plant G, nominal model G_n and Q filter Q
(thesis eq 4.2-4.4, D an input disturbance, zeta sensor noise on y)::

    G_Dy    = G G_n (1 - Q) / (Q (G - G_n) + G_n)        (4.2)  disturbance -> y
    G_uy    = G G_n / (Q (G - G_n) + G_n)                (4.3)  input -> y
    G_zeta  = G Q / (Q (G - G_n) + G_n)                  (4.4)  noise -> y

With a multiplicative model error, G = G_n (1 + Delta), the denominator is
G_n (1 + Q Delta), so::

    G_Dy    = G (1 - Q) / (1 + Q Delta)
    G_zeta  = (1 + Delta) Q / (1 + Q Delta)

Without model error (Delta = 0) the disturbance reaches y through G (1 - Q), so
|1 - Q| is the fraction of the disturbance the DOB leaves (the "sensitivity"), and
the noise transfer is Q itself: whatever Q passes of the disturbance band it also
passes of the sensor noise. The inner loop 1 / (1 + Q Delta) is stable for every
stable Delta with max_w |Q(jw) Delta(jw)| < 1 (small-gain theorem), the quantity
:func:`robustness_margin` returns. A Q with a peak |Q| > 1 (the thesis bank at
2 sigma = 30 rad/s peaks at 1.87 near 3.7 rad/s) tolerates proportionally less
model error there and amplifies the noise there.

The default nominal plant is that of the position DOB in force units,
G_n(s) = 1 / (m_n s^2) with m_n the preset's nominal mass (1.15 kg, Table 8.1):
force [N] -> position [m]. (Our acceleration-based DOB works in m/s^2, i.e. with
G_n = 1/s^2; the mass only scales G_Dy.)

Every function takes a :class:`QFilter` or a :class:`QFilterParams` and uses the
analytic response of its design (for a derivative filter, the design of its Q: the
factor s belongs to the velocity-based DOB's structure, not to Q).
:func:`to_control` is the exception: it matches ``q.response(w)`` including that s.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from . import _core

__all__ = ["q_design_figure", "robustness_margin", "sensitivity", "q_response",
           "noise_transfer", "disturbance_transfer", "to_control", "transfer_coefficients",
           "q_params_from_control", "loop_with_q",
           "default_frequencies", "harmonic_frequencies", "nominal_position_plant"]

#: Harmonics marked by :func:`q_design_figure` by default (eq 8.1 has j = 1..10).
DEFAULT_HARMONICS = 10


# ---- inputs -------------------------------------------------------------------------------

def _params(q) -> _core.QFilterParams:
    if isinstance(q, _core.QFilter):
        return q.params
    if isinstance(q, _core.QFilterParams):
        q.validate()
        return q
    raise TypeError(f"q ({type(q).__name__}) must be a QFilter or QFilterParams")


def harmonic_frequencies(q, harmonics=None) -> np.ndarray:
    """The frequencies [rad/s] to mark: ``harmonics`` given as an array of frequencies,
    or as a count n (then i * fundamental, i = 1..n); default n = 10."""
    p = _params(q)
    if harmonics is None:
        harmonics = DEFAULT_HARMONICS
    if np.ndim(harmonics) == 0:
        n = int(harmonics)
        if n != harmonics or n < 0:
            raise ValueError(f"harmonics ({harmonics!r}) must be a count >= 0 or an array of "
                             "frequencies [rad/s]")
        return p.fundamental * np.arange(1, n + 1, dtype=float)
    h = np.asarray(harmonics, dtype=float).reshape(-1)
    if not np.all(np.isfinite(h)) or np.any(h <= 0):
        raise ValueError(f"harmonics ({harmonics!r}) must be finite frequencies > 0 [rad/s]")
    return h


def default_frequencies(q, harmonics=None, points: int = 2000) -> np.ndarray:
    """Log grid [rad/s] from well below the cut-off to a decade above the highest band
    or harmonic, with the harmonics and the peak-|Q| frequency inserted exactly."""
    p = _params(q)
    h = harmonic_frequencies(p, harmonics)
    top = p.cutoff
    lo = min(0.1, 0.01 * p.cutoff)
    if p.kind == "transfer_function":
        # the user's poles set the range (cutoff and bands are unused)
        corners = np.abs(np.roots(p.denominator))
        top, lo = corners.max(), min(0.1, 0.01 * corners.min())
    elif p.kind != "binomial" and p.n_bandpass > 0:
        top = max(top, p.n_bandpass * p.fundamental + p.sigma())
    if h.size:
        top = max(top, h.max())
    peak = _core.design_summary(p, 1).max_gain_frequency
    w = np.concatenate([np.logspace(math.log10(lo), math.log10(10.0 * top), points), h,
                        [peak] if peak > 0 else []])
    return np.unique(w)


def _frequencies(q, w) -> np.ndarray:
    if w is None:
        return default_frequencies(q)
    w = np.asarray(w, dtype=float)
    if w.ndim != 1 or w.size == 0 or not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError("w must be a non-empty 1-D array of finite frequencies >= 0 [rad/s]")
    return w


def _evaluate(model: Any, w: np.ndarray, name: str) -> np.ndarray:
    """A transfer function given as a constant, an array of values at w, a python-control
    LTI system, or a callable of s = j w (vectorised over a numpy array) -> values at j w."""
    s = 1j * w
    if model is None:
        raise ValueError(f"{name} must be given")
    if hasattr(model, "ninputs") and hasattr(model, "noutputs"):  # python-control LTI
        if model.ninputs != 1 or model.noutputs != 1:
            raise ValueError(f"{name} must be SISO (has {model.ninputs} inputs, "
                             f"{model.noutputs} outputs)")
        if not model.isctime():
            raise ValueError(f"{name} must be a continuous-time system")
        values = np.asarray(model(s, squeeze=True), dtype=complex).reshape(-1)
    elif callable(model):
        values = np.asarray(model(s), dtype=complex)
        if values.ndim == 0:
            values = np.full(w.shape, complex(values))
    else:
        values = np.asarray(model, dtype=complex)
        if values.ndim == 0:
            values = np.full(w.shape, complex(values))
    if values.shape != w.shape:
        raise ValueError(f"{name} gave shape {values.shape} for {w.size} frequencies; a "
                         "callable must be vectorised over s = j w")
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{name} is not finite at every frequency (a pole on the grid?)")
    return values


def nominal_position_plant(mass: float | None = None):
    """G_n(s) = 1 / (m_n s^2) [m/N], as a callable of s; default m_n: the hover preset's
    nominal mass."""
    m = _core.Scenario.hover().nominal.mass if mass is None else float(mass)
    if not (math.isfinite(m) and m > 0):
        raise ValueError(f"mass ({mass!r}) must be finite and > 0 [kg]")

    def plant(s):
        return 1.0 / (m * np.asarray(s) ** 2)

    plant.__doc__ = f"G_n(s) = 1 / ({m:g} s^2) [m/N]"
    return plant


# ---- transfers ----------------------------------------------------------------------------

def q_response(q, w=None) -> np.ndarray:
    """Analytic Q(j w) of the design (complex array); w [rad/s], default grid."""
    w = _frequencies(q, w)
    return np.asarray(_core.q_filter_response(_params(q), w))


def sensitivity(q, w=None) -> np.ndarray:
    """1 - Q(j w), the fraction of an input disturbance the DOB leaves (eq 4.2 with G = G_n).
    Product form for notch/binomial, so it is exactly 0 at a notch."""
    w = _frequencies(q, w)
    return np.asarray(_core.q_filter_sensitivity(_params(q), w))


def noise_transfer(q, w=None, delta=None) -> np.ndarray:
    """Sensor noise -> output, eq 4.4 with G = G_n (1 + Delta): (1 + Delta) Q / (1 + Q Delta).

    Without ``delta`` this is Q(j w). G_n cancels, so no nominal plant is needed.
    """
    w = _frequencies(q, w)
    qq = q_response(q, w)
    if delta is None:
        return qq
    d = _evaluate(delta, w, "delta")
    return (1.0 + d) * qq / (1.0 + qq * d)


def disturbance_transfer(q, w=None, nominal_plant=None, delta=None) -> np.ndarray:
    """Input disturbance -> output, eq 4.2: G G_n (1 - Q) / (Q (G - G_n) + G_n) with
    G = G_n (1 + Delta); default G_n = 1 / (m_n s^2) (:func:`nominal_position_plant`)."""
    w = _frequencies(q, w)
    gn = _evaluate(nominal_plant if nominal_plant is not None else nominal_position_plant(), w,
                   "nominal_plant")
    d = np.zeros_like(gn) if delta is None else _evaluate(delta, w, "delta")
    g = gn * (1.0 + d)
    qq = q_response(q, w)
    return g * gn * sensitivity(q, w) / (qq * (g - gn) + gn)


def robustness_margin(q, delta, w=None) -> float:
    """Small-gain figure max_w |Q(j w) Delta(j w)| over the grid w (default: w = 0 and a
    dense log grid with the harmonics and the peak-|Q| frequency inserted). The DOB inner
    loop is robustly stable for a stable multiplicative model error Delta
    (G = G_n (1 + Delta)) if it is < 1.

    ``delta``: a constant, an array of values at w, a python-control LTI system, or a
    callable of s = j w vectorised over a numpy array.
    """
    w = np.concatenate([[0.0], default_frequencies(q)]) if w is None else _frequencies(q, w)
    return float(np.max(np.abs(q_response(q, w) * _evaluate(delta, w, "delta"))))


# ---- python-control interop -------------------------------------------------------------

def _merge_real_modes(modes):
    """Sum residues of equal poles (relative 1e-12, like the C++ realisation) and drop
    modes whose residues cancelled."""
    merged: list[list[float]] = []
    for pole, residue in modes:
        for m in merged:
            if abs(m[0] - pole) <= 1e-12 * max(abs(m[0]), abs(pole)):
                m[1] += residue
                break
        else:
            merged.append([pole, residue])
    return [(p, r) for p, r in merged if abs(r) > 1e-12 * abs(p)]


def transfer_coefficients(q) -> tuple[np.ndarray, np.ndarray]:
    """(num, den): polynomial coefficients in s, highest power first, of the continuous
    transfer function q realises (times s for a derivative QFilter), built from the
    formulas of cpp/include/quadrobust/filters/q_filter.hpp:

    - thesis: Q = g/(s+g) + sum_i [a_i/(s+a_i) - b_i/(s+b_i)], a_i = i w0 + sigma,
      b_i = max(i w0 - sigma, lower_corner_floor); equal corners merged as in C++;
    - notch: Q = 1 - s/(s+g) prod_i (s^2 + w_i^2)/(s^2 + 2 sigma s + w_i^2), w_i = i w0;
    - binomial: Q = 1 - (s/(s+g))^k = [(s+g)^k - s^k] / (s+g)^k;
    - transfer_function: the params' own numerator and denominator.
    """
    p = _params(q)
    g, sigma, n = p.cutoff, p.sigma(), p.n_bandpass
    if p.kind == "thesis":
        modes = [(-g, g)]
        for i in range(1, n + 1):
            a = i * p.fundamental + sigma
            b = max(i * p.fundamental - sigma, p.lower_corner_floor)
            modes += [(-a, a), (-b, -b)]
        modes = _merge_real_modes(modes)
        poles = [m[0] for m in modes]
        den = np.poly(poles).real
        num = np.zeros(len(poles))
        for k, (_, r) in enumerate(modes):
            others = np.atleast_1d(np.poly([pp for j, pp in enumerate(poles) if j != k]).real)
            num[len(num) - len(others):] += r * others
    elif p.kind == "notch":
        den, h_num = np.array([1.0, g]), np.array([1.0, 0.0])
        for i in range(1, n + 1):
            wi = i * p.fundamental
            den = np.polymul(den, [1.0, 2.0 * sigma, wi * wi])
            h_num = np.polymul(h_num, [1.0, 0.0, wi * wi])
        num = (den - h_num)[1:]  # both monic of degree 2N + 1: Q is strictly proper
    elif p.kind == "binomial":
        k = p.order
        den = np.array([math.comb(k, j) * g ** j for j in range(k + 1)], dtype=float)
        num = den[1:].copy()  # (s+g)^k - s^k
    elif p.kind == "transfer_function":
        num, den = np.array(p.numerator, dtype=float), np.array(p.denominator, dtype=float)
    else:  # pragma: no cover - QFilterParams.kind only takes the four values
        raise ValueError(f"QFilterParams.kind ({p.kind!r}) is not supported")
    num = np.trim_zeros(np.asarray(num, dtype=float), "f")
    if isinstance(q, _core.QFilter) and q.is_derivative:
        num = np.polymul(num, [1.0, 0.0])
    return num, np.asarray(den, dtype=float)


def to_control(q):
    """A ``control.TransferFunction`` whose frequency response equals ``q.response(w)``
    (for a QFilter, s Q when it is a derivative filter; for QFilterParams, Q).

    Needs python-control (``pip install control``); see :func:`transfer_coefficients`.
    """
    try:
        import control
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("to_control needs python-control: pip install control") from exc
    num, den = transfer_coefficients(q)
    p = _params(q)
    name = f"Q_{p.kind}"
    return control.TransferFunction(num, den, name=name)


def _to_control_method(self):
    """This filter's continuous transfer function as a ``control.TransferFunction``
    (matches ``self.response(w)``); see :func:`quadrobust.design.to_control`."""
    return to_control(self)


_core.QFilter.to_control = _to_control_method


def q_params_from_control(tf) -> _core.QFilterParams:
    """``QFilterParams(kind="transfer_function")`` with the numerator and denominator of a
    python-control ``TransferFunction`` (single input, single output, continuous time).

    The rules of the transfer-function kind apply (``QFilterParams.validate``): real
    coefficients, strictly proper, stable, Q(0) = 1 within 1e-9, order <= 20; a
    violation raises ``ValueError`` naming the field. Nothing is rescaled.
    """
    if not (hasattr(tf, "num") and hasattr(tf, "den")):
        raise TypeError(f"from_control needs a control.TransferFunction, not {type(tf).__name__}")
    if getattr(tf, "ninputs", 1) != 1 or getattr(tf, "noutputs", 1) != 1:
        raise ValueError(f"from_control: the transfer function must be SISO (it has "
                         f"{tf.ninputs} inputs and {tf.noutputs} outputs)")
    dt = getattr(tf, "dt", 0)
    if dt not in (0, None):
        raise ValueError(f"from_control: the transfer function must be continuous-time "
                         f"(dt = 0); it has dt = {dt!r}")
    num = np.atleast_1d(np.asarray(tf.num[0][0]))
    den = np.atleast_1d(np.asarray(tf.den[0][0]))
    return _core.QFilterParams(kind="transfer_function", numerator=list(num),
                               denominator=list(den))


def _from_control(cls, tf, dt: float, derivative: bool = False):
    """A QFilter realising the python-control ``TransferFunction`` ``tf`` as its Q (or
    s Q with ``derivative=True``) for the sample time dt [s]; see
    :func:`quadrobust.design.q_params_from_control` for the rules."""
    return cls(q_params_from_control(tf), dt, derivative)


_core.QFilter.from_control = classmethod(_from_control)


# ---- the design figure -------------------------------------------------------------------

_FLOOR = 1e-4  # lowest magnitude axis limit of the |Q|, |1 - Q| panel

#: Size [in] of the figure :func:`q_design_figure` makes (the legends sit right of the panels).
FIGSIZE = (11.0, 9.0)
#: Its size with the closed-loop panel (``scenario=`` given).
FIGSIZE_WITH_LOOP = (11.0, 11.5)


def _legend_outside(ax):
    """The panel's legend to its right, outside the data (the constrained layout makes room)."""
    ax.legend(fontsize="small", loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False)


def _describe(p) -> str:
    if p.kind == "transfer_function":
        return f"transfer function of order {len(p.denominator) - 1}"
    if p.kind == "binomial":
        return f"binomial k={p.order}, g={p.cutoff:g} rad/s"
    if p.n_bandpass == 0:
        return f"classical g/(s+g), g={p.cutoff:g} rad/s"
    return (f"{p.kind} N={p.n_bandpass}, 2sigma={p.bandwidth:g}, w0={p.fundamental:g} rad/s, "
            f"g={p.cutoff:g} rad/s")


def loop_with_q(q, scenario, axis: str = "x"):
    """The linear analysis (:func:`quadrobust.analysis.linearize`) of ``scenario``'s position
    loop with ``q`` as its acceleration DOB's Q (observer mode): what the design does to the
    closed loop's margins. ``scenario`` is not changed."""
    import copy

    from . import analysis

    p = _params(q)
    if not isinstance(scenario, _core.Scenario):
        raise TypeError(f"scenario ({type(scenario).__name__}) must be a quadrobust.Scenario")
    s = copy.deepcopy(scenario)
    dob = s.position_dob
    dob.mode = _core.DobMode.observer
    dob.q = p
    s.position_dob = dob
    return analysis.linearize(s, axis)


def _loop_panel(ax, loop, w):
    """|S| and |T| of the position loop with the margins annotated (q_design_figure)."""
    w = w[w < 0.999 * math.pi / loop.dt]
    s_mag = np.abs(loop.frequency_response("sensitivity", w))
    t_mag = np.abs(loop.frequency_response("complementary_sensitivity", w))
    ax.loglog(w, s_mag, color="C4", label="|S| = |1/(1 + L)| (position loop)")
    ax.loglog(w, t_mag, color="C5", label="|T| = |L/(1 + L)|")
    ax.axhline(1.0, color="0.6", lw=0.8)
    peak = int(np.argmax(s_mag))
    ax.plot([w[peak]], [s_mag[peak]], "^", color="C4", ms=6,
            label=f"max |S| = {s_mag[peak]:.3g} at {w[peak]:.3g} rad/s")
    if np.isfinite(loop.crossover_frequency):
        ax.axvline(loop.crossover_frequency, color="C2", lw=1.0, ls="--",
                   label=f"gain crossover {loop.crossover_frequency:.3g} rad/s")
    if np.isfinite(loop.phase_crossover_frequency):
        ax.axvline(loop.phase_crossover_frequency, color="C3", lw=1.0, ls="-.",
                   label=f"phase crossover {loop.phase_crossover_frequency:.3g} rad/s")
    verdict = ("stable" if loop.stable else "UNSTABLE") + f" (max |z| = {loop.spectral_radius:.5f})"
    lines = [f"{loop.axis.upper()} loop with this Q: {verdict}",
             f"gain margin {loop.gain_margin_db:.3g} dB",
             f"phase margin {loop.phase_margin:.3g} deg",
             f"delay margin {1e3 * loop.delay_margin:.3g} ms"]
    ax.text(0.02, 0.05, "\n".join(lines), transform=ax.transAxes, fontsize="small",
            va="bottom", ha="left",
            bbox={"boxstyle": "round", "facecolor": "white" if loop.stable else "#fde0dc",
                  "edgecolor": "0.5"})
    ax.set_ylabel("closed position loop\n[-]")
    _legend_outside(ax)


def q_design_figure(q, nominal_plant=None, harmonics=None, delta=None, w=None, fig=None,
                    scenario=None, axis: str = "x"):
    """Bode-style design plots of a Q filter, with the harmonics marked.

    Panels: (1) |Q|, |1 - Q| (disturbance sensitivity) and the noise transfer of eq 4.4
    (= Q without model error; with ``delta``, (1 + Delta) Q / (1 + Q Delta) and |Q Delta|,
    whose peak must stay below 1); (2) phase of Q and of 1 - Q; (3) disturbance -> output
    of eq 4.2, |G_n (1 - Q)| (or its form with Delta) beside the plant alone |G|,
    default G_n = 1 / (m_n s^2); with ``scenario``, (4) the closed position loop of that
    scenario with this Q as its acceleration DOB (:func:`loop_with_q`): |S| and |T| of the
    loop broken at the virtual control, the crossovers, and the gain, phase and delay
    margins and the stability verdict annotated. The analysis is kept as
    ``fig.loop_analysis`` (None without ``scenario``).

    Parameters
    ----------
    q : QFilter or QFilterParams
    nominal_plant : constant, callable of s, or python-control TF, optional
    harmonics : int or array, optional
        Count of harmonics i * fundamental to mark (default 10), or their frequencies.
    delta : constant, callable of s, python-control TF or array at w, optional
        Multiplicative model error, G = G_n (1 + Delta).
    w : array, optional
        Frequencies [rad/s]; default :func:`default_frequencies`.
    fig : matplotlib.figure.Figure, optional
        Drawn into (must be empty; pyplot is then not touched); default a new figure made
        by pyplot (``plt.figure``), so ``plt.show()`` shows it: in Jupyter, end the line
        with ``;`` or assign the result, or it is shown twice.
    scenario : Scenario, optional
        Adds the closed-loop panel (chapter 7 stack; see quadrobust.analysis).
    axis : {'x', 'y', 'z'}
        The position axis of that panel.

    Returns
    -------
    matplotlib.figure.Figure
    """
    p = _params(q)
    h = harmonic_frequencies(p, harmonics)
    w = default_frequencies(p, h) if w is None else _frequencies(p, w)
    w = w[w > 0]  # log axes (and G_n = 1/(m s^2) has its poles at 0)
    qq = q_response(p, w)
    sq = sensitivity(p, w)
    loop = None if scenario is None else loop_with_q(p, scenario, axis)
    if fig is None:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=FIGSIZE if loop is None else FIGSIZE_WITH_LOOP,
                         layout="constrained")
    axes = fig.subplots(3 if loop is None else 4, 1, sharex=True)
    ax_mag, ax_phase, ax_dist = axes[:3]

    def floor(x):  # log axes: exact zeros (a notch at a harmonic) become gaps
        x = np.abs(x)
        return np.where(x > 0, x, np.nan)

    ax_mag.loglog(w, floor(qq), color="C0", label="|Q| = noise transfer (eq 4.4, G = G_n)")
    ax_mag.loglog(w, floor(sq), color="C1", label="|1 - Q| disturbance sensitivity")
    if delta is not None:
        d = _evaluate(delta, w, "delta")
        ax_mag.loglog(w, floor(noise_transfer(p, w, delta)), color="C2", ls="--",
                      label="|G_zeta_y| with Delta (eq 4.4)")
        margin = float(np.max(np.abs(qq * d)))
        ax_mag.loglog(w, floor(qq * d), color="C3", ls=":",
                      label=f"|Q Delta| (max {margin:.3g}, needs < 1)")
    ax_mag.axhline(1.0, color="0.6", lw=0.8)
    hs = sensitivity(p, h) if h.size else np.array([])
    bottom = max(_FLOOR, min(np.nanmin(floor(sq)), 1e-2) / 2)
    if h.size:
        hv = np.abs(hs)
        shown = hv >= bottom
        # log axes: a value below the axis (a notch's exact 0) is marked by a downward
        # triangle just inside the bottom edge, so no marker is cut by the axes
        ax_mag.plot(h[shown], hv[shown], "o", color="C1", ms=4,
                    label="|1 - Q| at the harmonics")
        if not np.all(shown):
            ax_mag.plot(h[~shown], np.full(int(np.sum(~shown)), 1.8 * bottom), "v",
                        color="C1", ms=5, label=f"|1 - Q| at a harmonic < {bottom:.0e}")
        for hi in h:
            for ax in (ax_mag, ax_phase, ax_dist):
                ax.axvline(hi, color="0.75", lw=0.6, ls=":", zorder=0)
    summary = _core.design_summary(p, max(1, h.size))
    # a peak at w = 0 (a low-pass) has no place on the log axis: mark it at its left end
    peak_w = summary.max_gain_frequency
    where = f"{peak_w:.3g} rad/s" if peak_w >= w[0] else f"{peak_w:.3g} rad/s (left edge)"
    ax_mag.plot([max(peak_w, w[0])], [summary.max_gain], "v", color="C0", ms=6,
                label=f"max |Q| = {summary.max_gain:.3g} at {where}")
    # headroom above the highest curve and marker (a factor 2.5 on the log axis)
    top = max(float(np.nanmax([np.nanmax(line.get_ydata()) for line in ax_mag.lines
                               if np.size(line.get_ydata())])), summary.max_gain, 1.0)
    ax_mag.set_ylim(bottom=bottom, top=2.5 * top)
    ax_mag.set_ylabel("magnitude [-]")
    _legend_outside(ax_mag)
    if h.size:
        text = ", ".join(f"{v:.2g}" for v in np.abs(hs[:5]))
        ax_mag.set_title(f"{_describe(p)}\n|1 - Q| at the first harmonics: {text}",
                         fontsize="medium")
    else:
        ax_mag.set_title(_describe(p), fontsize="medium")

    ax_phase.semilogx(w, np.degrees(np.unwrap(np.angle(qq))), color="C0", label="arg Q")
    ax_phase.semilogx(w, np.degrees(np.unwrap(np.angle(sq))), color="C1", label="arg (1 - Q)")
    ax_phase.set_ylabel("phase [deg]")
    _legend_outside(ax_phase)

    gn = _evaluate(nominal_plant if nominal_plant is not None else nominal_position_plant(), w,
                   "nominal_plant")
    g = gn if delta is None else gn * (1.0 + _evaluate(delta, w, "delta"))
    ax_dist.loglog(w, floor(g), color="k", label="|G| (no DOB)")
    ax_dist.loglog(w, floor(disturbance_transfer(p, w, lambda s: gn, delta)), color="C1",
                   label="|G_Dy| with DOB (eq 4.2)")
    unit = "[m/N]" if nominal_plant is None else "[output / input units]"
    ax_dist.set_ylabel(f"disturbance -> output\n{unit}")
    _legend_outside(ax_dist)
    if loop is not None:
        _loop_panel(axes[3], loop, w)
    axes[-1].set_xlabel("frequency [rad/s]")
    fig.loop_analysis = loop
    return fig
