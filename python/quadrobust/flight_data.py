"""Real flight logs through the chapter 6 estimator (EKF + KF cascade).

The check of the cascade on data the simulator did not make: PX4 flight logs
(``.npz`` extracts with a JSON sidecar, see ``quadrobust/data/README.md``) are replayed
through :func:`quadrobust.replay_flight_log` (one C++ call, GIL released) and the
roll/pitch and gyro bias are compared with PX4's own EKF2 estimate. EKF2 is an
estimate too, not ground truth.

Frames. PX4 logs body vectors in FRD (x forward, y right, z down) and the world in
NED; quadrobust uses body FLU (z up, the thrust axis) and a Z-up world (here NWU:
x north, y west, z up). Both changes are the rotation D = diag(1, -1, -1) (pi about
x), so body vectors map as v_FLU = D v_FRD (flip y and z: at rest the accelerometer
reads (0, 0, -g) in FRD and (0, 0, +g) in FLU) and rotations as R_ours = D R_px4 D.
With ZYX Euler angles R = Rz(psi) Ry(theta) Rx(phi), D Rx(phi) D = Rx(phi),
D Ry(theta) D = Ry(-theta), D Rz(psi) D = Rz(-psi), so
``roll -> roll, pitch -> -pitch, yaw -> -yaw``; a magnetic declination (east
positive in NED) becomes -declination about our +Z. :func:`euler_px4_to_ours` and
the tests check this on the log's own quaternions.

Replay parameters (:func:`px4_replay_params`) are set once, on physical grounds,
from the log's EKF2 parameters and its IMU data; they are not fitted to the
reference, which is used only for scoring in :func:`compare_to_reference`.

The package ships one real flight (a PX4 v6C quadrotor, MIT licence; origin in
``quadrobust/data/README.md``): ``load_px4_log(sample_log_path())`` works from an
installed wheel as from the source tree.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from . import _core

__all__ = [
    "FlightLog",
    "ReplayResult",
    "SAMPLE_LOG",
    "sample_log_path",
    "load_px4_log",
    "px4_replay_params",
    "replay",
    "compare_to_reference",
    "frd_to_flu",
    "euler_px4_to_ours",
    "euler_ours_to_px4",
    "quaternion_to_euler",
]

#: D = diag(1, -1, -1): FRD <-> FLU body vectors and NED <-> NWU world vectors.
FRD_TO_FLU = np.diag([1.0, -1.0, -1.0])

#: EKF2's filter update period [s] (EKF2_PREDICT_US default 10 ms): the interval its
#: per-step noise parameters (EKF2_GYR_NOISE, EKF2_GYR_B_NOISE) refer to.
EKF2_PERIOD = 0.01

#: Seconds before take-off left out of the rest window (the motors spin up).
REST_MARGIN = 0.5

#: File name of the flight log shipped with the package (:func:`sample_log_path`).
SAMPLE_LOG = "battery_brownout_v6c.npz"


def sample_log_path() -> Path:
    """Path of the real PX4 flight shipped in the package (``quadrobust/data``).

    ``battery_brownout_v6c.npz`` with its JSON sidecar: a PX4 v6C quadrotor flight with
    heavy vibration and a disturbed magnetometer (MIT; origin, licence and arrays in
    ``quadrobust/data/README.md``). Use it as ``load_px4_log(sample_log_path())``.

    Returns
    -------
    pathlib.Path
        The ``.npz`` file (the ``.json`` sidecar is next to it).

    Raises
    ------
    FileNotFoundError
        If the installation lacks the data files.
    """
    # resolve(): in the development layout this module is a link into python/quadrobust,
    # next to which the data directory is
    path = Path(__file__).resolve().parent / "data" / SAMPLE_LOG
    if not path.is_file():
        raise FileNotFoundError(f"the sample flight log is not installed at {path} "
                                "(the package data quadrobust/data is missing)")
    return path


def frd_to_flu(v) -> np.ndarray:
    """Body FRD (or world NED) vectors to FLU (NWU): flip y and z. Works on (..., 3)."""
    v = np.asarray(v, dtype=float)
    return v * np.array([1.0, -1.0, -1.0])


def _wrap(a):
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


def euler_px4_to_ours(euler) -> np.ndarray:
    """PX4 (FRD body, NED world) ZYX Euler angles to ours: (roll, -pitch, -yaw). (..., 3)."""
    e = np.array(euler, dtype=float, copy=True)
    e[..., 1] *= -1.0
    e[..., 2] = _wrap(-e[..., 2])
    return e


def euler_ours_to_px4(euler) -> np.ndarray:
    """Our ZYX Euler angles to PX4's (FRD body, NED world); the map is its own inverse."""
    return euler_px4_to_ours(euler)


