"""The thesis's chapter 8 experiments on the C++ closed-loop simulator.

Every run goes through :func:`quadrobust.simulate` (one C++ call, GIL released),
so the functions here only build scenarios, fan runs out over threads and
tabulate. Variants differ only in the disturbance observers: gains, cut-offs,
disturbances, sensors and seeds are those of the preset, the same for all.
"""

from __future__ import annotations

import copy
import math
from concurrent.futures import ThreadPoolExecutor
from typing import Iterable

import numpy as np

from . import _core

#: Variant names accepted by :func:`configure` and ``quadrobust run --dob``.
DOB_VARIANTS = ("none", "classical", "binomial", "thesis", "notch", "oracle")

#: The :func:`configure` keywords each variant takes; giving any other is an error
#: (a keyword a variant cannot use must not look as if it had been applied).
VARIANT_OPTIONS = {
    "none": (),
    "oracle": (),
    "classical": ("cutoff",),
    "binomial": ("order", "cutoff"),
    "thesis": ("n_bandpass", "bandwidth", "cutoff"),
    "notch": ("n_bandpass", "bandwidth", "cutoff"),
}

#: Band-pass count N of the thesis and notch variants when none is given (Table 8.4's
#: "5 BPFs").
DEFAULT_N_BANDPASS = 5

#: 2 sigma [rad/s] of the thesis variant when none is given (Table 8.5's "2sigma=30").
THESIS_DEFAULT_BANDWIDTH = 30.0

#: 2 sigma [rad/s] of the notch variant when none is given (needs 2 sigma < 2 w0 = 30).
NOTCH_DEFAULT_BANDWIDTH = 20.0

#: Binomial order k when none is given.
BINOMIAL_DEFAULT_ORDER = 2

#: The largest seed (Scenario.seed is an unsigned 64-bit integer); the smallest is 0.
MAX_SEED = 2**64 - 1


def check_seed(seed, name: str = "seed") -> int:
    """``seed`` as an int, or a ValueError naming it and the accepted range 0 .. 2**64 - 1."""
    import numbers

    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or not 0 <= seed <= MAX_SEED:
        raise ValueError(f"{name} ({seed!r}) must be an integer in 0 .. 2**64 - 1 "
                         f"(= {MAX_SEED}; Scenario.seed is an unsigned 64-bit integer)")
    return int(seed)

METRIC_KEYS = ("x", "y", "z", "phi", "theta", "psi")
_LABELS = {"x": "e_X m", "y": "e_Y m", "z": "e_Z m",
           "phi": "e_phi deg", "theta": "e_theta deg", "psi": "e_psi deg"}


#: Preset names accepted by :func:`preset` and ``quadrobust run``.
PRESETS = ("hover", "helix", "helix_af", "figure_eight", "hover_motor_fault", "hover_drifting",
           "hover_rotor_locked")

#: Attitude stacks accepted by :func:`configure_stack` and ``quadrobust run --attitude``.
ATTITUDE_VARIANTS = ("nested-af", "nested", "smc")

#: Allocation methods accepted by :func:`configure_stack` and ``--allocation``.
ALLOCATION_METHODS = ("analytical", "slsqp", "fast")
#: The allocation methods that optimise, and so have a warm start (AttitudeAllocatorParams.warm_start).
OPTIMISERS = tuple(m for m in ALLOCATION_METHODS if m != "analytical")

#: What the optimisers do with yaw (:func:`configure_stack`'s ``yaw``). ``free``: the
#: thesis's cost, eq 5.1-5.2 with no yaw term (yaw_weight 0), from the previous solution
#: (warm_start 'previous'), so the optimiser chooses (phi, theta, psi, U1) and psi need
#: not stay at psi* (thesis section 1.1 and chapter 9). ``pinned``: our default, the yaw term
#: 50 (psi - psi*)^2 and the better of z_prev and the closed form as start
#: (control/attitude_allocator.hpp, "Deviation: the yaw term").
YAW_MODES = ("free", "pinned")

#: How the reference angles reach the attitude loop (:func:`configure_stack`'s
#: ``reference``). ``filtered``: through the preset's 10 rad/s reference-angle filter,
#: whose rate and acceleration the nested loops feed forward (our default). ``raw``: as
#: the allocation gives them, with the nested law of eq 6.26-6.31 as printed (no
#: feedforward); see :func:`configure_stack`.
REFERENCE_PATHS = ("filtered", "raw")

#: Natural frequency [rad/s] of the reference filter on the ``filtered`` path (the presets').
FILTERED_REFERENCE_FREQUENCY = 10.0



def preset(name: str) -> _core.Scenario:
    """A fresh copy of a preset scenario.

    Parameters
    ----------
    name : {'hover', 'helix', 'helix_af', 'figure_eight'}
        ``hover`` and ``helix`` are thesis section 8.2 (chapter 7 stack: analytical
        reference angles, sliding-mode attitude control, both DOBs, eq 8.1/8.2 periodic
        disturbances); ``helix_af`` is section 8.1 (chapter 6 stack: EKF + KF cascade,
        SLSQP reference angles, nested loops with acceleration feedback, Dryden gusts
        only); ``figure_eight`` is ours, the hover preset flying the default lemniscate;
        ``hover_motor_fault`` is ours, the hover preset with rotor 0 losing 30 % of its
        thrust at t = 8 s (``Scenario.events``); ``hover_drifting`` and
        ``hover_rotor_locked`` are ours, eq 8.1 on the position channels with its
        fundamental ramping 12 -> 20 rad/s, or locked at 0.05 x the mean rotor speed.

    Returns
    -------
    Scenario
    """
    if name == "hover":
        return _core.Scenario.hover()
    if name == "helix":
        return _core.Scenario.helix()
    if name == "helix_af":
        return _core.Scenario.helix_af()
    if name == "figure_eight":
        return _core.Scenario.figure_eight()
    if name == "hover_motor_fault":
        return _core.Scenario.hover_motor_fault()
    if name == "hover_drifting":
        return _core.Scenario.hover_drifting()
    if name == "hover_rotor_locked":
        return _core.Scenario.hover_rotor_locked()
    raise ValueError(f"preset ({name!r}) must be one of {', '.join(PRESETS)}")


