"""Linear analysis of the closed loop around hover: loop gain, sensitivities, margins and
poles of one position axis, as python-control objects.

:func:`linearize` builds, for one world axis of a :class:`~quadrobust.Scenario`, the
discrete-time linear model of the loop the simulator flies (the step body of
``cpp/src/sim/closed_loop.cpp``, in its order), linearised about hover:

- the plant: per horizontal axis the tilt towards that axis (the pitch for X, minus the
  roll for Y at yaw 0; a yaw psi* rotates both loops alike, so the axes stay decoupled
  when roll and pitch have the same gains and inertia), a_X = g beta, with the linear
  drag -c v / m and, when the drag acts above the CoM, its pitching torque; Z: the thrust.
  The true parameters (``scenario.parameter_error``: mass, inertia, thrust factor) fly,
  the controllers use the nominal ones: that ratio is the model error. Motor lag and the
  rotor-hub damping of rotational gusts are included when the scenario has them. The
  continuous plant is discretised exactly (zero-order hold of the torque held over the
  step, which is what RK4 integrates);
- the sensors and estimator (pass-through): the attitude and rates measured at t_k, the
  world acceleration at t_k (the thrust of the previous step), the position/velocity
  observer with its forward-Euler update and constant-acceleration prediction;
- the acceleration DOB: D_hat = Q[a_meas - mu_applied], mu_applied from the realised
  thrust of the previous step along the measured attitude. Q is the *discrete* filter the
  simulator runs: the same first-order-hold equivalent of the continuous design
  (``QFilter``; checked against ``QFilter.discrete_response`` in the tests). At 1 kHz it
  differs from the continuous Q by (w dt)^2 / 12 in gain, but it carries the feedthrough
  and the step ordering exactly, which the comparison with the simulator needs;
- the position PID (integral of the estimate's error before this step's increment; the
  anti-windup is inactive in the linear model), the closed-form allocation linearised at
  hover (beta_r = mu / n_0, n_0 = the specific thrust that holds the true vehicle up);
- the reference-angle filter (its exact ZOH transition, output at t_{k+1} used at step k);
- the sliding-mode law (eq 7.23-7.26) inside its boundary layer, sat(s / phi) = s / phi,
  with the velocity DOB (s Q[rate] - Q[U_applied / I_n]). The term upsilon |e|^eta sgn(e)
  has zero slope at e = 0 (eta > 1), so the exact linearisation drops it and its
  derivative term; on the nominal model the sliding dynamics are then the undamped pair
  +-j sqrt(alpha) (sliding_mode_attitude.hpp), which sampling puts a hair outside the unit
  circle (+0.001..0.005 1/s). ``smc_error_amplitude`` > 0 replaces both terms by their
  describing-function gains at that error amplitude [rad]; the default is the attitude
  sensor's noise std, the error the law lives with in a noisy run, which damps that pair
  and leaves the position-loop poles as they were (to 1e-3 1/s on the regime-map grid).

Checked against the simulator (tests/python/test_analysis.py; the whole regime map:
tests/tools/analysis_regime_agreement.py): a 5 cm reference step flown by ClosedLoop
(noise and wind off) follows the model's step response within 0.3 % of the step on X, Y
and Z, with and without model error; a 0.2 m/s^2 sinusoid on D_X at 2, 4.5 and 15 rad/s
gives the predicted amplitude and phase within 1 % (6 % at 4.5 rad/s next to the thesis
bank's lightly damped pole); the stable/unstable verdict matches the nonlinear loop at all
63 points of the regime map (187 of 189 runs).

What it leaves out: saturation (tilt, thrust, rotors; the prioritised mixer), noise and
biases (they shift the operating point, not the linear dynamics), the wind's mean
(about 8 deg of tilt at the hover preset: its second-order terms), the yaw channel, and
any trajectory (the model is about hover).

Only the chapter 7 stack is modelled (pass-through estimator, analytical allocation,
sliding-mode attitude): ``linearize`` refuses the EKF cascade, the optimiser allocation
and the nested loops with a ValueError naming the field.

Signals of the closed-loop model (all deviations from hover, SI units): inputs
``reference`` (position reference of the axis [m]), ``disturbance`` (acceleration on the
axis [m/s^2], D of eq 3.27), ``attitude_disturbance`` (angular acceleration of the tilt
towards the axis [rad/s^2]: D_theta for X, -D_phi for Y at yaw 0; horizontal axes only),
``sensor_noise`` (on the measured position [m]) and ``loop_input`` (added to the virtual control mu [m/s^2]: where the loop is broken);
outputs ``position`` (true), ``error`` (reference - position), ``mu`` (the PID and DOB's
virtual control before loop_input), ``disturbance_estimate`` (the DOB's D_hat) and
``tilt`` (horizontal axes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _core, design

__all__ = ["LoopAnalysis", "linearize", "q_state_space", "smc_describing_gains",
           "regime_scenarios", "regime_prediction", "error_growth",
           "AXES", "CLOSED_LOOP_INPUTS", "CLOSED_LOOP_OUTPUTS", "REGIME_VARIANTS"]

AXES = ("x", "y", "z")
CLOSED_LOOP_INPUTS = ("reference", "disturbance", "attitude_disturbance", "sensor_noise",
                      "loop_input")
CLOSED_LOOP_OUTPUTS = ("position", "error", "mu", "disturbance_estimate", "tilt")


def _control():
    try:
        import control
    except ImportError as exc:  # pragma: no cover - a dependency in pyproject.toml
        raise ImportError("quadrobust.analysis needs python-control: pip install control") from exc
    return control


# ---- Q filters as state space -------------------------------------------------------------

def _modal_from_poles(poles, residues):
    """Real state space of sum_j r_j / (s - p_j) (complex pairs given once, upper half
    plane, as 2x2 real blocks whose output is twice the real part)."""
    blocks_a, blocks_b, blocks_c = [], [], []
    for p, r in zip(poles, residues):
        if abs(p.imag) == 0.0:
            blocks_a.append(np.array([[p.real]]))
            blocks_b.append(np.array([[1.0]]))
            blocks_c.append(np.array([[r.real]]))
        else:
            # x = xr + j xi, x' = p x + u, y = 2 Re(r x)
            blocks_a.append(np.array([[p.real, -p.imag], [p.imag, p.real]]))
            blocks_b.append(np.array([[1.0], [0.0]]))
            blocks_c.append(np.array([[2.0 * r.real, -2.0 * r.imag]]))
    import scipy.linalg  # here, not at import (scipy takes most of a second to import)

    a = scipy.linalg.block_diag(*blocks_a)
    return a, np.vstack(blocks_b), np.hstack(blocks_c)


def _continuous_q(params: _core.QFilterParams):
    """(A, B, C) of the continuous Q of a design (strictly proper: no D), in the parallel
    form the C++ realisation uses where the kind allows it."""
    p = params
    if p.kind == "thesis":
        g, sigma = p.cutoff, p.sigma()
        modes = [(-g, g)]
        for i in range(1, p.n_bandpass + 1):
            a = i * p.fundamental + sigma
            b = max(i * p.fundamental - sigma, p.lower_corner_floor)
            modes += [(-a, a), (-b, -b)]
        modes = design._merge_real_modes(modes)
        return _modal_from_poles([complex(m[0]) for m in modes], [complex(m[1]) for m in modes])
    if p.kind == "binomial":
        # the chain x_1' = -g x_1 + g u, x_m' = -g x_m + g x_{m-1}: x_m = G^m u, G = g/(s+g);
        # Q = 1 - (1 - G)^k = sum_m C(k, m) (-1)^(m+1) G^m
        k, g = p.order, p.cutoff
        a = -g * np.eye(k) + g * np.eye(k, k=-1)
        b = np.zeros((k, 1))
        b[0, 0] = g
        c = np.array([[math.comb(k, m) * (-1.0) ** (m + 1) for m in range(1, k + 1)]])
        return a, b, c
    # notch and the user's transfer function: partial fractions at the poles
    num, den = design.transfer_coefficients(p)
    num, den = num / den[0], den / den[0]
    poles = np.roots(den)
    distinct = all(abs(poles[i] - poles[j]) > 1e-6 * max(1.0, abs(poles[i]))
                   for i in range(len(poles)) for j in range(i))
    if not distinct:  # repeated poles of a user's design: the controllable companion form
        import scipy.signal  # here, not at import: scipy.signal takes ~1 s to import

        a, b, c, _ = scipy.signal.tf2ss(num, den)
        return a, b, c
    upper = [z for z in poles if z.imag >= 0.0]
    dden = np.polyder(den)
    residues = [np.polyval(num, z) / np.polyval(dden, z) for z in upper]
    return _modal_from_poles(upper, residues)


def q_state_space(q, dt: float | None = None, derivative: bool | None = None):
    """The Q filter (or s Q) of a design as a python-control ``StateSpace``.

    Parameters
    ----------
    q : QFilter or QFilterParams
    dt : float, optional
        Sample period [s]: the first-order-hold equivalent the simulator runs (the
        ``QFilter`` of that dt realises the same transfer function). Default: the
        QFilter's own dt; continuous for QFilterParams.
    derivative : bool, optional
        s Q instead of Q (the velocity DOB's rate path). Default: the QFilter's.
    """
    control = _control()
    params = design._params(q)
    if dt is None and isinstance(q, _core.QFilter):
        dt = q.dt
    if derivative is None:
        derivative = isinstance(q, _core.QFilter) and q.is_derivative
    a, b, c = _continuous_q(params)
    d = np.zeros((1, 1))
    if derivative:  # s C (sI - A)^-1 B = C A (sI - A)^-1 B + C B
        c, d = c @ a, c @ b
    if dt is None:
        return control.ss(a, b, c, d)
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt ({dt!r}) must be a finite sample period > 0 [s]")
    import scipy.signal  # here, not at import: scipy.signal takes ~1 s to import

    ad, bd, cd, dd, _ = scipy.signal.cont2discrete((a, b, c, d), dt, method="foh")
    return control.ss(ad, bd, cd, dd, dt)


def smc_describing_gains(upsilon: float, eta: float, amplitude: float) -> tuple[float, float]:
    """Describing-function gains of the sliding surface's power terms at an error
    e = A sin(w t): (k_e, k_rate) such that upsilon |e|^eta sgn(e) ~ k_e e and
    upsilon eta |e|^(eta - 1) e' ~ k_rate e'. Zero at A = 0 (the exact linearisation).

    k_e = upsilon A^(eta-1) (2 / sqrt(pi)) Gamma(eta/2 + 1) / Gamma(eta/2 + 3/2) (the first
    harmonic of the odd power), k_rate = upsilon eta A^(eta-1) Gamma(eta/2) /
    (sqrt(pi) Gamma(eta/2 + 1/2)) (the mean of eta |e|^(eta-1) over a period).
    """
    if not (math.isfinite(amplitude) and amplitude >= 0):
        raise ValueError(f"smc_error_amplitude ({amplitude!r}) must be finite and >= 0 [rad]")
    if amplitude == 0.0:
        return 0.0, 0.0
    scale = amplitude ** (eta - 1.0)
    k_e = upsilon * scale * 2.0 / math.sqrt(math.pi) * math.gamma(eta / 2 + 1) / math.gamma(eta / 2 + 1.5)
    k_rate = upsilon * eta * scale * math.gamma(eta / 2) / (math.sqrt(math.pi) * math.gamma(eta / 2 + 0.5))
    return k_e, k_rate


# ---- the result ---------------------------------------------------------------------------

@dataclass(frozen=True, repr=False)
class LoopAnalysis:
    """One axis's linearised closed loop (discrete time, sample period ``dt``).

    Attributes
    ----------
    axis : {'x', 'y', 'z'}
    dt : float
        Sample period [s] of every system below.
    closed_loop : control.StateSpace
        Inputs :data:`CLOSED_LOOP_INPUTS`, outputs :data:`CLOSED_LOOP_OUTPUTS` (module
        docstring; Z has no attitude_disturbance input and no tilt output).
    loop_gain : control.StateSpace
        L, the loop broken at the virtual control mu (the plant input of the position
        loop): every position-level loop (PID, DOB) opened, the attitude loop closed.
        Negative feedback convention: the closed loop is 1 / (1 + L).
    sensitivity, complementary_sensitivity : control.StateSpace
        S = 1 / (1 + L), T = L / (1 + L), taken from the closed loop (loop_input -> mu
        and -> minus the controller's output).
    disturbance_to_position, reference_to_position, noise_to_position : control.StateSpace
        Disturbance [m/s^2] -> true position [m], reference -> position, position-sensor
        noise -> position.
    poles : ndarray
        Closed-loop poles z (eigenvalues of the state matrix).
    poles_continuous : ndarray
        Their continuous equivalents log(z) / dt [rad/s] (for reading).
    spectral_radius : float
        max |z|; the loop is stable when it is < 1.
    stable : bool
        spectral_radius < 1.
    gain_margin : float
        The smallest factor on L (> 1: growth, < 1: reduction of a conditionally stable
        loop) that puts a closed-loop pole on the unit circle, read at the phase crossovers
        (inf if the phase never crosses -180 deg); ``gain_margin_db`` in dB. Margins are
        computed from the response on a dense grid (see ``_margins``).
    phase_margin : float
        [deg] at the gain crossover ``crossover_frequency`` [rad/s] (nan if |L| never
        crosses 1).
    delay_margin : float
        [s] extra delay the loop tolerates: phase margin / crossover frequency.
    phase_crossover_frequency : float
        [rad/s] where the gain margin is read.
    model_error : dict
        The true/nominal ratios used: mass, inertia, thrust_factor, and the loop's gain
        error (the true acceleration per unit of mu at low frequency).
    settings : dict
        What the model was built from (variant, gains, filter, smc_error_amplitude).
    """

    axis: str
    dt: float
    closed_loop: object
    loop_gain: object
    sensitivity: object
    complementary_sensitivity: object
    disturbance_to_position: object
    reference_to_position: object
    noise_to_position: object
    poles: np.ndarray
    poles_continuous: np.ndarray
    spectral_radius: float
    stable: bool
    gain_margin: float
    phase_margin: float
    delay_margin: float
    crossover_frequency: float
    phase_crossover_frequency: float
    model_error: dict
    settings: dict

    @property
    def gain_margin_db(self) -> float:
        return 20.0 * math.log10(self.gain_margin) if self.gain_margin > 0 else -math.inf

    def frequency_response(self, system: str, w) -> np.ndarray:
        """Complex response of one of the SISO systems ('loop_gain', 'sensitivity',
        'complementary_sensitivity', 'disturbance_to_position', 'reference_to_position',
        'noise_to_position') at the frequencies w [rad/s] (below Nyquist)."""
        names = ("loop_gain", "sensitivity", "complementary_sensitivity",
                 "disturbance_to_position", "reference_to_position", "noise_to_position")
        if system not in names:
            raise ValueError(f"system ({system!r}) must be one of {', '.join(names)}")
        w = np.atleast_1d(np.asarray(w, dtype=float))
        if w.ndim != 1 or not np.all(np.isfinite(w)) or np.any(w < 0) or np.any(w >= math.pi / self.dt):
            raise ValueError(f"w must be finite frequencies in [0, pi/dt = {math.pi / self.dt:g}) rad/s")
        return _response(getattr(self, system), w, self.dt)

    def step_response(self, t_final: float, amplitude: float = 1.0):
        """(t, position) of the linear model for a reference step of ``amplitude`` [m]
        applied at t = 0 (the reference changes from step 0 on)."""
        n = int(round(t_final / self.dt)) + 1
        t = np.arange(n) * self.dt
        sys = self.reference_to_position
        u = np.full(n, float(amplitude))
        x = np.zeros(sys.nstates)
        y = np.empty(n)
        a, b, c, d = (np.asarray(m) for m in (sys.A, sys.B, sys.C, sys.D))
        for k in range(n):
            y[k] = (c @ x + d[:, 0] * u[k])[0]
            x = a @ x + b[:, 0] * u[k]
        return t, y

    def __repr__(self) -> str:
        def fmt(v, unit=""):
            return f"{v:.4g}{unit}" if np.isfinite(v) else str(v)  # 'nan', 'inf'

        # the four poles with the largest real part (the slowest decay or fastest growth)
        slow = self.poles_continuous[np.argsort(-self.poles_continuous.real)][:4]
        poles = ", ".join(f"{p.real:.3g}{p.imag:+.3g}j" for p in slow)
        me = self.model_error
        return (f"LoopAnalysis(axis={self.axis!r}, {self.settings['variant']}, "
                f"{'stable' if self.stable else 'UNSTABLE'}: max|z| = {self.spectral_radius:.6f}; "
                f"margins: gain {fmt(self.gain_margin_db, ' dB')} at "
                f"{fmt(self.phase_crossover_frequency, ' rad/s')}, phase "
                f"{fmt(self.phase_margin, ' deg')} at {fmt(self.crossover_frequency, ' rad/s')}, "
                f"delay {fmt(self.delay_margin, ' s')}; "
                f"slowest poles [rad/s]: {poles}; "
                f"model error: mass x{me['mass']:.3g}, inertia x{me['inertia']:.3g}, "
                f"thrust factor x{me['thrust_factor']:.3g}; {self.closed_loop.nstates} states)")


def _response(sys, w, dt):
    """C (zI - A)^-1 B + D of a SISO discrete system at z = exp(j w dt): in modal form when
    A's eigenvectors are well conditioned (O(n) per frequency), else by batched solves."""
    z = np.exp(1j * np.asarray(w, dtype=float) * dt)
    a, b, c, d = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    n = a.shape[0]
    if n == 0:
        return np.full(z.shape, d[0, 0], dtype=complex)
    lam, v = np.linalg.eig(a)
    if np.linalg.cond(v) < 1e6:
        left = (c @ v)[0]
        right = np.linalg.solve(v, b.astype(complex))[:, 0]
        return (left * right / (z[:, None] - lam[None, :])).sum(axis=1) + d[0, 0]
    out = np.empty(z.shape, dtype=complex)
    for start in range(0, z.size, 256):
        zz = z[start:start + 256]
        m = zz[:, None, None] * np.eye(n) - a[None, :, :]
        x = np.linalg.solve(m, np.broadcast_to(b.astype(complex), (zz.size, n, 1)))
        out[start:start + 256] = (c[None, :, :] @ x)[:, 0, 0] + d[0, 0]
    return out


# ---- the linearised step ------------------------------------------------------------------

class _Layout:
    """Named slices of a flat vector."""

    def __init__(self):
        self.slices: dict[str, slice] = {}
        self.size = 0

    def add(self, name: str, n: int):
        self.slices[name] = slice(self.size, self.size + n)
        self.size += n

    def get(self, v, name):
        return v[self.slices[name]]


def _zoh(a, b, dt):
    """Exact discretisation of x' = A x + B u with u held over dt."""
    n, m = a.shape[0], b.shape[1]
    big = np.zeros((n + m, n + m))
    big[:n, :n], big[:n, n:] = a, b
    import scipy.linalg  # here, not at import (scipy takes most of a second to import)

    e = scipy.linalg.expm(big * dt)
    return e[:n, :n], e[:n, n:]


def _check_supported(s: _core.Scenario) -> None:
    if s.estimator_kind != _core.EstimatorKind.pass_through:
        raise ValueError(f"Scenario.estimator_kind ({s.estimator_kind.name!r}) must be "
                         "'pass_through': the linear analysis models the chapter 7 stack (the EKF "
                         "cascade's linearisation is not built)")
    if s.attitude_controller != _core.AttitudeControllerKind.sliding_mode:
        raise ValueError(f"Scenario.attitude_controller ({s.attitude_controller.name!r}) must be "
                         "'sliding_mode': the nested loops of chapter 6 are not modelled here")
    if s.allocation.method != _core.AllocationMethod.analytical:
        raise ValueError(f"Scenario.allocation.method ({s.allocation.method.name!r}) must be "
                         "'analytical': the optimiser allocation is not linearised")
    if s.reference_filter.pass_through:
        raise ValueError("Scenario.reference_filter.pass_through (True) must be False with the "
                         "sliding-mode law (Scenario.validate refuses it too)")
    if not s.attitude_control.boundary_layer > 0:
        raise ValueError(f"SlidingModeParams.boundary_layer ({s.attitude_control.boundary_layer!r}) "
                         "must be > 0 for the linear analysis: sgn(s) has no linearisation")


def _variant(s: _core.Scenario) -> str:
    mode = s.position_dob.mode
    if mode == _core.DobMode.none:
        return "no DOB"
    if mode == _core.DobMode.oracle:
        return "oracle DOB"
    return f"DOB {design._describe(s.position_dob.q)}"


def linearize(scenario: _core.Scenario, axis: str = "x",
              smc_error_amplitude: float | None = None) -> LoopAnalysis:
    """The linearised closed loop of one axis of ``scenario`` about hover (module docstring).

    Parameters
    ----------
    scenario : Scenario
        Validated first (``Scenario.validate``); the chapter 7 stack only.
    axis : {'x', 'y', 'z'}
    smc_error_amplitude : float, optional
        Attitude error amplitude [rad] >= 0 at which the sliding surface's power terms are
        replaced by their describing-function gains (:func:`smc_describing_gains`); 0 is the
        exact linearisation at e = 0, which drops them and leaves the sliding pair
        +-j sqrt(alpha) undamped (on the nominal model a hair outside the unit circle once
        sampled: max|z| = 1 + 1e-6). Default: the attitude sensor's noise std
        (``scenario.estimator.attitude_noise_std``, 0.002 rad at the presets), the error the
        law lives with whenever the sensor is noisy; 0 when it is noise-free.

    Returns
    -------
    LoopAnalysis

    Raises
    ------
    ValueError
        A bad axis or amplitude, an invalid scenario (its own message), or a stack the
        analysis does not model (naming the field).
    """
    control = _control()
    if not isinstance(scenario, _core.Scenario):
        raise TypeError(f"scenario ({type(scenario).__name__}) must be a quadrobust.Scenario")
    if axis not in AXES:
        raise ValueError(f"axis ({axis!r}) must be one of 'x', 'y', 'z'")
    if smc_error_amplitude is None:
        smc_error_amplitude = scenario.estimator.attitude_noise_std
    if isinstance(smc_error_amplitude, bool) or not (
            isinstance(smc_error_amplitude, (int, float)) and math.isfinite(smc_error_amplitude)
            and smc_error_amplitude >= 0):
        raise ValueError(f"smc_error_amplitude ({smc_error_amplitude!r}) must be finite and >= 0 [rad]")
    s = scenario
    s.validate()
    _check_supported(s)
    model = _AxisModel(s, axis, float(smc_error_amplitude))

    closed = model.state_space(open_loop=False)
    opened = model.state_space(open_loop=True)
    i_in = {n: i for i, n in enumerate(model.inputs)}
    i_out = {n: i for i, n in enumerate(model.outputs)}

    def siso(sys, u, y, sign=1.0):
        return control.ss(sys.A, sys.B[:, [i_in[u]]], sign * sys.C[[i_out[y]], :],
                          sign * sys.D[[i_out[y]], :][:, [i_in[u]]], s.dt)

    loop_gain = siso(opened, "loop_input", "mu", -1.0)
    # S: loop_input -> mu + loop_input (what the allocation receives)
    s_sys = control.ss(closed.A, closed.B[:, [i_in["loop_input"]]],
                       closed.C[[i_out["mu"]], :],
                       closed.D[[i_out["mu"]], :][:, [i_in["loop_input"]]] + 1.0, s.dt)
    t_sys = siso(closed, "loop_input", "mu", -1.0)
    poles = np.linalg.eigvals(np.asarray(closed.A))
    radius = float(np.max(np.abs(poles))) if poles.size else 0.0
    margins = _margins(loop_gain, s.dt)
    pe = s.parameter_error
    return LoopAnalysis(
        axis=axis, dt=s.dt, closed_loop=closed, loop_gain=loop_gain, sensitivity=s_sys,
        complementary_sensitivity=t_sys,
        disturbance_to_position=siso(closed, "disturbance", "position"),
        reference_to_position=siso(closed, "reference", "position"),
        noise_to_position=siso(closed, "sensor_noise", "position"),
        poles=poles, poles_continuous=_continuous_equivalent(poles, s.dt),
        spectral_radius=radius, stable=bool(radius < 1.0), **margins,
        model_error={"mass": pe.mass_scale, "inertia": pe.inertia_scale,
                     "thrust_factor": pe.thrust_factor_scale,
                     "acceleration_per_mu": model.acceleration_per_mu},
        settings={"variant": _variant(s), "smc_error_amplitude": float(smc_error_amplitude),
                  "position_gains": model.pid,
                  "reference_filter": (s.reference_filter.natural_frequency, s.reference_filter.damping),
                  "observer_bandwidth": s.estimator.observer_bandwidth})


def _continuous_equivalent(poles, dt):
    """log(z) / dt; a pole at z = 0 (a pure delay state) maps to -inf."""
    z = poles.astype(complex)
    with np.errstate(divide="ignore"):
        return np.where(z == 0, complex(-np.inf), np.log(np.where(z == 0, 1.0, z)) / dt)


def _margins(loop_gain, dt) -> dict:
    """Gain/phase/delay margins of a discrete L from its response on a dense log grid below
    Nyquist, each crossover interpolated on the grid. (python-control's stability_margins
    solves polynomial equations; for these 40-state loops with poles within 1e-3 of z = 1 it
    returned crossovers at 0.03 or 700 rad/s that the response does not have.)

    Gain crossover: the highest frequency where |L| falls through 1. Gain margin: over the
    phase crossovers (phase = -180 deg mod 360), the factor 1 / |L| closest to 1 on a log
    scale, i.e. the smallest change of loop gain, up (> 1) or down (< 1, a conditionally
    stable loop), that puts a closed-loop pole on the unit circle."""
    w = np.logspace(-2, math.log10(0.999 * math.pi / dt), 3000)
    l = _response(loop_gain, w, dt)
    mag, phase = np.abs(l), np.unwrap(np.angle(l))
    out = {"gain_margin": math.inf, "phase_margin": math.nan, "delay_margin": math.nan,
           "crossover_frequency": math.nan, "phase_crossover_frequency": math.nan}
    # gain crossover: the highest frequency where |L| falls through 1
    down = np.nonzero((mag[:-1] >= 1.0) & (mag[1:] < 1.0))[0]
    if down.size:
        k = down[-1]
        f = (0.0 - math.log(mag[k])) / (math.log(mag[k + 1]) - math.log(mag[k]))
        wc = math.exp(math.log(w[k]) + f * (math.log(w[k + 1]) - math.log(w[k])))
        lc = _response(loop_gain, np.array([wc]), dt)[0]
        pm = math.degrees(math.remainder(np.angle(lc) + math.pi, 2 * math.pi))
        out.update(crossover_frequency=wc, phase_margin=pm,
                   delay_margin=math.radians(pm) / wc if pm > 0 else 0.0)
    # phase crossovers: where the (unwrapped) phase passes an odd multiple of -180 deg;
    # the gain margin is the smallest 1/|L| there (>= 1: gain may grow; < 1: may shrink)
    shifted = (phase + math.pi) / (2 * math.pi)
    cross = np.nonzero(np.floor(shifted[:-1]) != np.floor(shifted[1:]))[0]
    best = math.inf
    for k in cross:
        target = math.floor(max(shifted[k], shifted[k + 1])) * 2 * math.pi - math.pi
        f = (target - phase[k]) / (phase[k + 1] - phase[k])
        wp = w[k] + f * (w[k + 1] - w[k])
        g = 1.0 / abs(_response(loop_gain, np.array([wp]), dt)[0])
        if not math.isfinite(best) or abs(math.log(g)) < abs(math.log(best)):
            best, out["phase_crossover_frequency"] = g, wp
    out["gain_margin"] = best
    return out


class _AxisModel:
    """The per-step linear map of one axis, mirroring ClosedLoop::step_once; matrices by
    evaluating it on unit vectors (it is linear by construction)."""

    def __init__(self, s: _core.Scenario, axis: str, amplitude: float):
        self.s, self.axis, self.dt = s, axis, s.dt
        self.horizontal = axis != "z"
        i = AXES.index(axis)
        pc = s.position_control
        self.pid = (float(pc.kp[i]), float(pc.kd[i]), float(pc.ki[i]))
        nominal, pe = s.nominal, s.parameter_error
        truth = pe.apply(nominal)
        self.g = nominal.gravity
        self.m_true, self.m_nominal, self.m_pc = truth.mass, nominal.mass, pc.nominal_mass
        self.b_scale = pe.thrust_factor_scale
        self.drag = truth.linear_drag
        # hover: the realised U1 holds the true vehicle up, b_s U1 / m_true = g
        self.hover_thrust = self.m_true * self.g / self.b_scale
        self.n0 = self.hover_thrust / self.m_pc  # n of the allocation at hover (eq 6.12)
        self.motor_tau = truth.motor_time_constant
        self.acceleration_per_mu = (self.b_scale * self.m_pc / self.m_true if not self.horizontal
                                    else self.g / self.n0)
        self.estimator_w = s.estimator.observer_bandwidth
        if s.position_dob.mode == _core.DobMode.observer:
            self.q = q_state_space(s.position_dob.q, self.dt)
        self.inputs = ["reference", "disturbance", "sensor_noise", "loop_input"]
        self.outputs = ["position", "error", "mu", "disturbance_estimate"]
        if self.horizontal:
            self._init_attitude(s, axis, truth, amplitude)
            self.inputs.insert(2, "attitude_disturbance")
            self.outputs.append("tilt")
        self._init_plant()
        self.layout = self._layout()

    def _init_attitude(self, s, axis, truth, amplitude):
        j = 1 if axis == "x" else 0  # pitch tilts towards +X, minus roll towards +Y
        smc = s.attitude_control
        self.alpha, self.k_d = float(smc.alpha[j]), float(smc.k_d[j])
        self.k_layer = float(smc.k_switch[j]) / smc.boundary_layer
        self.k_e, self.k_rate = smc_describing_gains(float(smc.upsilon[j]), float(smc.eta[j]), amplitude)
        self.i_smc = float(smc.nominal_inertia[j])
        self.i_nominal = float(s.nominal.inertia()[j])
        self.i_true = float(truth.inertia()[j])
        self.cop = truth.center_of_pressure_height
        rotational = s.wind.turbulence_enabled and s.wind.turbulence.rotational
        self.hub_damping = 0.5 * truth.linear_drag * truth.arm_length ** 2 if rotational else 0.0
        rf = s.reference_filter
        self.wn, self.zeta = rf.natural_frequency, rf.damping
        self.phi = np.asarray(_core.ReferenceAngleFilter(rf, self.dt).transition)
        self.att_mode = s.attitude_dob.mode
        if self.att_mode == _core.DobMode.observer:
            self.q_rate = q_state_space(s.attitude_dob.q, self.dt, derivative=True)
            self.q_input = q_state_space(s.attitude_dob.q, self.dt)

    def _init_plant(self):
        """Continuous plant x' = A x + B u, discretised with the input held over a step.
        Horizontal: x = [p, v, beta, omega (, torque)], u = [torque (nominal N m), D, D_att];
        Z: x = [p, v (, mu_eff)], u = [mu, D]."""
        c_m = self.drag / self.m_true
        lag = self.motor_tau > 0
        if self.horizontal:
            n = 5 if lag else 4
            a = np.zeros((n, n))
            b = np.zeros((n, 3))
            a[0, 1] = 1.0
            a[1, 1], a[1, 2] = -c_m, self.g
            a[2, 3] = 1.0
            a[3, 1] = -self.cop * self.drag / self.i_true  # drag above the CoM pitches the body
            a[3, 3] = -self.hub_damping / self.i_true
            torque_gain = self.b_scale / self.i_true
            if lag:
                a[3, 4] = torque_gain
                a[4, 4], b[4, 0] = -1.0 / self.motor_tau, 1.0 / self.motor_tau
            else:
                b[3, 0] = torque_gain
            b[1, 1], b[3, 2] = 1.0, 1.0
        else:
            n = 3 if lag else 2
            a = np.zeros((n, n))
            b = np.zeros((n, 2))
            a[0, 1], a[1, 1] = 1.0, -c_m
            gain = self.acceleration_per_mu
            if lag:
                a[1, 2] = gain
                a[2, 2], b[2, 0] = -1.0 / self.motor_tau, 1.0 / self.motor_tau
            else:
                b[1, 0] = gain
            b[1, 1] = 1.0
        self.plant_a, self.plant_b = a, b
        self.plant_ad, self.plant_bd = _zoh(a, b, self.dt)

    def _layout(self) -> _Layout:
        lay = _Layout()
        lay.add("plant", self.plant_a.shape[0])
        lay.add("previous_command", 1)  # torque (horizontal) or mu (Z) of the last step
        lay.add("estimate", 2)
        lay.add("integral", 1)
        if self.s.position_dob.mode == _core.DobMode.observer:
            lay.add("q", self.q.nstates)
        if self.horizontal:
            lay.add("filter", 2)
            lay.add("smc", 2)  # int e, previous e
            if self.att_mode == _core.DobMode.observer:
                lay.add("q_rate", self.q_rate.nstates)
                lay.add("q_input", self.q_input.nstates)
        return lay

    # the step ---------------------------------------------------------------------------

    def step(self, x, u, open_loop: bool):
        lay, dt = self.layout, self.dt
        nx = np.zeros_like(x)
        inp = dict(zip(self.inputs, u))
        plant = lay.get(x, "plant")
        previous = lay.get(x, "previous_command")[0]
        p, v = plant[0], plant[1]
        c_m = self.drag / self.m_true
        # 1-3. sensors at t_k and the estimate
        if self.horizontal:
            beta, omega = plant[2], plant[3]
            accel = self.g * beta - c_m * v + inp["disturbance"]
            mu_applied = self.hover_thrust / self.m_nominal * beta  # U1(k-1)/m_n along the tilt
        else:
            thrust = plant[2] if self.motor_tau > 0 else previous
            accel = self.acceleration_per_mu * thrust - c_m * v + inp["disturbance"]
            mu_applied = self.m_pc / self.m_nominal * previous
        est = lay.get(x, "estimate")
        w = self.estimator_w
        innovation = p + inp["sensor_noise"] - est[0]
        p_hat = est[0] + dt * (est[1] + 2.0 * w * innovation) + 0.5 * dt * dt * accel
        v_hat = est[1] + dt * (accel + w * w * innovation)
        nx[lay.slices["estimate"]] = [p_hat, v_hat]
        # 5. acceleration DOB (the oracle's D is what the observer's input measures here)
        mode = self.s.position_dob.mode
        residual = accel - mu_applied
        if mode == _core.DobMode.observer:
            xq = lay.get(x, "q")
            d_hat = float((self.q.C @ xq)[0] + self.q.D[0, 0] * residual)
            nx[lay.slices["q"]] = self.q.A @ xq + self.q.B[:, 0] * residual
        elif mode == _core.DobMode.oracle:
            d_hat = residual
        else:
            d_hat = 0.0
        # 6. PID (integral before this step's increment) and allocation
        kp, kd, ki = self.pid
        integral = lay.get(x, "integral")[0]
        error_hat = inp["reference"] - p_hat
        mu_c = kp * error_hat - kd * v_hat + ki * integral - d_hat
        nx[lay.slices["integral"]] = integral + dt * error_hat
        mu = inp["loop_input"] + (0.0 if open_loop else mu_c)
        out = {"position": p, "error": inp["reference"] - p, "mu": mu_c, "disturbance_estimate": d_hat}
        if not self.horizontal:
            nx[lay.slices["previous_command"]] = mu
            plant_input = np.array([mu, inp["disturbance"]])
        else:
            out["tilt"] = beta
            torque = self._attitude(x, nx, mu / self.n0, beta, omega, v, previous, inp)
            nx[lay.slices["previous_command"]] = torque
            plant_input = np.array([torque, inp["disturbance"], inp["attitude_disturbance"]])
        # 10. plant over [t_k, t_k+1]
        nx[lay.slices["plant"]] = self.plant_ad @ plant + self.plant_bd @ plant_input
        return nx, np.array([out[name] for name in self.outputs])

    def _attitude(self, x, nx, beta_r, beta, omega, v, previous_torque, inp):
        lay, dt = self.layout, self.dt
        # reference-angle filter: its state at t_{k+1} under beta_r held over the step
        xf, vf = lay.get(x, "filter")
        offset = xf - beta_r
        offset_next = self.phi[0, 0] * offset + self.phi[0, 1] * vf
        rate = self.phi[1, 0] * offset + self.phi[1, 1] * vf
        angle = beta_r + offset_next
        acceleration = -self.wn ** 2 * offset_next - 2.0 * self.zeta * self.wn * rate
        nx[lay.slices["filter"]] = [angle, rate]
        # 7. velocity DOB on the measured rate and the last step's torque
        if self.att_mode == _core.DobMode.observer:
            xr, xi = lay.get(x, "q_rate"), lay.get(x, "q_input")
            nominal = previous_torque / self.i_nominal
            d_att = (float((self.q_rate.C @ xr)[0] + self.q_rate.D[0, 0] * omega)
                     - float((self.q_input.C @ xi)[0] + self.q_input.D[0, 0] * nominal))
            nx[lay.slices["q_rate"]] = self.q_rate.A @ xr + self.q_rate.B[:, 0] * omega
            nx[lay.slices["q_input"]] = self.q_input.A @ xi + self.q_input.B[:, 0] * nominal
        elif self.att_mode == _core.DobMode.oracle:
            acting = lay.get(x, "plant")[4] if self.motor_tau > 0 else previous_torque
            true_acceleration = (self.b_scale * acting / self.i_true
                                 - self.cop * self.drag / self.i_true * v
                                 - self.hub_damping / self.i_true * omega + inp["attitude_disturbance"])
            d_att = true_acceleration - previous_torque / self.i_nominal
        else:
            d_att = 0.0
        # 8. sliding mode inside the boundary layer (trapezoid integral up to this sample)
        integral, previous_error = lay.get(x, "smc")
        e = angle - beta
        e_dot = rate - omega
        integral = integral + 0.5 * dt * (previous_error + e)
        nx[lay.slices["smc"]] = [integral, e]
        surface = e_dot + self.alpha * integral + self.k_e * e
        command = (acceleration + self.alpha * e + self.k_rate * e_dot
                   + (self.k_d + self.k_layer) * surface - d_att)
        return self.i_smc * command

    def state_space(self, open_loop: bool):
        control = _control()
        n, m = self.layout.size, len(self.inputs)
        zero_x, zero_u = np.zeros(n), np.zeros(m)
        cols_a, cols_c, cols_b, cols_d = [], [], [], []
        for k in range(n):
            e = np.zeros(n)
            e[k] = 1.0
            xn, y = self.step(e, zero_u, open_loop)
            cols_a.append(xn)
            cols_c.append(y)
        for k in range(m):
            e = np.zeros(m)
            e[k] = 1.0
            xn, y = self.step(zero_x, e, open_loop)
            cols_b.append(xn)
            cols_d.append(y)
        a, b = np.column_stack(cols_a), np.column_stack(cols_b)
        c, d = np.column_stack(cols_c), np.column_stack(cols_d)
        return control.ss(a, b, c, d, self.dt, inputs=list(self.inputs), outputs=list(self.outputs))


# ---- the regime map, predicted ------------------------------------------------------------

#: The variants of ``experiments.regime_map`` (its default list, repeated here: label,
#: ``experiments.configure`` options).
REGIME_VARIANTS = (("none", {"dob": "none"}), ("classical", {"dob": "classical"}),
                   ("binomial k=2", {"dob": "binomial", "order": 2}),
                   ("thesis N=5 2s=30", {"dob": "thesis", "n_bandpass": 5, "bandwidth": 30.0}),
                   ("thesis N=5 2s=10", {"dob": "thesis", "n_bandpass": 5, "bandwidth": 10.0}),
                   ("notch N=5 2s=20", {"dob": "notch", "n_bandpass": 5, "bandwidth": 20.0}),
                   ("oracle", {"dob": "oracle"}))


def regime_scenarios(preset_name: str = "hover", cutoffs=(5.0, 10.0, 20.0),
                     position_bandwidths=(1.0, 2.0, 3.0), variants=REGIME_VARIANTS):
    """The scenarios of ``experiments.regime_map``'s grid, built the same way (the preset,
    the variant with the cut-off where it takes one, the PID at a triple pole at -bandwidth):
    a list of (cutoff, position_bandwidth, variant label, Scenario)."""
    from . import experiments

    base = experiments.preset(preset_name)
    out = []
    for g in cutoffs:
        for w in position_bandwidths:
            for label, kw in variants:
                takes_cutoff = "cutoff" in experiments.VARIANT_OPTIONS.get(kw.get("dob", "thesis"), ())
                s = experiments.configure(base, **kw, **({"cutoff": g} if takes_cutoff else {}))
                pc = s.position_control
                _core.set_position_bandwidth(pc, w)
                s.position_control = pc
                out.append((g, w, label, s))
    return out


def regime_prediction(preset_name: str = "hover", cutoffs=(5.0, 10.0, 20.0),
                      position_bandwidths=(1.0, 2.0, 3.0), variants=REGIME_VARIANTS, axis: str = "x"):
    """The linear analysis over the regime map's grid, before flying: a pandas DataFrame with
    one row per (cutoff, position_bandwidth, variant) and the columns stable,
    spectral_radius, growth_rate (the largest Re log(z) / dt [1/s]), gain_margin_db,
    phase_margin [deg], crossover_frequency [rad/s] and delay_margin [s]."""
    import pandas as pd

    rows = []
    for g, w, label, s in regime_scenarios(preset_name, cutoffs, position_bandwidths, variants):
        r = linearize(s, axis)
        rows.append({"cutoff": g, "position_bandwidth": w, "variant": label, "stable": r.stable,
                     "spectral_radius": r.spectral_radius,
                     "growth_rate": float(np.max(r.poles_continuous.real)),
                     "gain_margin_db": r.gain_margin_db, "phase_margin": r.phase_margin,
                     "crossover_frequency": r.crossover_frequency, "delay_margin": r.delay_margin})
    return pd.DataFrame(rows)


def error_growth(scenario: _core.Scenario, axis: str = "x", early=(5.0, 25.0), late=None,
                 growth_limit: float = 3.0, error_limit: float = 1.0) -> dict:
    """How the nonlinear closed loop behaves over one run, for comparison with the linear
    verdict.

    Returns a dict: ``diverged`` (the simulator's divergence check fired), ``rms_early`` and
    ``rms_late`` [m], the RMS position error of the axis over the windows ``early`` and
    ``late`` [s] (default: the last 20 s of the run), ``growth`` = rms_late / rms_early (inf
    when diverged), and ``stable``: not diverged, growth below ``growth_limit`` and rms_late
    below ``error_limit`` [m]. A stable loop's error under the presets' stationary
    disturbances is stationary (growth near 1) and centimetres; an unstable one grows until
    it diverges or saturates (tilt, thrust, rotors) into a limit cycle of metres, which
    may be reached before the early window (growth then near 1 again: hence the error limit).
    """
    if axis not in AXES:
        raise ValueError(f"axis ({axis!r}) must be one of 'x', 'y', 'z'")
    s = scenario
    late = (s.duration - 20.0, s.duration) if late is None else late
    for name, (a, b) in (("early", early), ("late", late)):
        if not (0 <= a < b <= s.duration):
            raise ValueError(f"{name} ({(a, b)!r}) must be a window 0 <= start < end <= "
                             f"Scenario.duration ({s.duration:g} s)")
    import copy

    s = copy.deepcopy(s)
    s.log_series, s.log_every = True, 10
    log = _core.simulate(s)
    i = AXES.index(axis)
    t = np.asarray(log.time)
    err = np.asarray(log.reference_position)[:, i] - np.asarray(log.position)[:, i]

    def rms(a, b):
        sel = (t >= a) & (t < b)
        return float(np.sqrt(np.mean(err[sel] ** 2))) if np.any(sel) else math.nan

    early_rms = rms(*early)
    if log.diverged:
        return {"diverged": True, "rms_early": early_rms, "rms_late": math.nan, "growth": math.inf,
                "stable": False, "message": log.message}
    late_rms = rms(*late)
    growth = late_rms / early_rms
    return {"diverged": False, "rms_early": early_rms, "rms_late": late_rms, "growth": growth,
            "stable": bool(growth < growth_limit and late_rms < error_limit), "message": ""}