def quaternion_to_euler(q) -> np.ndarray:
    """ZYX (roll, pitch, yaw) [rad] of Hamilton quaternions (w, x, y, z), shape (..., 4)."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)


@dataclass
class FlightLog:
    """One recorded flight: the ``.npz`` arrays (PX4 frames, as stored) and the sidecar.

    Attributes
    ----------
    arrays : dict of numpy.ndarray
        Every array of the ``.npz`` (``t_imu``, ``gyro``, ``accel``, ``t_mag``, ``mag``,
        ``t_att``, ``euler_ref``, ``q_ref``, ``t_bias``, ``gyro_bias_ref``,
        ``flying_intervals``, ...), body FRD / world NED, SI units, gauss.
    meta : dict
        The JSON sidecar (source, licence, EKF2 parameters, notes), empty if absent.
    path : pathlib.Path or None
        Where it was read from.
    """

    arrays: dict
    meta: dict = field(default_factory=dict)
    path: Path | None = None

    def __getattr__(self, name):
        arrays = self.__dict__.get("arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(name)

    def __contains__(self, name):
        return name in self.arrays

    @property
    def takeoff_time(self) -> float | None:
        """Start of the first flying interval [s], or None."""
        fi = self.arrays.get("flying_intervals")
        if fi is None or np.size(fi) == 0:
            return None
        return float(np.asarray(fi).reshape(-1, 2)[0, 0])


def load_px4_log(path) -> FlightLog:
    """Read a PX4 log extract (``.npz``) and its JSON sidecar (same name, ``.json``).

    Parameters
    ----------
    path : str or path-like
        The ``.npz`` file (the ``.json`` next to it is read when present).

    Returns
    -------
    FlightLog
    """
    path = Path(path)
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: np.asarray(data[k]) for k in data.files}
    for required in ("t_imu", "gyro", "accel"):
        if required not in arrays:
            raise ValueError(f"{path}: the log has no '{required}' array")
    sidecar = path.with_suffix(".json")
    meta = json.loads(sidecar.read_text()) if sidecar.exists() else {}
    return FlightLog(arrays=arrays, meta=meta, path=path)


def _ekf2_param(meta: Mapping, name: str, default: float) -> float:
    value = (meta or {}).get("params", {}).get(name)
    return float(default if value is None else value)


def px4_replay_params(log: FlightLog | None = None) -> "_core.CascadeEstimatorParams":
    """Cascade parameters for a PX4 log, chosen on physical grounds (not fitted).

    - gyro white noise: EKF2_GYR_NOISE [rad/s] is the per-step std at EKF2's 10 ms
      update, i.e. a density EKF2_GYR_NOISE * sqrt(0.01 s) (0.015 -> 1.5e-3
      rad/s/sqrt(Hz); the log's gyro at rest with motors idling measures 0.7-2.2e-3);
    - gyro bias random walk: EKF2_GYR_B_NOISE * sqrt(0.01 s) (1e-3 -> 1e-4 rad/s^2/sqrt(Hz));
    - accelerometer: set realistically high, to the log's own in-flight scatter: the RMS
      over x and y of the raw accelerometer's standard deviation inside
      ``flying_intervals`` (IMU data only; 1.70 m/s^2 on the sample log of
      :func:`sample_log_path`; 1.0 m/s^2 if the log has no flying interval). Rotor vibration dominates it (90 % of the power
      above 80 Hz); a first-order low-pass leaves the low-frequency noise density, and so
      the white-noise-equivalent per-sample std, unchanged, so the raw scatter is the
      right weight also for the filtered signal, and it leaves room for the vehicle's own
      acceleration, which the gravity model does not know. Tilt-correction time constant
      about (1.7 / 9.81) sqrt(0.0045) / 1.5e-3 = 7.8 s;
    - accelerometer low-pass 5 Hz: far below the 80-110 Hz band of the vibration
      (attenuated 16-22x), far above the < 1 Hz tilt information; 32 ms of delay against
      a correction time constant of seconds; the 10 % norm gate then sees the filtered norm;
    - heading: std EKF2_MAG_NOISE / B_h (0.05 G on the ~0.27 G horizontal field of the
      first sample: ~0.19 rad); norm gate 15 % (calibration residuals, temperature) and
      inclination gate 5 deg against the first sample (taken before take-off, motors
      idling). The inclination of a clean field only scatters by the tilt error (< 1 deg)
      and the sensor noise (a few mG on 0.28 G, < 1 deg), so 5 deg is 3-5 sigma of a clean
      sample; the field is disturbed in flight, the gates are meant to reject it and yaw
      then comes from the gyro;
    - initial std: angles 0.02 rad (tilt from the averaged rest accelerometer is good to
      its bias, ~0.5 deg), bias 2e-3 rad/s (the rest-window gyro mean of ~800 samples has
      a std of 0.033 / sqrt(800) = 1.2e-3 on the noisiest axis);
    - rate KF: per-sample gyro std = density / sqrt(median dt) (0.022 rad/s at 4.5 ms)
      and the same 20 Hz natural frequency as the simulator defaults
      (jerk density = (2 pi 20)^2 * density).

    Parameters
    ----------
    log : FlightLog, optional
        Supplies the EKF2 parameters, the IMU interval and the first mag sample; the
        PX4 defaults and a 4.5 ms interval are used when absent.

    Returns
    -------
    CascadeEstimatorParams
    """
    meta = log.meta if log is not None else {}
    gyro_density = _ekf2_param(meta, "EKF2_GYR_NOISE", 0.015) * math.sqrt(EKF2_PERIOD)
    bias_density = _ekf2_param(meta, "EKF2_GYR_B_NOISE", 0.001) * math.sqrt(EKF2_PERIOD)
    mag_noise = _ekf2_param(meta, "EKF2_MAG_NOISE", 0.05)
    declination_ned = math.radians(_ekf2_param(meta, "EKF2_MAG_DECL", 0.0))
    dt = 0.0045
    horizontal_field = 0.27
    accel_std = 1.0
    if log is not None:
        t = np.asarray(log.t_imu, dtype=float)
        dt = float(np.median(np.diff(t)))
        if "flying_intervals" in log and np.size(log.flying_intervals):
            flying = _flying_mask(t, log.flying_intervals)
            if flying.sum() > 100:
                a = np.asarray(log.accel, dtype=float)[flying]
                accel_std = float(np.sqrt(0.5 * (a[:, 0].var() + a[:, 1].var())))
        if "mag" in log and len(log.mag):
            m0 = frd_to_flu(np.asarray(log.mag[0], dtype=float))
            horizontal_field = max(float(np.hypot(m0[0], m0[1])), 0.05)

    ekf = _core.AttitudeEkfParams(
        gyro_noise_density=gyro_density,
        gyro_bias_random_walk=bias_density,
        accel_noise_std=accel_std,
        yaw_noise_std=min(mag_noise / horizontal_field, 1.0),
        initial_angle_std=0.02,
        initial_bias_std=2e-3,
        gravity=9.80665,
        accel_gate=0.1,
        accel_gate_mode="skip",
        accel_lowpass_cutoff=5.0,
        use_magnetometer=True,
        mag_norm_gate=0.15,
        mag_dip_gate=math.radians(5.0),
        mag_norm_reference=0.0,
        mag_reference_samples=1,
        mag_declination=-declination_ned,
    )
    rate = _core.RateKalmanFilterParams(
        jerk_noise_density=(2.0 * math.pi * 20.0) ** 2 * gyro_density,
        measurement_noise_std=gyro_density / math.sqrt(dt),
    )
    return _core.CascadeEstimatorParams(ekf=ekf, rate=rate, gravity=9.80665)


@dataclass
class ReplayResult:
    """Per-IMU-sample estimates of a replayed log, in our frames (body FLU, world Z up).

    The ``*_px4`` properties give the same estimates in PX4's convention (FRD body, NED
    world) for comparison with the log's reference.
    """

    time: np.ndarray                      #: (N,) [s]
    euler: np.ndarray                     #: (N, 3) [rad] roll, pitch, yaw (ours)
    gyro_bias: np.ndarray                 #: (N, 3) [rad/s] body FLU
    body_rates: np.ndarray                #: (N, 3) [rad/s] KF Omega, body FLU
    body_angular_acceleration: np.ndarray  #: (N, 3) [rad/s^2] KF alpha, body FLU
    euler_rates: np.ndarray               #: (N, 3) [rad/s]
    euler_accelerations: np.ndarray       #: (N, 3) [rad/s^2]
    ekf_covariance_diagonal: np.ndarray   #: (N, 6)
    rate_covariance_diagonal: np.ndarray  #: (N, 6)
    mag_used: np.ndarray                  #: (M,) 1 fused, 0 rejected, -1 after the last IMU sample
    counters: dict                        #: accel/mag updates used, skipped, rejected, references
    initial_euler: np.ndarray             #: (3,) [rad] the start used (ours)
    initial_gyro_bias: np.ndarray         #: (3,) [rad/s] the start used (FLU)
    input_frame: str = "FRD"              #: frame of the arrays that were replayed
    params: Any = None                    #: the CascadeEstimatorParams used

    @property
    def euler_px4(self) -> np.ndarray:
        """(N, 3) roll, pitch, yaw [rad] in PX4's convention (FRD body, NED world)."""
        return euler_ours_to_px4(self.euler)

    @property
    def gyro_bias_px4(self) -> np.ndarray:
        """(N, 3) gyro bias [rad/s] in body FRD."""
        return frd_to_flu(self.gyro_bias)

    @property
    def body_rates_px4(self) -> np.ndarray:
        """(N, 3) KF body rates [rad/s] in body FRD."""
        return frd_to_flu(self.body_rates)

    @property
    def body_angular_acceleration_px4(self) -> np.ndarray:
        """(N, 3) KF angular acceleration [rad/s^2] in body FRD."""
        return frd_to_flu(self.body_angular_acceleration)

    def to_dataframe(self):
        """One row per IMU sample, columns with units (our frames).

        Returns
        -------
        pandas.DataFrame
            ``time_s``, ``roll_rad``/``pitch_rad``/``yaw_rad``, ``bias_x_rad_s``..,
            ``p_rad_s``.., ``pdot_rad_s2``.., ``phidot_rad_s``.., ``phiddot_rad_s2``..,
            ``P_roll``.. (EKF diagonal) and ``P_p``.. (rate KF diagonal).
        """
        import pandas as pd

        cols = {"time_s": self.time}
        groups = [
            ("euler", ("roll_rad", "pitch_rad", "yaw_rad")),
            ("gyro_bias", ("bias_x_rad_s", "bias_y_rad_s", "bias_z_rad_s")),
            ("body_rates", ("p_rad_s", "q_rad_s", "r_rad_s")),
            ("body_angular_acceleration", ("pdot_rad_s2", "qdot_rad_s2", "rdot_rad_s2")),
            ("euler_rates", ("phidot_rad_s", "thetadot_rad_s", "psidot_rad_s")),
            ("euler_accelerations", ("phiddot_rad_s2", "thetaddot_rad_s2", "psiddot_rad_s2")),
            ("ekf_covariance_diagonal", ("P_roll", "P_pitch", "P_yaw", "P_bx", "P_by", "P_bz")),
            ("rate_covariance_diagonal", ("P_p", "P_q", "P_r", "P_pdot", "P_qdot", "P_rdot")),
        ]
        for name, labels in groups:
            values = getattr(self, name)
            for i, label in enumerate(labels):
                cols[label] = values[:, i]
        return pd.DataFrame(cols)