def configure_stack(scenario: _core.Scenario, attitude: str | None = None,
                    allocation: str | None = None, yaw: str | None = None,
                    reference: str | None = None) -> _core.Scenario:
    """A copy of ``scenario`` with another attitude controller, allocation method, yaw
    handling and/or reference path.

    The thesis's method as written (Table 8.2, "Proposed Method") is
    ``allocation='slsqp', yaw='free', reference='raw'``: SQP on eq 5.1-5.7 with the yaw
    free ("the yaw angle need not be constant", section 1.1; chapter 9), warm started
    from the previous solution, and its angles used as they are: the thesis's reason for
    the optimiser is that analytical angles "must be saturated and low-pass filtered"
    (section 1.1; chapter 5: the filter "can degrade the performance of the controller"),
    while the rate bound of eq 5.7 is there "to get the smooth results".

    Parameters
    ----------
    attitude : {'nested-af', 'nested', 'smc'}, optional
        ``nested-af``: the nested angle/rate/acceleration loops of eq 6.26-6.31 with the
        default acceleration-feedback gain k_Lambda, flying on the EKF + KF cascade (the
        velocity DOB is switched off: the loops reject attitude disturbances by
        acceleration feedback). ``nested``: the same with k_Lambda = 0 (thesis Table
        8.3, "without AF"), still on the cascade. ``smc``: the chapter 7 sliding-mode
        controller with the scenario's velocity-DOB setting. None keeps the scenario's.
    allocation : {'analytical', 'slsqp', 'fast'}, optional
        How reference angles and thrust follow from the position loop: the closed form
        with psi fixed (thesis section 6.1), NLopt SLSQP on eq 5.1-5.7, or our dedicated
        box-constrained Gauss-Newton solver of the same problem. None keeps the scenario's.
    yaw : {'free', 'pinned'}, optional
        The optimisers' yaw (:data:`YAW_MODES`): ``free`` sets yaw_weight 0 and
        warm_start 'previous' (the thesis's cost and warm start; the minimiser in psi is
        then not unique and psi moves wherever the solver's steps take it, bounded only by
        the yaw box and rate of eq 5.6-5.7); ``pinned`` sets the defaults, yaw_weight 50
        and warm_start 'previous_or_closed_form'. Only for slsqp and fast (the
        analytical method fixes psi = psi* by construction). None keeps the scenario's.
    reference : {'filtered', 'raw'}, optional
        :data:`REFERENCE_PATHS`. ``filtered``: the reference-angle filter at
        :data:`FILTERED_REFERENCE_FREQUENCY` (critically damped) and, on the nested
        loops, the feedforward of its rate and acceleration (the presets). ``raw``: no
        filter (``ReferenceAngleFilterParams.pass_through``: the allocation's angles reach
        the loop in the same step) and the nested law as printed (feedforward off: an
        unfiltered reference has no rate and acceleration to feed forward; with those of
        a filter at 0.9 Nyquist every helix_af seed 1-10 diverged, most within 0.6 s).
        Only with the nested loops (the sliding-mode law, eq 7.24, needs the filter's
        derivatives). None keeps the scenario's.

    Returns
    -------
    Scenario
        Validated copy; the input is not modified.

    Raises
    ------
    ValueError
        Naming the option and its value: an unknown value, ``yaw`` with the analytical
        method, ``reference`` with the sliding-mode controller, or a scenario that does
        not validate.
    """
    s = copy.deepcopy(scenario)
    if attitude is not None:
        if attitude not in ATTITUDE_VARIANTS:
            raise ValueError(f"attitude ({attitude!r}) must be one of {', '.join(ATTITUDE_VARIANTS)}")
        if attitude == "smc":
            s.attitude_controller = "sliding_mode"
        else:
            s.attitude_controller = "nested"
            s.estimator_kind = "cascade"
            dob = s.attitude_dob
            dob.mode = "none"
            s.attitude_dob = dob
            nested = s.nested_attitude
            nested.k_lambda = (_core.NestedAttitudeParams().k_lambda if attitude == "nested-af" else 0.0)
            s.nested_attitude = nested
    if allocation is not None:
        if allocation not in ALLOCATION_METHODS:
            raise ValueError(f"allocation ({allocation!r}) must be one of {', '.join(ALLOCATION_METHODS)}")
        a = s.allocation
        a.method = allocation
        s.allocation = a
    if yaw is not None:
        if yaw not in YAW_MODES:
            raise ValueError(f"yaw ({yaw!r}) must be one of {', '.join(YAW_MODES)}")
        method = s.allocation.method.name
        if method not in OPTIMISERS:
            raise ValueError(f"yaw ({yaw!r}) applies only to the optimisers ({', '.join(OPTIMISERS)}); "
                             f"allocation {method!r} fixes psi at the yaw reference by construction")
        a = s.allocation
        defaults = _core.AttitudeAllocatorParams()
        a.yaw_weight = 0.0 if yaw == "free" else defaults.yaw_weight
        a.warm_start = "previous" if yaw == "free" else defaults.warm_start
        s.allocation = a
    if reference is not None:
        if reference not in REFERENCE_PATHS:
            raise ValueError(f"reference ({reference!r}) must be one of {', '.join(REFERENCE_PATHS)}")
        if s.attitude_controller != _core.AttitudeControllerKind.nested:
            raise ValueError(f"reference ({reference!r}) applies only to the nested attitude loops "
                             "(attitude 'nested-af' or 'nested'): the sliding-mode law (eq 7.24) "
                             "needs the reference filter's rate and acceleration")
        rf = s.reference_filter
        rf.damping = 1.0
        rf.natural_frequency = FILTERED_REFERENCE_FREQUENCY
        rf.pass_through = reference == "raw"
        s.reference_filter = rf
        nested = s.nested_attitude
        nested.feedforward = reference == "filtered"
        s.nested_attitude = nested
    s.validate()
    return s


def check_variant_options(dob: str, options: dict, spelling: dict | None = None) -> None:
    """Refuse options that the DOB variant ``dob`` does not use.

    Parameters
    ----------
    dob : str
        One of :data:`DOB_VARIANTS`.
    options : dict
        Keyword -> value; None means "not given".
    spelling : dict, optional
        How to name each keyword in the message (the CLI passes ``{'n_bandpass':
        '--n-bandpass', ...}``); default the keyword itself.

    Raises
    ------
    ValueError
        Naming the first option given that ``dob`` does not take, its value, and the
        options ``dob`` does take.
    """
    if dob not in DOB_VARIANTS:
        raise ValueError(f"dob ({dob!r}) must be one of {', '.join(DOB_VARIANTS)}")
    spelling = spelling or {}
    allowed = VARIANT_OPTIONS[dob]
    for name, value in options.items():
        if value is not None and name not in allowed:
            takes = ", ".join(spelling.get(a, a) for a in allowed) or "none"
            users = [v for v in DOB_VARIANTS if name in VARIANT_OPTIONS[v]]
            raise ValueError(f"{spelling.get(name, name)} ({value!r}) does not apply to the "
                             f"{dob!r} DOB variant (it is used by {', '.join(users)}); "
                             f"options of {dob!r}: {takes}")


def dob_variant(scenario: _core.Scenario) -> str:
    """The :data:`DOB_VARIANTS` name of the scenario's position DOB.

    ``'classical'`` for the thesis kind with no band-pass (Q = g/(s+g)); the attitude
    DOB is not looked at (the presets set both alike, the nested loops have none).
    """
    slot = scenario.position_dob
    if slot.mode != _core.DobMode.observer:
        return slot.mode.name
    q = slot.q  # QFilterParams.kind reads back as its name
    if q.kind == "thesis" and q.n_bandpass == 0:
        return "classical"
    return q.kind


def configure(scenario: _core.Scenario, dob: str = "thesis", *, n_bandpass: int | None = None,
              bandwidth: float | None = None, order: int | None = None,
              cutoff: float | None = None) -> _core.Scenario:
    """A copy of ``scenario`` with both disturbance observers set to one variant.

    Each variant sets every Q parameter that defines it, whatever the scenario had, so
    the name is what flies (on every preset):

    ============  ============================================================
    ``none``      no DOB (mode none)
    ``oracle``    the true lumped disturbance fed forward (mode oracle)
    ``classical`` Q = g/(s+g): thesis kind, N = 0
    ``binomial``  1 - Q = (s/(s+g))^k: binomial kind, k = ``order`` (default 2)
    ``thesis``    low-pass plus band-pass bank of eq 4.5/4.6: thesis kind,
                  N = ``n_bandpass`` (default 5), 2 sigma = ``bandwidth``
                  (default 30 rad/s)
    ``notch``     our variant with exact zeros of 1 - Q at the harmonics: notch
                  kind, N (default 5), 2 sigma (default 20 rad/s: the notch needs
                  sigma < w0, and 2 sigma = 30 equals 2 w0 of eq 8.1)
    ============  ============================================================

    The low-pass cut-off g and the harmonics' fundamental w0 stay the scenario's (the
    presets: position g = 10 rad/s, w0 = 15 rad/s of eq 8.1; attitude g = 30 rad/s,
    w0 = 30 pi rad/s of eq 8.2), as does the thesis kind's lower-corner floor. The
    ``helix_af`` preset has no periodic disturbance; its position Q keeps hover()'s
    w0 = 15 rad/s, so ``thesis`` and ``notch`` there are the very filters flown on
    ``helix`` and show what the bands cost with gusts alone.

    With the nested attitude controller (chapter 6) only the position DOB is set:
    those loops have no attitude DOB (they use acceleration feedback).

    Parameters
    ----------
    dob : {'none', 'classical', 'binomial', 'thesis', 'notch', 'oracle'}
    n_bandpass : int, optional
        Band-pass count N >= 1 (thesis, notch only).
    bandwidth : float, optional
        Band-pass bandwidth 2 sigma [rad/s] (thesis, notch only).
    order : int, optional
        Binomial order k (binomial only).
    cutoff : float, optional
        Low-pass cut-off g [rad/s] of the position DOB (the attitude DOB keeps its
        own); not for ``none`` and ``oracle``, which have no Q.

    Raises
    ------
    ValueError
        For an unknown variant, an option the variant does not take
        (:data:`VARIANT_OPTIONS`), N = 0 with thesis/notch (that is ``classical``), or a
        Q the scenario cannot fly (Scenario.validate's message).
    """
    check_variant_options(dob, {"n_bandpass": n_bandpass, "bandwidth": bandwidth,
                                "order": order, "cutoff": cutoff})
    if dob in ("thesis", "notch") and n_bandpass is not None and n_bandpass < 1:
        raise ValueError(f"n_bandpass ({n_bandpass}) must be >= 1 for the {dob!r} DOB variant "
                         "(N = 0 band-passes is the 'classical' variant)")
    s = copy.deepcopy(scenario)
    slots = ["position_dob"]
    if s.attitude_controller != _core.AttitudeControllerKind.nested:
        slots.append("attitude_dob")
    for name in slots:
        slot = getattr(s, name)
        if dob in ("none", "oracle"):
            slot.mode = dob
        else:
            slot.mode = "observer"
            q = slot.q
            if dob == "classical":
                q.kind, q.n_bandpass = "thesis", 0
            elif dob == "binomial":
                q.kind = "binomial"
                q.order = BINOMIAL_DEFAULT_ORDER if order is None else order
            else:
                default_bandwidth = (THESIS_DEFAULT_BANDWIDTH if dob == "thesis"
                                     else NOTCH_DEFAULT_BANDWIDTH)
                q.kind = dob
                q.n_bandpass = DEFAULT_N_BANDPASS if n_bandpass is None else n_bandpass
                q.bandwidth = default_bandwidth if bandwidth is None else bandwidth
            if cutoff is not None and name == "position_dob":
                q.cutoff = cutoff
            slot.q = q
        setattr(s, name, slot)
    s.validate()
    return s


def _last_step_time(log: _core.SimulationLog) -> float:
    """t of the run's last control step [s] (steps k = 0 .. steps - 1 at t_k = k dt)."""
    dt = getattr(log, "dt", 0.0)  # logs that may be decimated record their dt
    return (log.steps - 1) * dt if dt > 0 else float(log.time[-1])


def check_window(window_start: float, scenario: _core.Scenario) -> None:
    """Refuse a metrics window that starts after the scenario's last step.

    Raises
    ------
    ValueError
        If ``window_start`` is not a finite number, or is later than the last step
        (t = (steps - 1) dt): the window would hold no sample, and the metrics would be
        empty.
    """
    try:
        finite = math.isfinite(window_start)
    except TypeError:
        finite = False
    if not finite:
        raise ValueError(f"window_start ({window_start!r}) must be a finite number [s]")
    last = (scenario.steps() - 1) * scenario.dt
    if window_start > last:
        raise ValueError(f"window_start ({window_start:g} s) is past the end of the run: "
                         f"duration {scenario.duration:g} s, last step at t = {last:g} s")