def _as_log(log_or_arrays) -> FlightLog:
    if isinstance(log_or_arrays, FlightLog):
        return log_or_arrays
    if isinstance(log_or_arrays, (str, Path)):
        return load_px4_log(log_or_arrays)
    if isinstance(log_or_arrays, Mapping):
        arrays = {k: np.asarray(v) for k, v in log_or_arrays.items()}
        if "t" in arrays and "t_imu" not in arrays:
            arrays["t_imu"] = arrays.pop("t")
        for required in ("t_imu", "gyro", "accel"):
            if required not in arrays:
                raise ValueError(f"replay: the arrays have no '{required}' (or 't') entry")
        return FlightLog(arrays=arrays)
    raise TypeError("replay: expected a FlightLog, a path to an .npz, or a dict of arrays, "
                    f"not {type(log_or_arrays).__name__}")


def _rest_window(t: np.ndarray, takeoff: float | None, margin: float) -> np.ndarray | None:
    if takeoff is None:
        return None
    mask = t < takeoff - margin
    return mask if mask.sum() >= 50 else None


def replay(log_or_arrays, params=None, frame: str = "FRD", initial_yaw: str = "mag",
           rest_margin: float = REST_MARGIN) -> ReplayResult:
    """Replay a recorded IMU log through the :class:`CascadeEstimator` (one C++ call).

    Parameters
    ----------
    log_or_arrays : FlightLog, path or dict
        A log from :func:`load_px4_log`, a path to one, or a dict with ``t`` (or
        ``t_imu``), ``gyro``, ``accel`` and optionally ``t_mag``, ``mag``,
        ``flying_intervals``, ``euler_ref``.
    params : CascadeEstimatorParams, optional
        Default :func:`px4_replay_params` of the log.
    frame : {'FRD', 'FLU'}
        Frame of the body vectors given: ``'FRD'`` (PX4: body FRD, world NED; converted
        here) or ``'FLU'`` (already ours).
    initial_yaw : {'mag', 'reference'}
        Start yaw from the first magnetometer sample (tilt-compensated) or from the
        log's first ``euler_ref`` sample.
    rest_margin : float
        The rest window used to initialise is ``t < takeoff - rest_margin`` [s]; roll and
        pitch come from its mean specific force, the gyro bias from its mean rate. Without
        ``flying_intervals`` (or with fewer than 50 rest samples) roll/pitch come from the
        first sample and the bias starts at zero.

    Returns
    -------
    ReplayResult
    """
    if frame not in ("FRD", "FLU"):
        raise ValueError(f"replay: frame ('{frame}') must be 'FRD' or 'FLU'")
    if initial_yaw not in ("mag", "reference"):
        raise ValueError(f"replay: initial_yaw ('{initial_yaw}') must be 'mag' or 'reference'")
    log = _as_log(log_or_arrays)
    if params is None:
        params = px4_replay_params(log)
    convert = frd_to_flu if frame == "FRD" else (lambda v: np.asarray(v, dtype=float))
    t = np.ascontiguousarray(log.t_imu, dtype=float).reshape(-1)
    gyro = np.ascontiguousarray(convert(log.gyro))
    accel = np.ascontiguousarray(convert(log.accel))
    if "t_mag" in log and "mag" in log and len(log.t_mag):
        t_mag = np.ascontiguousarray(log.t_mag, dtype=float).reshape(-1)
        mag = np.ascontiguousarray(convert(log.mag))
    else:
        t_mag, mag = np.zeros(0), np.zeros((0, 3))

    initial_euler = initial_bias = None
    rest = _rest_window(t, log.takeoff_time, rest_margin)
    if rest is not None:
        initial_euler = np.array(_core.euler_from_gravity(accel[rest].mean(axis=0)))
        initial_bias = gyro[rest].mean(axis=0)
    elif len(t):
        initial_euler = np.array(_core.euler_from_gravity(accel[0]))
    if initial_euler is not None:
        if initial_yaw == "reference":
            if "euler_ref" not in log:
                raise ValueError("replay: initial_yaw='reference' needs the log's euler_ref")
            ref0 = np.asarray(log.euler_ref[0], dtype=float)
            initial_euler[2] = (euler_px4_to_ours(ref0) if frame == "FRD" else ref0)[2]
        elif len(t_mag):
            initial_euler[2] = _core.heading_from_magnetometer(
                mag[0], initial_euler[0], initial_euler[1], params.ekf.mag_declination)
        else:
            initial_euler[2] = 0.0

    out = _core.replay_flight_log(params, t, gyro, accel, t_mag, mag,
                                  initial_euler=initial_euler, initial_gyro_bias=initial_bias)
    counter_keys = ("accel_updates_used", "accel_updates_skipped", "accel_updates_downweighted",
                    "mag_updates_used", "mag_updates_rejected", "mag_norm_reference",
                    "mag_dip_reference")
    return ReplayResult(
        time=out["time"], euler=out["euler"], gyro_bias=out["gyro_bias"],
        body_rates=out["body_rates"], body_angular_acceleration=out["body_angular_acceleration"],
        euler_rates=out["euler_rates"], euler_accelerations=out["euler_accelerations"],
        ekf_covariance_diagonal=out["ekf_covariance_diagonal"],
        rate_covariance_diagonal=out["rate_covariance_diagonal"], mag_used=out["mag_used"],
        counters={k: out[k] for k in counter_keys},
        initial_euler=np.asarray(out["initial_euler"]),
        initial_gyro_bias=np.asarray(out["initial_gyro_bias"]),
        input_frame=frame, params=params)