def run_summary(scenario: _core.Scenario, window_start: float = 5.0) -> dict:
    """Run one scenario; return its :func:`summarize` dict (for the full log use quadrobust.run).

    Raises
    ------
    ValueError
        Before the run, if the scenario is invalid or ``window_start`` is past its end
        (:func:`check_window`).
    """
    scenario.validate()
    check_window(window_start, scenario)
    # The loop computes the metrics of this window on every step, so the summary needs no
    # series at all: a metrics-only run (no log to allocate and fill; the same numbers).
    scenario = copy.deepcopy(scenario)
    scenario.metrics_window_start = window_start
    scenario.log_series = False
    log = _core.simulate(scenario)
    return summarize(log, window_start)


def summarize(log: _core.SimulationLog, window_start: float = 5.0) -> dict:
    """Metrics of a finished run as plain Python values (JSON-ready).

    A run that diverged gets NaN metrics (``status`` says when and why).

    Raises
    ------
    ValueError
        If the run completed but ``window_start`` is after its last step: an empty
        window is a wrong argument, not a result.
    """
    out = {"status": log.message, "steps": int(log.steps), "wall_seconds": float(log.wall_seconds)}
    if log.diverged or log.steps == 0:
        nan = {k: math.nan for k in METRIC_KEYS}
        out.update(rms=dict(nan), max=dict(nan), xy_hull_area=math.nan, xy_ellipse_area=math.nan)
        return out
    last = _last_step_time(log)
    if not window_start <= last:
        raise ValueError(f"window_start ({window_start:g} s) is past the end of the run: "
                         f"{log.steps} steps, the last at t = {last:g} s")
    m = log.metrics(window_start)
    out.update(rms=dict(m.rms), max=dict(m.max), xy_hull_area=m.xy_hull_area,
               xy_ellipse_area=m.xy_ellipse_area)
    return out


def run_many(scenarios: Iterable[_core.Scenario], workers: int | None = None,
             window_start: float = 5.0) -> list[dict]:
    """Run scenarios on a thread pool (the C++ runs release the GIL); results in input order."""
    scenarios = list(scenarios)
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(lambda s: run_summary(s, window_start), scenarios))


def with_seed(scenario: _core.Scenario, seed: int) -> _core.Scenario:
    s = copy.deepcopy(scenario)
    s.seed = seed
    return s


# ---- the thesis's tables ---------------------------------------------------------------

THESIS_TABLES = {
    # Tables 8.2-8.3 (section 8.1, chapter 6 stack on the helix): (proposed, other).
    "8.2": {"columns": ("Proposed Method", "Analytical Method"), "rows": {
        ("rms", "x"): (0.04, 0.06), ("max", "x"): (0.09, 0.12),
        ("rms", "y"): (0.1, 0.37), ("max", "y"): (0.243, 0.51),
        ("rms", "z"): (0.048, 0.003), ("max", "z"): (0.03, 0.009),
        ("rms", "phi"): (4.6, 5.22), ("max", "phi"): (11.04, 12.93),
        ("rms", "theta"): (4.94, 5.14), ("max", "theta"): (12.3, 13.9),
        ("rms", "psi"): (0.07, 0.1), ("max", "psi"): (0.7, 0.84)}},
    "8.3": {"columns": ("with AF", "without AF"), "rows": {
        ("rms", "x"): (0.075, 0.086), ("max", "x"): (0.21, 0.235),
        ("rms", "y"): (0.05, 0.14), ("max", "y"): (0.12, 0.32),
        ("rms", "z"): (0.028, 0.029), ("max", "z"): (0.04, 0.041),
        ("rms", "phi"): (4.64, 5.58), ("max", "phi"): (8.25, 11.27),
        ("rms", "theta"): (4.93, 5.75), ("max", "theta"): (11.48, 14.06),
        ("rms", "psi"): (3.43, 3.48), ("max", "psi"): (3.73, 4.17)}},
    # criteria: (DOB, proposed A, proposed B); Tables 8.4-8.7 of the thesis.
    "8.4": {"columns": ("DOB", "5 BPFs", "3 BPFs"), "rows": {
        ("rms", "x"): (0.24, 0.1, 0.13), ("max", "x"): (0.33, 0.12, 0.24),
        ("rms", "y"): (0.1, 0.07, 0.08), ("max", "y"): (0.2, 0.15, 0.17),
        ("rms", "z"): (0.9, 0.47, 0.5), ("max", "z"): (2.4, 1.5, 1.6),
        ("rms", "phi"): (1.3, 1.5, 1.53), ("max", "phi"): (3.14, 3.2, 3.4),
        ("rms", "theta"): (8.6, 7.7, 7.8), ("max", "theta"): (17.1, 13.7, 14.5),
        ("rms", "psi"): (0.05, 0.03, 0.033), ("max", "psi"): (0.28, 0.08, 0.18)}},
    "8.5": {"columns": ("DOB", "2sigma=30", "2sigma=20"), "rows": {
        ("rms", "x"): (0.24, 0.11, 0.13), ("max", "x"): (0.33, 0.12, 0.24),
        ("rms", "y"): (0.1, 0.07, 0.078), ("max", "y"): (0.2, 0.15, 0.17),
        ("rms", "z"): (0.9, 0.48, 0.485), ("max", "z"): (2.4, 1.5, 1.6),
        ("rms", "phi"): (1.3, 1.5, 1.55), ("max", "phi"): (3.14, 3.2, 3.27),
        ("rms", "theta"): (8.6, 7.8, 7.8), ("max", "theta"): (17.1, 13.9, 14.6),
        ("rms", "psi"): (0.05, 0.03, 0.036), ("max", "psi"): (0.28, 0.08, 0.12)}},
    "8.6": {"columns": ("DOB", "5 BPFs", "3 BPFs"), "rows": {
        ("rms", "x"): (0.24, 0.13, 0.18), ("max", "x"): (0.56, 0.37, 0.45),
        ("rms", "y"): (0.217, 0.098, 0.14), ("max", "y"): (0.48, 0.2, 0.31),
        ("rms", "z"): (0.24, 0.13, 0.19), ("max", "z"): (0.49, 0.22, 0.33),
        ("rms", "phi"): (9.5, 8.1, 9.3), ("max", "phi"): (29.8, 22.3, 23.6),
        ("rms", "theta"): (13.1, 10.1, 11.5), ("max", "theta"): (49.2, 32.2, 32.8),
        ("rms", "psi"): (3.78, 3.55, 3.58), ("max", "psi"): (14.6, 5.05, 5.07)}},
    "8.7": {"columns": ("DOB", "2sigma=30", "2sigma=20"), "rows": {
        ("rms", "x"): (0.24, 0.13, 0.18), ("max", "x"): (0.56, 0.37, 0.45),
        ("rms", "y"): (0.217, 0.098, 0.14), ("max", "y"): (0.48, 0.17, 0.24),
        ("rms", "z"): (0.24, 0.14, 0.23), ("max", "z"): (0.49, 0.28, 0.39),
        ("rms", "phi"): (9.5, 8.1, 9.3), ("max", "phi"): (29.8, 22.3, 23.6),
        ("rms", "theta"): (13.1, 10.1, 11.5), ("max", "theta"): (49.2, 32.2, 32.8),
        ("rms", "psi"): (3.78, 3.55, 3.58), ("max", "psi"): (14.6, 5.05, 5.07)}},
}

# Our columns per table: (label, configure() keywords). The thesis fixes N or 2 sigma
# without saying the other; we hold 2 sigma = 30 rad/s in 8.4/8.6 and N = 5 in 8.5/8.7.
_OUR_COLUMNS = {
    "8.4": [("no DOB", {"dob": "none"}), ("classical DOB", {"dob": "classical"}),
            ("N=5", {"dob": "thesis", "n_bandpass": 5, "bandwidth": 30.0}),
            ("N=3", {"dob": "thesis", "n_bandpass": 3, "bandwidth": 30.0}),
            ("binomial k=2", {"dob": "binomial", "order": 2}), ("oracle", {"dob": "oracle"})],
    "8.5": [("no DOB", {"dob": "none"}), ("classical DOB", {"dob": "classical"}),
            ("2sigma=30", {"dob": "thesis", "n_bandpass": 5, "bandwidth": 30.0}),
            ("2sigma=20", {"dob": "thesis", "n_bandpass": 5, "bandwidth": 20.0}),
            ("binomial k=2", {"dob": "binomial", "order": 2}), ("oracle", {"dob": "oracle"})],
}
_OUR_COLUMNS["8.6"] = _OUR_COLUMNS["8.4"]
_OUR_COLUMNS["8.7"] = _OUR_COLUMNS["8.5"]
# Tables 8.2-8.3 vary the chapter 6 stack, not the DOB: configure_stack() keywords.
_OUR_STACK_COLUMNS = {
    # "SLSQP yaw free" is the thesis's proposed method as written (configure_stack);
    # "SLSQP yaw pinned" and "fast solver" are our default allocation (yaw term 50,
    # filtered references); the analytical column is the thesis's comparison (psi* fixed,
    # saturated and low-pass filtered, as chapter 5 says of the analytical angles).
    "8.2": [("SLSQP yaw free", {"allocation": "slsqp", "yaw": "free", "reference": "raw"}),
            ("SLSQP yaw pinned", {"allocation": "slsqp", "yaw": "pinned"}),
            ("analytical psi*=3.5deg", {"allocation": "analytical"}),
            ("fast solver", {"allocation": "fast"})],
    "8.3": [("with AF", {"attitude": "nested-af"}), ("without AF", {"attitude": "nested"})],
}
_TABLE_PRESET = {"8.2": "helix_af", "8.3": "helix_af", "8.4": "hover", "8.5": "hover",
                 "8.6": "helix", "8.7": "helix"}


#: The seeds every multi-seed experiment uses unless told otherwise: thesis_table,
#: regime_map, ``quadrobust reproduce`` (and the README's numbers).
DEFAULT_SEEDS = tuple(range(1, 11))
#: The seeds of quick looks (``reproduce --quick``, the notebooks): the first two.
QUICK_SEEDS = DEFAULT_SEEDS[:2]


def stack_column(table: str, label: str) -> _core.Scenario:
    """The scenario (seed 1) of one of our columns of Table 8.2 or 8.3, e.g.
    ``stack_column('8.2', 'SLSQP yaw free')``: the preset configured as
    :func:`thesis_table` flies that column, for figures and single runs.

    Raises
    ------
    ValueError
        For another table, or a label the table does not have (naming the labels it has).
    """
    if table not in _OUR_STACK_COLUMNS:
        raise ValueError(f"table ({table!r}) must be one of {', '.join(_OUR_STACK_COLUMNS)}")
    columns = dict(_OUR_STACK_COLUMNS[table])
    if label not in columns:
        raise ValueError(f"label ({label!r}) must be one of Table {table}'s columns: "
                         f"{', '.join(repr(c) for c in columns)}")
    return configure_stack(preset(_TABLE_PRESET[table]), **columns[label])


def table_scenarios(table: str, seeds: Iterable[int] = DEFAULT_SEEDS,
                    duration: float | None = None) -> list[tuple[str, int, _core.Scenario]]:
    """The runs :func:`thesis_table` makes for ``table``: (column label, seed, scenario),
    column by column, seed by seed.

    Parameters
    ----------
    table : {'8.2', '8.3', '8.4', '8.5', '8.6', '8.7'}
    seeds : iterable of int
        One run per seed and column (default :data:`DEFAULT_SEEDS`).
    duration : float, optional
        Run length [s] instead of the preset's.
    """
    if table not in THESIS_TABLES:
        raise ValueError(f"table ({table!r}) must be one of {', '.join(THESIS_TABLES)}")
    base = preset(_TABLE_PRESET[table])
    if duration is not None:
        base.duration = duration
    seeds = list(seeds)
    if table in _OUR_STACK_COLUMNS:
        columns, make = _OUR_STACK_COLUMNS[table], configure_stack
    else:
        columns, make = _OUR_COLUMNS[table], configure
    return [(label, seed, with_seed(s, seed))
            for label, s in ((label, make(base, **kw)) for label, kw in columns)
            for seed in seeds]