def _flying_mask(t: np.ndarray, intervals) -> np.ndarray:
    mask = np.zeros(t.shape, dtype=bool)
    for start, end in np.asarray(intervals, dtype=float).reshape(-1, 2):
        mask |= (t >= start) & (t < end)
    return mask


def compare_to_reference(result: ReplayResult, log) -> dict:
    """Errors of a replay against the log's PX4 EKF2 estimate, in degrees.

    The estimate is linearly interpolated to the reference's ``t_att`` samples that lie
    inside ``flying_intervals`` (and inside the replayed time span). Errors are
    estimate minus reference, in PX4's convention (FRD body, NED world).

    Parameters
    ----------
    result : ReplayResult
    log : FlightLog or path
        The log that was replayed (needs ``t_att``, ``euler_ref``, ``flying_intervals``;
        ``t_bias``/``gyro_bias_ref`` for the bias figures).

    Returns
    -------
    dict
        ``roll`` and ``pitch``: dicts with ``rms``, ``max``, ``mean`` [deg]; ``tilt``
        (angle between the estimated and reference body z axes) ``rms``/``max`` [deg];
        ``yaw`` after removing its mean offset (``rms``, ``max``, ``offset`` [deg]);
        ``samples``; ``final_gyro_bias`` and ``final_gyro_bias_ref`` (FRD, rad/s) and
        ``gyro_bias_error`` (their difference) and ``gyro_bias_error_max`` [rad/s].
    """
    log = _as_log(log)
    t_ref = np.asarray(log.t_att, dtype=float)
    ref = np.asarray(log.euler_ref, dtype=float)
    mask = _flying_mask(t_ref, log.flying_intervals)
    mask &= (t_ref >= result.time[0]) & (t_ref <= result.time[-1])
    if not mask.any():
        raise ValueError("compare_to_reference: no reference sample inside the flying intervals")
    est = result.euler_px4
    # Interpolate yaw unwrapped (it may cross +-pi), then wrap the error.
    est_unwrapped = est.copy()
    est_unwrapped[:, 2] = np.unwrap(est[:, 2])
    at = np.stack([np.interp(t_ref[mask], result.time, est_unwrapped[:, i]) for i in range(3)], axis=1)
    err = at - ref[mask]
    err[:, 2] = _wrap(err[:, 2])
    deg = 180.0 / math.pi

    def stats(e):
        return {"rms": float(np.sqrt(np.mean(e ** 2)) * deg), "max": float(np.max(np.abs(e)) * deg),
                "mean": float(np.mean(e) * deg)}

    # Tilt error: the angle between the gravity directions in the body (yaw-free).
    def tilt_axis(e):
        cr, sr, cp, sp = np.cos(e[:, 0]), np.sin(e[:, 0]), np.cos(e[:, 1]), np.sin(e[:, 1])
        return np.stack([-sp, sr * cp, cr * cp], axis=1)  # gravity in body: R^T e_z

    dots = np.clip(np.sum(tilt_axis(at) * tilt_axis(ref[mask]), axis=1), -1.0, 1.0)
    tilt = np.arccos(dots)
    yaw_err = err[:, 2]
    offset = math.atan2(np.mean(np.sin(yaw_err)), np.mean(np.cos(yaw_err)))
    yaw_res = _wrap(yaw_err - offset)
    out = {
        "samples": int(mask.sum()),
        "roll": stats(err[:, 0]),
        "pitch": stats(err[:, 1]),
        "tilt": {"rms": float(np.sqrt(np.mean(tilt ** 2)) * deg), "max": float(np.max(tilt) * deg)},
        "yaw": {"rms": float(np.sqrt(np.mean(yaw_res ** 2)) * deg), "max": float(np.max(np.abs(yaw_res)) * deg),
                "offset": float(offset * deg)},
    }
    if "gyro_bias_ref" in log and "t_bias" in log:
        final = result.gyro_bias_px4[-1]
        ref_bias = np.asarray(log.gyro_bias_ref, dtype=float)
        t_bias = np.asarray(log.t_bias, dtype=float)
        # The reference bias at (or just before) the end of the replay.
        idx = int(np.searchsorted(t_bias, result.time[-1], side="right")) - 1
        ref_final = ref_bias[max(idx, 0)]
        out["final_gyro_bias"] = final
        out["final_gyro_bias_ref"] = ref_final
        out["gyro_bias_error"] = final - ref_final
        out["gyro_bias_error_max"] = float(np.max(np.abs(final - ref_final)))
    return out