def thesis_table(table: str, seeds: Iterable[int] = DEFAULT_SEEDS, duration: float | None = None,
                 workers: int | None = None):
    """One of the thesis's chapter 8 tables as a pandas DataFrame: our mean and spread
    over seeds for each variant, with the thesis's published numbers beside them.

    Parameters
    ----------
    table : {'8.2', '8.3', '8.4', '8.5', '8.6', '8.7'}
        8.2: the thesis's SLSQP (yaw free, raw references), our pinned-yaw SLSQP, the
        analytical reference angles and our fast solver (:data:`_OUR_STACK_COLUMNS`;
        the yaw-free column's yaw drift: :func:`yaw_drift`); 8.3: with vs
        without acceleration feedback (both on the ``helix_af`` preset); 8.4-8.7: the DOB
        variants on ``hover`` (8.4, 8.5) and ``helix`` (8.6, 8.7).
    seeds : iterable of int
        One run per seed and column (default :data:`DEFAULT_SEEDS`, 1-10; quick looks:
        :data:`QUICK_SEEDS`).
    duration : float, optional
        Shorter runs for quick looks [s]; metrics always start at 5 s.
    workers : int, optional
        Threads (default: the executor's default).

    Returns
    -------
    pandas.DataFrame
        Rows 'RMS(e_X m)' ... 'Max(e_psi deg)'; columns '<variant> mean', '<variant> std'
        and 'thesis <column>'. The runs are those of :func:`table_scenarios`.
    """
    import pandas as pd

    seeds = list(seeds)
    runs = table_scenarios(table, seeds, duration)
    columns = _OUR_STACK_COLUMNS[table] if table in _OUR_STACK_COLUMNS else _OUR_COLUMNS[table]
    results = run_many([s for _, _, s in runs], workers)
    rows = list(THESIS_TABLES[table]["rows"])
    data = {}
    for c, (label, _) in enumerate(columns):
        block = results[c * len(seeds):(c + 1) * len(seeds)]
        for stat, key in rows:
            values = np.array([r[stat][key] for r in block])
            data.setdefault(f"{label} mean", []).append(float(np.mean(values)))
            data.setdefault(f"{label} std", []).append(float(np.std(values)))
    for j, name in enumerate(THESIS_TABLES[table]["columns"]):
        data[f"thesis {name}"] = [THESIS_TABLES[table]["rows"][r][j] for r in rows]
    index = [f"{'RMS' if stat == 'rms' else 'Max'}({_LABELS[key]})" for stat, key in rows]
    return pd.DataFrame(data, index=index)


def yaw_command_drift(scenario: _core.Scenario) -> dict:
    """How far the allocation's yaw command psi_r moves from the yaw reference psi*
    over one run [deg]: ``max`` of |psi_r - psi*| over every step, and its ``final``
    signed value. NaN for a run that diverged.

    psi_r is the allocation's output before the reference filter
    (SimulationLog.attitude_command); psi* is PositionControlParams.yaw_reference.
    """
    scenario.validate()
    s = copy.deepcopy(scenario)
    s.log_series, s.log_every = True, 1
    log = _core.simulate(s)
    if log.diverged or log.steps == 0:
        return {"max": math.nan, "final": math.nan}
    drift = np.degrees(np.asarray(log.attitude_command)[:, 2] - s.position_control.yaw_reference)
    return {"max": float(np.max(np.abs(drift))), "final": float(drift[-1])}


def yaw_drift(seeds: Iterable[int] = DEFAULT_SEEDS, duration: float | None = None,
              workers: int | None = None):
    """The yaw command drift (:func:`yaw_command_drift`) of every Table 8.2 column over
    ``seeds``: a pandas DataFrame indexed by column label with 'max |psi_r - psi*| deg
    mean' / 'std' (over seeds) and 'final psi_r - psi* deg mean' / 'std'. The runs are
    those of :func:`thesis_table` for '8.2' (same scenarios, same seeds).
    """
    import pandas as pd

    seeds = list(seeds)
    runs = table_scenarios("8.2", seeds, duration)
    with ThreadPoolExecutor(max_workers=workers) as pool:
        results = list(pool.map(lambda run: yaw_command_drift(run[2]), runs))
    rows = {}
    for (label, _, _), r in zip(runs, results):
        rows.setdefault(label, []).append(r)
    return pd.DataFrame(
        {"max |psi_r - psi*| deg mean": [float(np.mean([r["max"] for r in v])) for v in rows.values()],
         "max |psi_r - psi*| deg std": [float(np.std([r["max"] for r in v])) for v in rows.values()],
         "final psi_r - psi* deg mean": [float(np.mean([r["final"] for r in v])) for v in rows.values()],
         "final psi_r - psi* deg std": [float(np.std([r["final"] for r in v])) for v in rows.values()]},
        index=list(rows))


def regime_map(preset_name: str = "hover", cutoffs: Iterable[float] = (5.0, 10.0, 20.0),
               position_bandwidths: Iterable[float] = (1.0, 2.0, 3.0),
               variants: Iterable[tuple[str, dict]] | None = None,
               seeds: Iterable[int] = DEFAULT_SEEDS,
               duration: float | None = None, workers: int | None = None):
    """Where each Q design helps and where it hurts: RMS e_X [m] (mean over seeds,
    default :data:`DEFAULT_SEEDS`) for every position-DOB cut-off g x position-loop
    bandwidth x variant, with the ratio to the oracle at the same point. A diverged run
    shows as NaN.

    Only the position DOB cut-off and the PID gains (triple pole at -bandwidth, see
    :func:`quadrobust.set_position_bandwidth`) change; everything else is the preset's.
    """
    import pandas as pd

    if variants is None:
        variants = [("none", {"dob": "none"}), ("classical", {"dob": "classical"}),
                    ("binomial k=2", {"dob": "binomial", "order": 2}),
                    ("thesis N=5 2s=30", {"dob": "thesis", "n_bandpass": 5, "bandwidth": 30.0}),
                    ("thesis N=5 2s=10", {"dob": "thesis", "n_bandpass": 5, "bandwidth": 10.0}),
                    ("notch N=5 2s=20", {"dob": "notch", "n_bandpass": 5, "bandwidth": 20.0}),
                    ("oracle", {"dob": "oracle"})]
    variants, seeds = list(variants), list(seeds)
    base = preset(preset_name)
    if duration is not None:
        base.duration = duration
    keys, jobs = [], []
    for g in cutoffs:
        for w in position_bandwidths:
            for label, kw in variants:
                # the cut-off is the position DOB's low-pass: variants without a Q (none,
                # oracle) fly the same at every g
                takes_cutoff = "cutoff" in VARIANT_OPTIONS.get(kw.get("dob", "thesis"), ())
                s = configure(base, **kw, **({"cutoff": g} if takes_cutoff else {}))
                pc = s.position_control
                _core.set_position_bandwidth(pc, w)
                s.position_control = pc
                for seed in seeds:
                    keys.append((g, w, label))
                    jobs.append(with_seed(s, seed))
    results = run_many(jobs, workers)
    rows = {}
    for key, r in zip(keys, results):
        rows.setdefault(key, []).append(r["rms"]["x"])
    frame = pd.DataFrame(
        [{"cutoff": g, "position_bandwidth": w, "variant": label, "rms_x": float(np.mean(v)),
          "rms_x_std": float(np.std(v))} for (g, w, label), v in rows.items()])
    oracle = frame[frame.variant == "oracle"].set_index(["cutoff", "position_bandwidth"]).rms_x
    frame["ratio_to_oracle"] = [r.rms_x / oracle[(r.cutoff, r.position_bandwidth)]
                                for r in frame.itertuples()]
    return frame


# ---- riding out a fault (Scenario.events) ---------------------------------------------

def fault_response(log: _core.SimulationLog, fault_time: float, settle_from: float = 5.0,
                   window: float = 0.5, tolerance: float = 1.2) -> dict:
    """How a run rides out a fault at ``fault_time`` [s], from its position error norm
    |e| = |p_ref - p| [m]:

    - ``before_rms_m``: RMS |e| over [settle_from, fault_time): the run's own level
      before the fault (noise, gusts, periodic terms);
    - ``peak_m``: max |e| after the fault;
    - ``rms_m``: RMS |e| from the fault to the end;
    - ``recovery_s``: time from the fault until the RMS of |e| over the trailing
      ``window`` seconds is back within ``tolerance`` x ``before_rms_m``, looking from the
      peak on (``inf`` if it never is, or the run diverged). A trailing RMS rather than
      |e| itself: the error is noisy, and a band on single samples would be crossed by
      the noise alone long after the vehicle has recovered.

    Needs a log with series (every step or decimated) covering the fault.
    """
    t = np.asarray(log.time)
    if t.size == 0:
        raise ValueError("fault_response: the log keeps no series (Scenario.log_series False)")
    if not settle_from < fault_time:
        raise ValueError(f"settle_from ({settle_from:g} s) must be before fault_time ({fault_time:g} s)")
    if not (window > 0 and tolerance >= 1):
        raise ValueError(f"window ({window!r}) must be > 0 and tolerance ({tolerance!r}) >= 1")
    e = np.linalg.norm(np.asarray(log.reference_position) - np.asarray(log.position), axis=1)
    before = e[(t >= settle_from) & (t < fault_time)]
    after = t >= fault_time
    if before.size == 0 or not after.any():
        raise ValueError(f"fault_response: the log ({t[0]:g}-{t[-1]:g} s) does not cover "
                         f"[{settle_from:g}, {fault_time:g}) s and the time after the fault")
    baseline = float(np.sqrt(np.mean(before ** 2)))
    k_peak = int(np.flatnonzero(after)[0] + np.argmax(e[after]))
    out = {"before_rms_m": baseline, "peak_m": float(e[k_peak]),
           "rms_m": float(np.sqrt(np.mean(e[after] ** 2))), "diverged": bool(log.diverged)}
    # trailing RMS over `window` seconds at every sample (cumulative sums)
    power = np.concatenate([[0.0], np.cumsum(e ** 2)])
    start = np.searchsorted(t, t - window, side="left")
    idx = np.arange(t.size)
    trailing = np.sqrt((power[idx + 1] - power[start]) / (idx + 1 - start))
    full = t - t[0] >= window  # only where a whole window exists
    calm = np.flatnonzero((idx >= k_peak) & full & (trailing <= tolerance * baseline))
    if log.diverged or calm.size == 0:
        out["recovery_s"] = math.inf
    else:
        out["recovery_s"] = float(t[calm[0]] - fault_time)
    return out


def fault_table(seeds: Iterable[int] = DEFAULT_SEEDS, variants: Iterable[str] = DOB_VARIANTS,
                preset_name: str = "hover_motor_fault", duration: float | None = None,
                workers: int | None = None):
    """Each DOB variant (:func:`configure`) on a preset with one scheduled fault
    (default ``hover_motor_fault``): :func:`fault_response` per seed, then the mean and
    standard deviation over the seeds that did not diverge (recovery time: over those
    that recovered), and the numbers that diverged or did not recover.
    Returns a pandas DataFrame, one row per variant.
    """
    import pandas as pd

    seeds, variants = list(seeds), list(variants)
    base = preset(preset_name)
    if duration is not None:
        base.duration = duration
    if len(base.events) == 0:
        raise ValueError(f"fault_table: preset {preset_name!r} schedules no event")
    fault_time = min(e.time for e in base.events)
    jobs, keys = [], []
    for v in variants:
        s = configure(base, v)
        for seed in seeds:
            keys.append(v)
            jobs.append(with_seed(s, seed))

    def one(scenario):
        return fault_response(_core.simulate(scenario), fault_time)

    with ThreadPoolExecutor(max_workers=workers) as pool:
        results = list(pool.map(one, jobs))
    rows = []
    for v in variants:
        runs = [r for k, r in zip(keys, results) if k == v]
        ok = [r for r in runs if not r["diverged"]]
        recovered = [r for r in ok if math.isfinite(r["recovery_s"])]
        row = {"variant": v, "runs": len(runs), "diverged": len(runs) - len(ok),
               "not_recovered": len(ok) - len(recovered)}
        for name in ("before_rms_m", "peak_m", "rms_m"):
            values = np.array([r[name] for r in ok], dtype=float)
            row[name] = float(values.mean()) if values.size else math.nan
            row[name + "_std"] = float(values.std()) if values.size else math.nan
        recovery = np.array([r["recovery_s"] for r in recovered], dtype=float)
        row["recovery_s"] = float(recovery.mean()) if recovery.size else math.nan
        row["recovery_s_std"] = float(recovery.std()) if recovery.size else math.nan
        rows.append(row)
    return pd.DataFrame(rows)


# ---- unknown and drifting disturbance frequencies (issue 14) ----------------------------

#: The Q designs the tracking study compares, all on the position DOB only (the attitude
#: DOB keeps the preset's): our notch (N = 5, 2 sigma = 20) and the thesis bank (N = 5,
#: 2 sigma = 30 with its 1 rad/s floor), each fixed or following an estimate of w0.
TRACKING_KINDS = {"notch": {"kind": "notch", "n_bandpass": DEFAULT_N_BANDPASS,
                            "bandwidth": NOTCH_DEFAULT_BANDWIDTH, "lower_corner_floor": 0.0},
                  "thesis": {"kind": "thesis", "n_bandpass": DEFAULT_N_BANDPASS,
                             "bandwidth": THESIS_DEFAULT_BANDWIDTH, "lower_corner_floor": 1.0}}

#: The frequency range the trackers search [rad/s]: it holds every case of the study
#: (12-20 rad/s and the mistuned starts 12-18), and max <= 2 min keeps the estimator off
#: the second harmonic (frequency_estimator_signal.hpp).
TRACKING_RANGE = (11.0, 22.0)
#: Rotor-locked ratio of Scenario.hover_rotor_locked (w0 = ratio x mean rotor speed).
ROTOR_LOCKED_RATIO = 0.05


def fixed_position_q(scenario: _core.Scenario, kind: str, fundamental: float) -> _core.Scenario:
    """``scenario`` with its position DOB's Q of ``kind`` (:data:`TRACKING_KINDS`) fixed at
    w0 = ``fundamental`` [rad/s]; the attitude DOB is kept."""
    s = copy.deepcopy(scenario)
    slot = s.position_dob
    slot.mode = "observer"
    q = slot.q
    for name, value in TRACKING_KINDS[kind].items():
        setattr(q, name, value)
    q.fundamental = fundamental
    slot.q = q
    s.position_dob = slot
    return s


def tracked(scenario: _core.Scenario, kind: str, start: float, source: str = "signal") -> _core.Scenario:
    """``scenario`` with its position DOB's Q of ``kind`` ('notch' or 'thesis') starting at
    w0 = ``start`` [rad/s] and following an estimate of the fundamental: ``source`` 'signal'
    (the adaptive notch on a classical DOB's estimate, 3 harmonic notches, range
    :data:`TRACKING_RANGE`) or 'rotor_speed' (w0 = :data:`ROTOR_LOCKED_RATIO` x the mean
    rotor speed, the ratio known). The settings are chosen once, here, for every case."""
    s = fixed_position_q(scenario, kind, start)
    slot = s.position_dob
    slot.tracking = source
    lo, hi = TRACKING_RANGE
    if source == "signal":
        p = slot.signal_tracking
        p.initial_frequency, p.min_frequency, p.max_frequency = start, lo, hi
        p.n_harmonics, p.channels = 3, 3
        slot.signal_tracking = p
    else:
        p = slot.rotor_speed_tracking
        p.ratio, p.min_frequency, p.max_frequency = ROTOR_LOCKED_RATIO, lo, hi
        slot.rotor_speed_tracking = p
    s.position_dob = slot
    return s


def tracking_cases() -> dict:
    """The disturbances of the study, each a scenario on the hover preset with eq 8.1's ten
    harmonics on the position channels only (no eq 8.2), and its true starting w0:
    'stationary' (15 rad/s), 'ramp' (Scenario.hover_drifting: 12 -> 20 rad/s over 20 s),
    'steps' (12 rad/s, 18 from t = 10 s) and 'rotor_locked' (Scenario.hover_rotor_locked:
    0.05 x the mean rotor speed, about 15 rad/s)."""
    stationary = _core.Scenario.hover()
    stationary.periodic = _core.PeriodicDisturbance.thesis_position()
    steps = _core.Scenario.hover_drifting()
    series = steps.periodic.series[0]
    series.schedule = _core.FundamentalSchedule.steps([10.0], [18.0])
    steps.periodic = _core.PeriodicDisturbance([series], gains=steps.periodic.gains,
                                               offset=steps.periodic.offset)
    return {"stationary": (stationary, 15.0), "ramp": (_core.Scenario.hover_drifting(), 12.0),
            "steps": (steps, 12.0), "rotor_locked": (_core.Scenario.hover_rotor_locked(), 15.0)}


def tracking_table(seeds: Iterable[int] = DEFAULT_SEEDS, kinds: Iterable[str] = ("notch", "thesis"),
                   mistuning: Iterable[float] = (0.8, 0.9, 1.1, 1.2), duration: float | None = None,
                   workers: int | None = None):
    """RMS and max e_X [m] (mean over ``seeds``, window from 5 s) of fixed and tracking
    position DOBs against the classical DOB and the oracle on :func:`tracking_cases`:

    - every case: classical, oracle, each kind fixed at the starting w0, each kind with
      signal tracking from it (rotor_locked: also rotor-speed tracking);
    - stationary only: each kind fixed at ``f`` x 15 rad/s for f in ``mistuning`` (a wrong
      guess of the frequency), and tracking that starts from the same wrong guess.

    Returns a pandas DataFrame: case, design, rms_x, rms_x_std, max_x, diverged.
    """
    import pandas as pd

    seeds, kinds = list(seeds), list(kinds)
    jobs, keys = [], []

    def add(case, design, scenario):
        if duration is not None:
            scenario = copy.deepcopy(scenario)
            scenario.duration = duration
        for seed in seeds:
            keys.append((case, design))
            jobs.append(with_seed(scenario, seed))

    for case, (base, w0) in tracking_cases().items():
        add(case, "classical", configure(base, "classical"))
        add(case, "oracle", configure(base, "oracle"))
        for kind in kinds:
            add(case, f"{kind} fixed at {w0:g}", fixed_position_q(base, kind, w0))
            add(case, f"{kind} tracking (signal)", tracked(base, kind, w0, "signal"))
            if case == "rotor_locked":
                add(case, f"{kind} tracking (rotor speed)", tracked(base, kind, w0, "rotor_speed"))
        if case == "stationary":
            for f in mistuning:
                for kind in kinds:
                    add(case, f"{kind} fixed at {f:g} w0", fixed_position_q(base, kind, f * w0))
                    add(case, f"{kind} tracking from {f:g} w0", tracked(base, kind, f * w0, "signal"))
    results = run_many(jobs, workers)
    rows = {}
    for key, r in zip(keys, results):
        rows.setdefault(key, []).append(r)
    out = []
    for (case, design), runs in rows.items():
        ok = [r for r in runs if r["status"] == "ok"]
        rms = np.array([r["rms"]["x"] for r in ok])
        out.append({"case": case, "design": design,
                    "rms_x": float(rms.mean()) if ok else math.nan,
                    "rms_x_std": float(rms.std()) if ok else math.nan,
                    "max_x": float(np.mean([r["max"]["x"] for r in ok])) if ok else math.nan,
                    "diverged": len(runs) - len(ok)})
    return pd.DataFrame(out)
